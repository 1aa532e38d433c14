"""Parameter descriptors shared by the nodes: a ranged float rejects NaN, Inf and values
outside its range at declaration, with a message naming the parameter."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor

__all__ = ["ranged"]


def ranged(lo: float, hi: float, text: str, read_only: bool = True) -> ParameterDescriptor:
    """A float parameter in [lo, hi] (read-only unless said otherwise: physical settings)."""
    return ParameterDescriptor(description=text, read_only=read_only,
                               floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi)])

