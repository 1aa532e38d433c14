"""The live view: the recorder serves a run to Foxglove over its websocket protocol, and the
shipped layout plots only what is served. The client here speaks the protocol's own frames
(``foxglove.websocket.v1``): advertise, subscribe, binary message data."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from rclpy.parameter import Parameter

from iwm_bag.live_view import CAR_CHANNELS, CHANNELS, channel_fields

from .foxglove_client import Client, free_port
from .test_bags import _record

CONFIG = Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "iwm_bag" / "iwm_bag" / "config"
LAYOUT = CONFIG / "foxglove_layout.json"
CAR_LAYOUT = CONFIG / "foxglove_layout_car.json"  # the full car's channels


def _paths(layout: Path) -> set[str]:
    return {p["value"] for panel in json.loads(layout.read_text())["configById"].values()
            for p in panel.get("paths", [])}


def test_the_shipped_layouts_plot_only_what_the_live_view_serves() -> None:
    quarter, car = _paths(LAYOUT), _paths(CAR_LAYOUT)
    served = channel_fields()
    assert quarter and quarter <= served, quarter - served
    assert car and car <= served, car - served
    car_channels = set(CAR_CHANNELS.values())
    # every series is plotted, t_s (the x value) aside: the quarter car's in one layout, the full car's in the other
    assert {f for f in served if not f.endswith(".t_s") and f.split(".")[0] not in car_channels} <= quarter
    assert {f for f in served if not f.endswith(".t_s") and f.split(".")[0] in car_channels} <= car


@pytest.mark.parametrize("subprotocol", ["foxglove.sdk.v1", "foxglove.websocket.v1"])
def test_a_foxglove_client_sees_the_channels_and_receives_the_run(context: Any, tmp_path: Path,
                                                                  subprotocol: str) -> None:
    port = free_port()
    client = Client(port, subprotocol=subprotocol)  # the SDK's name, and the older clients' (Lichtblick)
    client.start()
    _record(context, tmp_path / "live", "hybrid", recorder_params=(Parameter("foxglove", value=port),))
    client.stop.set()  # the run is over (the recorder closed: the server is gone)
    client.join(timeout=5.0)
    assert client.error is None, client.error
    advertised = {c["topic"]: c for c in client.channels.values()}
    # the derived channels, and the graph's own ROS topics as recorded, each with its ROS schema
    raw = {"/iwm/state", "/iwm/damper_command", "/iwm/outputs", "/iwm/applied", "/diagnostics"}
    assert set(advertised) == set(CHANNELS) | raw, set(advertised) ^ (set(CHANNELS) | raw)
    for topic in raw:
        assert advertised[topic]["encoding"] == "cdr" and advertised[topic]["schemaEncoding"] == "ros2msg"
        assert advertised[topic]["schemaName"] in ("sensor_msgs/msg/JointState", "trajectory_msgs/msg/JointTrajectory",
                                                   "diagnostic_msgs/msg/DiagnosticArray")
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    states = client.messages.get("/iwm/state", [])
    assert 10 <= len(states) <= 110, len(states)  # 1 kHz decimated to 100 Hz of sim time
    state = deserialize_message(states[-1]["cdr"], JointState)  # what a ROS panel reads: the state itself
    assert list(state.name)[:5] == ["body", "rotor", "stator", "axle", "wheel"]
    # (the 1 Hz /diagnostics of a lockstep second may go out before the client subscribes: advertised above)
    assert client.messages.get("/iwm/outputs")
    for topic, channel in ((t, c) for t, c in advertised.items() if t in CHANNELS):
        assert channel["encoding"] == "json"
        properties = json.loads(channel["schema"])["properties"]
        assert set(properties) == set(CHANNELS[topic])  # named series, each with its unit
        assert all("(" in p["description"] for p in properties.values())
    outputs = client.messages.get("/iwm/live/outputs", [])
    # 1 s of sim time at 100 Hz: 100 samples, fewer only when the client subscribed late (a
    # loaded machine); never more
    assert 10 <= len(outputs) <= 100, len(outputs)
    assert all(set(m) == set(CHANNELS["/iwm/live/outputs"]) for m in outputs)
    times = [m["t_s"] for m in outputs]
    assert times == sorted(times) and all(abs(round(t * 100) - t * 100) < 1e-6 for t in times)  # whole 10 ms steps
    dampers = client.messages.get("/iwm/live/dampers", [])
    assert dampers and all(m["command_age_steps"] == 1.0 and m["fail_safe"] == 0.0 for m in dampers)  # lockstep
    assert client.messages.get("/iwm/live/command")


def test_replay_serves_a_bag_to_foxglove_once_a_client_subscribes(context: Any, tmp_path: Path) -> None:
    import subprocess

    from iwm_runtime.environment import graph_environment

    from .test_installed_graph import exe

    bag = _record(context, tmp_path / "bag", "hybrid")
    port = free_port()
    replay = subprocess.Popen([exe("iwm_bag", "replay"), str(bag), "--rate", "5", "--topics", "/iwm/outputs",
                               "/iwm/applied", "--foxglove", str(port)], env=graph_environment(97),
                              stderr=subprocess.PIPE, text=True)
    client = Client(port)
    client.start()
    _, err = replay.communicate(timeout=120)
    client.stop.set()
    client.join(timeout=5.0)
    assert replay.returncode == 0, err
    assert client.error is None, client.error
    # it waited for the client: every 10 ms step of the 1 s bag was served, none before it subscribed
    assert len(client.messages["/iwm/live/outputs"]) == len(client.messages["/iwm/live/dampers"]) == 100


def test_a_port_already_taken_is_one_error_naming_it() -> None:
    # the recorder logs it and records on; replay exits 2 with the line (run_node's ConfigError)
    import socket

    import pytest

    from iwm_bag.live_view import LiveView
    from iwm_core.errors import ConfigError

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(ConfigError, match=f"foxglove = {port}: no live view on 127.0.0.1:{port}"):
            LiveView(port)


def test_a_full_cars_run_is_served_on_the_car_channels(tmp_path: Path) -> None:
    from iwm_bringup.harness import InProcessGraph

    port = free_port()
    client = Client(port)
    client.start()
    with InProcessGraph(duration=1.0, model="full_car", controller="modal-skyhook", record=tmp_path / "car",
                        recorder_params={"foxglove": port}) as graph:
        assert graph.run(timeout=60.0).finished
    client.stop.set()
    client.join(timeout=5.0)
    assert client.error is None, client.error
    car = client.messages.get("/iwm/live/car", [])
    assert 10 <= len(car) <= 100, len(car)
    assert all(set(m) == set(CHANNELS["/iwm/live/car"]) for m in car)
    dampers = client.messages.get("/iwm/live/car_dampers", [])
    assert dampers and all(set(m) == set(CHANNELS["/iwm/live/car_dampers"]) for m in dampers)
    assert client.messages.get("/iwm/live/car_command")
    assert not client.messages.get("/iwm/live/outputs")  # nothing of the car passed off as a quarter car
