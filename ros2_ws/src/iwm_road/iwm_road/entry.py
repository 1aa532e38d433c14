"""The package's executable (``ros2 run iwm_road road_node``): light, so that Ctrl-C is
honoured while the node's modules load (``iwm_msgs_py.node.entry``)."""

from iwm_msgs_py.node.entry import launch


def road_node() -> None:
    launch("iwm_road.road_node:main")
