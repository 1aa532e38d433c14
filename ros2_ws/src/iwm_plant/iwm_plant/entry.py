"""The package's executables (``ros2 run iwm_plant ...``): light, so that Ctrl-C is honoured
while the node's modules load (``iwm_msgs_py.node.entry``)."""

from iwm_msgs_py.node.entry import launch


def plant_node() -> None:
    launch("iwm_plant.loop:main")


def recorder() -> None:
    launch("iwm_plant.recorder_node:main")


def replay() -> None:
    launch("iwm_plant.replay_node:main")
