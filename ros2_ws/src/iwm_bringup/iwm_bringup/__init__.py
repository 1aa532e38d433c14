"""The whole graph started together: ``harness`` (in one process, for pytest) and the launch file."""
