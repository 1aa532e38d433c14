"""The plant node: the IWM-suspension and SRM air-gap dynamics at 1 kHz on steady-clock deadlines
(or in lockstep), thin around ``iwm_core.loop.policy`` and ``iwm_core.physics.plant``."""
