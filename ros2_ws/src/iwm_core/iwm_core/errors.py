"""The one error family of the core: bad input named by field and allowed range."""

__all__ = ["ConfigError", "SimulationError"]


class ConfigError(ValueError):
    """A parameter, option or file is invalid; the message names the field and what is allowed."""


class SimulationError(RuntimeError):
    """A run left the model's valid region (air gap closed, state not finite).

    Raised by ``Plant.step`` (the node stops, status 1) and by ``simulate`` once it has
    printed what was computed up to then (status 3). Whole runs and batches
    (``simulation.run``, ``run_batch``) return ``status`` instead, so that an optimiser can
    rank a failed candidate and a caller can report the partial result."""
