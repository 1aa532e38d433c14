"""What a damper slot is (its actuation): a semi-active damper, commanded a coefficient in
[c_min, c_max] (it can only dissipate), or an ideal force actuator beside a passive damper,
commanded that damper's coefficient and a force (it may inject power). The plant's property,
below the laws that command one kind or the other (``control.law_ids.actuation_of``)."""

from __future__ import annotations

__all__ = ["ACTUATIONS", "FORCE", "SEMI_ACTIVE"]

SEMI_ACTIVE, FORCE = "semi-active", "force"
ACTUATIONS = (SEMI_ACTIVE, FORCE)
