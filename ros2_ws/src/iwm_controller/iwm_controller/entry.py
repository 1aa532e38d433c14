"""The package's executable (``ros2 run iwm_controller controller_node``): light, so that
Ctrl-C is honoured while the node's modules load (``iwm_msgs_py.node.entry``)."""

from iwm_msgs_py.node.entry import launch


def controller_node() -> None:
    launch("iwm_controller.controller_node:main")
