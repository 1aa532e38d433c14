"""The one error family of the core: bad input named by field and allowed range."""

__all__ = ["ConfigError", "SimulationError"]


class ConfigError(ValueError):
    """A parameter, option or file is invalid; the message names the field and what is allowed."""


class SimulationError(RuntimeError):
    """A run left the model's valid region (air gap closed, state not finite)."""
