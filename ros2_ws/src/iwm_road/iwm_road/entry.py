"""The package's executable (``ros2 run iwm_road road_node``): light, so that Ctrl-C is
honoured while the node's modules load (``iwm_runtime.entry``)."""

from iwm_runtime.entry import launch


def road_node() -> None:
    launch("iwm_road.road_node:main")
