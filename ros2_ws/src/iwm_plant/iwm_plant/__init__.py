"""Plant node (IWM-suspension and SRM air-gap dynamics at 1 kHz) and the offline simulate/optimize
commands.
"""
