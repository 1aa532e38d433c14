"""Semi-active damper controller node and the coefficient tuning command.
"""
