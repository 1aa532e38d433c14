"""Semi-active damper controller node: answers each plant state with clipped damper
coefficients from ``iwm_core.control.laws`` (the tuning command is ``iwm_core.cli.tune``).
"""
