"""Plant node (IWM-suspension and SRM air-gap dynamics at 1 kHz), the recorder that writes the
graph's traffic into a bag, and replay, which publishes a bag's topics again. The offline
commands (simulate, optimize, tune, score, ...) are in ``iwm_core.cli``.
"""
