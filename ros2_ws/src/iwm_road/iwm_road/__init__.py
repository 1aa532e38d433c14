"""Road node: publishes ISO 8608 road profiles on sim time.
"""
