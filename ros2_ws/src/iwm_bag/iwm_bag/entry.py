"""The package's executables (``ros2 run iwm_bag recorder``, ``... replay``): light, so that
Ctrl-C is honoured while the node's modules load (``iwm_runtime.entry``)."""

from iwm_runtime.entry import launch


def recorder() -> None:
    launch("iwm_bag.recorder_node:main")


def replay() -> None:
    launch("iwm_bag.replay_node:main")
