"""Pre-serialised messages: the bytes are ordinary messages, and decoding refuses what
the full checks would refuse (oracles: rclpy's and rosbags' own deserialisers)."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from iwm_msgs_py.cdr import frame_id_of
from iwm_msgs_py.interfaces import (
    DamperCommand,
    PlantState,
    RoadChunk,
    applied_wire,
    command_from_msg,
    command_to_msg,
    command_wire,
    outputs_wire,
    road_to_msg,
    road_wire,
    state_to_msg,
    state_wire,
)
from iwm_msgs_py.wire import TrajectoryWire, batch_span, encode_diagnostic_array

BODIES = ("body", "axle", "wheel", "rotor", "stator")
DAMPERS = ("suspension", "absorber")
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
stamps = st.integers(min_value=0, max_value=2**31 * 10**9 - 1)


@settings(max_examples=50, deadline=None)
@given(stamp=stamps, x=st.lists(finite, min_size=5, max_size=5), v=st.lists(finite, min_size=5, max_size=5),
       z=finite)
def test_state_bytes_are_the_joint_state_rclpy_reads(stamp: int, x: list[float], v: list[float], z: float) -> None:
    wire = state_wire(BODIES)
    data = wire.encode(stamp, position=[*x, z], velocity=[*v, 0.0])
    msg = deserialize_message(data, JointState)
    assert list(msg.name) == [*BODIES, "road"]
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
    assert list(msg.position) == [*x, z] and list(msg.velocity) == [*v, 0.0] and list(msg.effort) == []
    # and what rclpy serialises from the same message decodes to the same values
    decoded = wire.decode(serialize_message(state_to_msg(PlantState(stamp, BODIES, tuple(x), tuple(v), z))))
    assert decoded is not None and decoded.stamp_ns == stamp
    np.testing.assert_array_equal(decoded.arrays["position"], [*x, z])


def test_rosbags_reads_the_bytes_as_the_recorder_stores_them() -> None:
    typestore = get_typestore(Stores.ROS2_JAZZY)
    data = command_wire(DAMPERS).encode(1_234_000_000, effort=[1500.0, 800.0])
    msg = typestore.deserialize_cdr(data, "sensor_msgs/msg/JointState")
    assert list(msg.name) == list(DAMPERS) and list(msg.effort) == [1500.0, 800.0]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_000_000)
    out = typestore.deserialize_cdr(outputs_wire(1_000_000, "/iwm_plant").encode(5, position=[[1.0, 2.0, 3.0, 4.0],
                                                                                            [5.0, 6.0, 7.0, 8.0]]),
                                    "trajectory_msgs/msg/JointTrajectory")
    assert list(out.joint_names) == ["SMA", "TD", "SD", "MGD"] and out.header.frame_id == "/iwm_plant"
    assert [list(p.positions) for p in out.points] == [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]]
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in out.points] == [(0, 0), (0, 1_000_000)]


@settings(max_examples=40, deadline=None)
@given(stamp=stamps, n=st.integers(min_value=1, max_value=25), dt_ns=st.sampled_from([1_000_000, 250_000, 10**9 + 1]),
       frame=st.text(st.characters(min_codepoint=33, max_codepoint=126), max_size=9), data=st.data())
def test_batch_bytes_are_the_trajectory_rclpy_and_rosbags_read(stamp: int, n: int, dt_ns: int, frame: str,
                                                               data: st.DataObject) -> None:
    wire = applied_wire(DAMPERS, dt_ns, frame)
    k = len(wire.names)
    arrays = {f: np.array(data.draw(st.lists(finite, min_size=n * k, max_size=n * k))).reshape(n, k)
              for f in ("position", "velocity", "effort")}
    encoded = wire.encode(stamp, **arrays)
    msg = deserialize_message(encoded, JointTrajectory)
    assert list(msg.joint_names) == list(wire.names) and msg.header.frame_id == frame
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
    for i, point in enumerate(msg.points):
        assert point.time_from_start.sec * 10**9 + point.time_from_start.nanosec == i * dt_ns
        np.testing.assert_array_equal(point.positions, arrays["position"][i])
        np.testing.assert_array_equal(point.velocities, arrays["velocity"][i])
        np.testing.assert_array_equal(point.effort, arrays["effort"][i])
        assert list(point.accelerations) == []
    bag = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(encoded, "trajectory_msgs/msg/JointTrajectory")
    np.testing.assert_array_equal([p.effort for p in bag.points], arrays["effort"])
    assert batch_span(encoded) == (stamp, n)
    decoded = wire.decode(encoded)
    assert decoded is not None and list(decoded.stamps_ns) == [stamp + i * dt_ns for i in range(n)]
    np.testing.assert_array_equal(decoded.arrays["velocity"], arrays["velocity"])
    # what rclpy serialises from the same message decodes to the same values
    again = wire.decode(serialize_message(msg))
    assert again is not None and np.array_equal(again.arrays["position"], arrays["position"])


def test_batch_decoding_refuses_another_layout_and_garbage() -> None:
    wire = outputs_wire(1_000_000)
    data = wire.encode(0, position=np.ones((3, 4)))
    assert wire.decode(data) is not None
    assert wire.decode(data[:-1]) is None and wire.decode(b"") is None and wire.decode(b"\x00" * len(data)) is None
    other = JointTrajectory(joint_names=["SMA", "TD", "SD", "MGD"],
                            points=[JointTrajectoryPoint(positions=[1.0] * 4) for _ in range(3)])  # all at t 0
    assert wire.decode(serialize_message(other)) is None
    assert TrajectoryWire(("SMA", "TD", "SD", "MGD"), ("position",), 2_000_000).decode(data) is None  # another step
    assert batch_span(b"\x00\x01\x00\x00" + b"\xff" * 12) is None and batch_span(b"") is None


@pytest.mark.parametrize("command", [
    DamperCommand(0, ("absorber", "suspension"), (1.0, 2.0)),  # names in another order
    DamperCommand(0, ("suspension",), (1.0,)),  # one damper
    DamperCommand(0, ("suspension", "absorber", "extra"), (1.0, 2.0, 3.0)),
    DamperCommand(0, ("suspensioN", "absorber"), (1.0, 2.0)),  # one letter differs
])
def test_decoding_refuses_another_layout(command: DamperCommand) -> None:
    assert command_wire(DAMPERS).decode(serialize_message(command_to_msg(command))) is None


def test_decoding_refuses_bytes_cut_short_or_garbage() -> None:
    wire = command_wire(DAMPERS)
    data = wire.encode(7, effort=[1.0, 2.0])
    assert wire.decode(data) is not None
    assert wire.decode(data[:-1]) is None
    assert wire.decode(b"\x00" * len(data)) is None
    assert wire.decode(b"") is None
    assert road_wire().decode(data) is None


@settings(max_examples=40, deadline=None)
@given(first=st.integers(min_value=0, max_value=10**6), n=st.integers(min_value=1, max_value=150),
       seed=st.integers(min_value=0, max_value=1000),
       source=st.text(st.characters(codec="ascii", categories=("L", "N"), include_characters="/_"), max_size=40))
def test_road_chunk_bytes_round_trip_through_rclpy(first: int, n: int, seed: int, source: str) -> None:
    """Any sender name (its length decides the first pose's padding) and any chunk length."""
    rng = np.random.default_rng(seed)
    times = (np.arange(first, first + n, dtype=np.int64)) * 1_000_000
    x, z = np.cumsum(rng.uniform(0.01, 0.02, n)), rng.normal(0.0, 0.01, n)
    wire = road_wire(source)
    msg = deserialize_message(wire.encode(times, x, z), Path)
    assert len(msg.poses) == n and msg.header.frame_id == source
    assert all(p.header.frame_id == "road" for p in msg.poses)
    assert [p.pose.position.z for p in msg.poses] == z.tolist()
    assert [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in msg.poses] == times.tolist()
    reference = serialize_message(road_to_msg(RoadChunk(first, tuple(times.tolist()), tuple(x), tuple(z), source)))
    assert frame_id_of(reference) == source
    assert road_wire(source + "x").decode(reference) is None  # another sender's chunk
    decoded = wire.decode(reference)
    assert decoded is not None
    np.testing.assert_array_equal(decoded.times_ns, times)
    np.testing.assert_array_equal(decoded.distances, x)
    np.testing.assert_array_equal(decoded.heights, z)


def test_road_decoding_refuses_another_frame_or_a_rotated_pose() -> None:
    chunk = RoadChunk(0, (0, 1_000_000), (0.0, 0.01), (0.0, 0.001))
    assert road_wire().decode(serialize_message(road_to_msg(chunk, frame_id="map"))) is None
    msg = road_to_msg(chunk)
    msg.poses[1].pose.orientation.z = 0.5
    assert road_wire().decode(serialize_message(msg)) is None


def test_diagnostic_array_bytes() -> None:
    statuses = [(2, "iwm_plant: timing", "fresh commands 97 %", "/fl/iwm_plant", [("steps", "1000"), ("ü", "µs")]),
                (0, "other", "", "", [])]
    msg = deserialize_message(encode_diagnostic_array(3_000_000_001, statuses), DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 1)
    assert [s.level for s in msg.status] == [b"\x02", b"\x00"]
    assert msg.status[0].hardware_id == "/fl/iwm_plant" and msg.status[0].values[1].value == "µs"
    assert msg.status[1].values == []


def test_a_command_names_its_kind_and_a_plant_refuses_the_other() -> None:
    from iwm_core.loop.policy import CommandRefusedError
    from iwm_plant.inputs import decode_command

    dampers = ("suspension", "absorber")
    me = "/iwm_controller"
    force = DamperCommand(7_000_000, dampers, (268.0, 1407.0), me, (-55.5, 12.25))
    semi = DamperCommand(7_000_000, dampers, (1500.0, 900.0), me)
    assert command_from_msg(deserialize_message(serialize_message(command_to_msg(force, me)), JointState)) == force
    force_bytes = command_wire(dampers, me, "force").encode(force.stamp_ns, position=force.coefficients,
                                                             effort=force.forces)
    semi_bytes = command_wire(dampers, me).encode(semi.stamp_ns, effort=semi.coefficients)
    assert command_from_msg(deserialize_message(force_bytes, JointState)) == force  # the fast layout is the message
    stamp, values, _ = decode_command(force_bytes, command_wire(dampers, me, "force"), me, dampers, "force")
    assert stamp == force.stamp_ns and list(values) == [268.0, 1407.0, -55.5, 12.25]
    with pytest.raises(CommandRefusedError, match=r"a force command \(position: N s/m, effort: N\) to semi-active "
                                                  r"dampers: the plant's actuation is semi-active"):
        decode_command(force_bytes, command_wire(dampers, me), me, dampers, "semi-active")
    with pytest.raises(CommandRefusedError, match=r"a semi-active command \(effort: N s/m\) to force dampers"):
        decode_command(semi_bytes, command_wire(dampers, me, "force"), me, dampers, "force")


def test_a_sequence_command_carries_the_next_steps_coefficients() -> None:
    from iwm_plant.inputs import decode_command

    dampers = ("suspension", "absorber")
    me = "/iwm_controller"
    sequence = command_wire(dampers, me, sequence=True)
    data = sequence.encode(9_000_000, effort=[1500.0, 900.0, 1400.0, 950.0])
    message = deserialize_message(data, JointState)
    assert list(message.name) == ["suspension", "absorber", "suspension@next", "absorber@next"]
    for wire, seq in ((command_wire(dampers, me), sequence), (command_wire(dampers, me), None)):  # fast, then full
        stamp, values, following = decode_command(data, wire, me, dampers, "semi-active", seq)
        assert stamp == 9_000_000 and list(values) == [1500.0, 900.0] and list(following) == [1400.0, 950.0]
    plain = command_wire(dampers, me).encode(9_000_000, effort=[1500.0, 900.0])
    assert decode_command(plain, command_wire(dampers, me), me, dampers, "semi-active", sequence)[2] is None
