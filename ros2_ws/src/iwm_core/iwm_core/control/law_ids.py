"""The laws' names, numeric ids and gain names: what a configuration, a study or a
message names a law by. Apart from ``laws`` so that naming a law does not import numba
(about 1.5 s with the compiled laws' load) where none is run: ``--help``, the road node,
the recorder, a study's spec check.

Each law commands one kind of damper slot (its actuation): a semi-active damper, commanded a
coefficient in [c_min, c_max] (it can only dissipate), or an ideal force actuator beside a
passive damper, commanded that damper's coefficient and a force (it may inject power).
"""

from __future__ import annotations

from iwm_core.physics.actuation import ACTUATIONS, FORCE, SEMI_ACTIVE

__all__ = ["ACTUATIONS", "CLIPPED_OPTIMAL", "FORCE", "FORCE_LAWS", "GAIN_NAMES", "GROUNDHOOK", "HYBRID",
           "HYBRID_IDEAL", "LAW_IDS", "PASSIVE", "PREVIEW", "PREVIEW_LAWS", "SEMI_ACTIVE", "SEQUENCE_LAWS", "SKYHOOK",
           "actuation_of"]

PASSIVE, SKYHOOK, GROUNDHOOK, HYBRID, CLIPPED_OPTIMAL, HYBRID_IDEAL, PREVIEW = 0, 1, 2, 3, 4, 5, 6
LAW_IDS = {"passive": PASSIVE, "skyhook": SKYHOOK, "groundhook": GROUNDHOOK, "hybrid": HYBRID,
           "clipped-optimal": CLIPPED_OPTIMAL, "hybrid-ideal": HYBRID_IDEAL, "preview": PREVIEW}
GAIN_NAMES = ("c_sp", "c_dp", "c_sky1", "c_sky2", "c_grd")

FORCE_LAWS = frozenset({HYBRID_IDEAL})  # the laws that command forces; passive runs on either kind
# the full-state laws, which predict the state a step ahead and command that step too (a late
# answer is covered by the prediction, not by the stale command: see ``laws``)
SEQUENCE_LAWS = frozenset({CLIPPED_OPTIMAL, PREVIEW})
PREVIEW_LAWS = frozenset({PREVIEW})  # the laws that read the road ahead


def actuation_of(law: str | int) -> str:
    """The damper slots a law commands: ``FORCE`` for a force law, else ``SEMI_ACTIVE``.

    Parameters
    ----------
    law : str or int
        A name of ``LAW_IDS`` or its id.

    Returns
    -------
    str
        ``SEMI_ACTIVE`` or ``FORCE``.
    """
    law_id = LAW_IDS[law] if isinstance(law, str) else law
    return FORCE if law_id in FORCE_LAWS else SEMI_ACTIVE
