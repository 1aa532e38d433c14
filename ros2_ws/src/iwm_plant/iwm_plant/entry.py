"""The package's executables (``ros2 run iwm_plant ...``): light, so that Ctrl-C is honoured
while the node's modules load (``iwm_runtime.entry``)."""

from iwm_runtime.entry import launch


def plant_node() -> None:
    launch("iwm_plant.loop:main")

