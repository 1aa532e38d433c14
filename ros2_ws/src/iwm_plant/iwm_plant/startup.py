"""What the plant waits for before its first step, and whether its peers run what it runs.

The plant steps only once it has START_AHEAD of its road, its controller (when ``wait_controller``) and
``wait_subscribers`` subscribers on every recorded stream, and its peers' latched
configurations: a controller or road node that runs another model, speed, radial force,
design, step or actuation (a force law for semi-active dampers) refuses the start
(``refused_to_start``, exit status 2), naming each difference."""

from __future__ import annotations

from typing import TYPE_CHECKING

from iwm_core.sim.scenario import Scenario
from iwm_msgs_py.graph import TOPIC_CONFIG

from .peers import agreement_problems

if TYPE_CHECKING:
    from .plant_node import PlantNode

__all__ = ["CONTROLLER_AGREES", "ROAD_AGREES", "START_AHEAD", "road_needed", "waiting_for"]

# what the peers must run as the plant does (their latched iwm/config)
CONTROLLER_AGREES = ("model.name", "speed_kmh", "radial_force", "actuation")
ROAD_AGREES = ("speed_kmh", "dt", "road.wheels")  # road.wheels: one wheel's road, or the full car's four
# s of road buffered before the first step: a road node starved of the CPU at start (normal
# priority beside a busy machine) delivered its first 10 s so slowly that a plant started on
# the first chunk held the road for 0.5 s at t = 1 s and stopped (measured under 8 busy processes)
START_AHEAD = 2.0


def road_needed(node: PlantNode) -> int:
    """The step whose road sample the first step waits for: START_AHEAD ahead, or the end of
    the road node's road (its latched configuration says how long it is), or of the run.

    Parameters
    ----------
    node : PlantNode
        The plant.

    Returns
    -------
    int
        The step.
    """
    steps = int(round(START_AHEAD / node.cfg.dt))
    road = node.peer_configs.get(node.road_peer.name, {})
    try:
        length = Scenario(road=road["road"], duration=float(road["duration"])).total_duration
        steps = min(steps, int(round(length / node.cfg.dt)))
    except (KeyError, ValueError):  # ConfigError (an unknown road class) is a ValueError
        steps = 1  # a road of unknown length (its configuration is waited for too): the first chunk
    if node.cfg.duration:
        steps = min(steps, int(round(node.cfg.duration / node.cfg.dt)))
    return max(steps, 1)


def waiting_for(node: PlantNode) -> list[str]:
    """What the plant still waits for before its first step (empty: ready). A peer that
    runs something else than the plant sets ``refused_to_start``.

    Parameters
    ----------
    node : PlantNode
        The plant.

    Returns
    -------
    list of str
        What is missing, a phrase each.
    """
    missing = []
    if not node.kernel.ready():
        missing.append("the compiled kernel (loading)")
    elif node.kernel.error:
        node.refused_to_start = node.kernel.error
    needed = road_needed(node)
    if 0 not in node.policy.road or needed not in node.policy.road:
        missing.append(f"the road's first {needed * node.cfg.dt:g} s on {node.inputs.road_sub.topic_name} from "
                       f"{node.road_peer.name}")
    if node.cfg.wait_controller and not node.controller.matched(node):
        missing.append(f"the controller {node.controller.name} (publishing {node.inputs.command_sub.topic_name}, "
                       f"subscribed to {node.outbox.state_pub.topic_name})")
    # matched from the writers' side (DDS discovery is asymmetric: a writer sends nothing to a
    # reader it has not matched yet): every recorded stream of the plant, the state also to
    # the controller
    need = node.cfg.wait_subscribers
    if need and node.inputs.recorder_error:  # it will not come: say why and stop
        node.refused_to_start = f"the recorder {node.inputs.recorder_error}"
    for pub, extra in ((node.outbox.outputs_pub, 0), (node.outbox.applied_pub, 0), (node.outbox.clock_pub, 0),
                       (node.outbox.state_pub, 1 if node.cfg.wait_controller else 0)):
        have = pub.get_subscription_count()
        if need and have < need + extra:
            who = "a recorder and the controller" if extra else "a recorder"
            missing.append(f"{need + extra} subscriber(s) of {pub.topic_name} ({who}; {have} matched so far)")
    for peer in (node.controller, node.road_peer) if node.cfg.wait_controller else (node.road_peer,):
        if peer.name not in node.peer_configs:
            missing.append(f"the configuration of {peer.name} on {node.resolve_topic_name(TOPIC_CONFIG)}")
    # a peer whose configuration is in and runs something else refuses the start at once, not
    # only once the rest is in (a road node of one wheel never sends what a full car waits for)
    if node.peer_configs:
        own = dict(node.configuration.entries())
        problems = agreement_problems(own, node.peer_configs, {node.controller.name: CONTROLLER_AGREES + tuple(
            k for k in own if k.startswith(("design.", "motor."))), node.road_peer.name: ROAD_AGREES})
        if problems:
            node.refused_to_start = "; ".join(problems)
    return missing

