"""What a run's law is: a law by id with its gain vector and, beyond the paper, its preview
and the share of late answers. The data every consumer of a law shares (the batch kernels, the
plant's scenario, the gain files), below all of them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from iwm_core.control.law_ids import PASSIVE, PREVIEW_LAWS
from iwm_core.errors import ConfigError
from iwm_core.physics.preview_sensor import PreviewSensor

__all__ = ["Control"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Control:
    """A control law by id with its gain vector; passive by default.

    Beyond the paper: a preview law's height weights (dampers, N + 1) and the sensor that
    sees the road for it; ``late_share`` of the steps (drawn from ``late_seed``) applying the
    answer to the step before, as a late answer in the graph does."""

    law: int = PASSIVE
    gains: tuple[float, ...] = ()
    delay_steps: int = 0
    heights: Array | None = field(default=None, compare=False)
    sensor: PreviewSensor = field(default_factory=PreviewSensor)
    late_share: float = 0.0
    late_seed: int = 0

    def __post_init__(self) -> None:
        if self.law in PREVIEW_LAWS and self.heights is None:
            raise ConfigError("the preview law needs its height weights")
        if not 0.0 <= self.late_share <= 1.0:
            raise ConfigError(f"late_share = {self.late_share!r}: must be in [0, 1]")
