"""Hostile input at the boundary of the pure core: files, resource bombs, damaged bags.
Every case gives one ConfigError line naming what is wrong, never a traceback or a
clean-looking result."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from iwm_bag.scoring import score_bag
from iwm_core.errors import ConfigError
from iwm_core.physics.parameters import read_flat_overrides
from iwm_core.sim.scenario import Scenario, check_size
from iwm_core.yaml_files import MAX_BYTES, load_yaml

from .test_installed_graph import exe


@pytest.mark.parametrize(("text", "reason"), [
    ("k_s: 0x10\n", "decimal"),
    ("k_s: 017\n", "decimal"),
    ("k_s: 1_000\n", "decimal"),
    ("k_s: 1:20\n", "decimal"),
    ("k_s: 1.0\nk_s: 2.0\n", "appears twice"),
    ("a: " + "[" * 200 + "]" * 200 + "\n", "nested deeper"),
    ("a: " + "[" * 20000 + "\n", "nested deeper|not valid YAML"),
    ("k_s: [1, 2\n", "not valid YAML"),
])
def test_bad_yaml_is_one_line(tmp_path: Path, text: str, reason: str) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=reason):
        load_yaml(path)


def test_files_that_are_not_text_files(tmp_path: Path) -> None:
    binary = tmp_path / "b.yaml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_yaml(binary)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_yaml(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        load_yaml(tmp_path / "none.yaml")
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * MAX_BYTES + "\n")
    with pytest.raises(ConfigError, match="more than"):
        load_yaml(big)


scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False, width=32),
                    st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=8),
                    st.booleans())
documents = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                          st.dictionaries(st.text("abcxyz_", min_size=1,
                                                                                  max_size=5), inner, max_size=4)),
                         max_leaves=20)


# a YAML 1.2 float without a dot ("0E0", "1e5"): PyYAML's dumper (YAML 1.1) writes such a text
# unquoted, and the loader reads it as the number it is in YAML 1.2, on purpose (test below)
_EXPONENT_FLOAT = re.compile(r"^[-+]?(\d+(\.\d*)?|\.\d+)[eE][-+]?\d+$")


def _texts(document: object) -> list[str]:
    if isinstance(document, str):
        return [document]
    if isinstance(document, dict):
        return [*document, *(t for v in document.values() for t in _texts(v))]
    if isinstance(document, list):
        return [t for v in document for t in _texts(v)]
    return []


@settings(max_examples=80, deadline=None)
@given(documents)
def test_any_document_safe_dump_writes_loads_back_equal(tmp_path_factory: pytest.TempPathFactory,
                                                         document: object) -> None:
    assume(not any(_EXPONENT_FLOAT.match(t) for t in _texts(document)))
    path = tmp_path_factory.mktemp("y") / "d.yaml"
    path.write_text(yaml.safe_dump(document))
    assert load_yaml(path) == document


def test_exponent_floats_without_a_dot_are_numbers(tmp_path: Path) -> None:
    path = tmp_path / "e.yaml"
    path.write_text(yaml.safe_dump({"a": "0E0", "b": "1e5", "c": "-2E-3"}))  # written unquoted by PyYAML
    assert load_yaml(path) == {"a": 0.0, "b": 1e5, "c": -2e-3}


@settings(max_examples=80, deadline=None)
@given(st.binary(max_size=200))
def test_any_bytes_load_or_give_a_config_error(tmp_path_factory: pytest.TempPathFactory, data: bytes) -> None:
    path = tmp_path_factory.mktemp("y") / "x.yaml"
    path.write_bytes(data)
    try:
        read_flat_overrides(path)
    except ConfigError:
        pass  # the only error allowed


@pytest.mark.parametrize(("scenario", "reason"), [
    (Scenario(speed_kmh=1e9), "speed"),
    (Scenario(duration=1e6), "steps"),
    (Scenario(dt=1e-9), "dt"),
    (Scenario(duration=1e-9), "shorter than one step"),
])
def test_resource_bombs_are_refused_before_allocation(scenario: Scenario, reason: str) -> None:
    with pytest.raises(ConfigError, match=reason):
        check_size(scenario)


def test_simulate_refuses_a_bomb_in_one_line() -> None:
    result = subprocess.run([exe("iwm_core", "simulate"), "--duration", "1e6"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "steps" in result.stderr


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real bag: the lockstep graph with a recorder, in one process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from iwm_bag.recorder_node import RecorderNode

    from .test_graph import _graph, run_plant

    folder = tmp_path_factory.mktemp("bag") / "run"
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        executor, plant, nodes = _graph(ctx, [Parameter("mode", value="lockstep"),
                                              Parameter("wait_subscribers", value=1)], "hybrid", 0.5)
        recorder = RecorderNode(context=ctx, parameter_overrides=[Parameter("output", value=str(folder)),
                                                                  Parameter("flush_period", value=0.05)])
        executor.add_node(recorder)
        run_plant(executor, plant, timeout=60.0)
        end = 50
        while recorder.counts["/iwm/outputs"] < 50 and end:  # 500 steps in batches of 10
            executor.spin_once(timeout_sec=0.05)
            end -= 1
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)  # the plant's final report
        recorder.close()
        for n in [*nodes, recorder]:
            n.destroy_node()
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=ctx)
    from iwm_bag.write import bag_file

    return bag_file(folder)  # the .mcap file itself: these tests cut and damage it


def test_a_clean_bag_is_complete(recorded_bag: Path) -> None:
    score = score_bag(recorded_bag)
    assert score.complete and score.file_complete and score.run_finished is True


def test_segments_bomb_is_refused(recorded_bag: Path) -> None:
    with pytest.raises(ConfigError, match="segments"):
        score_bag(recorded_bag, segment_seconds=1e-9)


def test_damaged_bags_are_scored_up_to_the_damage_or_refused(recorded_bag: Path, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    with open(recorded_bag, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) >= 2
    second = summary.chunk_indexes[1]  # damage inside the second chunk's compressed records
    at = second.chunk_start_offset + second.chunk_length // 2
    data = bytearray(recorded_bag.read_bytes())
    data[at:at + 8] = b"\xff" * 8
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    try:
        score = score_bag(damaged)
    except ConfigError as exc:
        assert "damaged" in str(exc)  # nothing to score before the damage
    else:
        assert not score.file_complete and not score.complete and score.damage
    noise = tmp_path / "noise.mcap"
    noise.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ConfigError, match="not an MCAP file"):
        score_bag(noise)
    with pytest.raises(ConfigError, match=r"must hold one \.mcap file, it holds 2"):
        score_bag(tmp_path)  # a folder without metadata.yaml is a bag only with one .mcap in it
    with pytest.raises(ConfigError, match="does not exist"):
        score_bag(tmp_path / "nothing")


def test_a_bag_whose_plant_did_not_finish_is_not_complete(recorded_bag: Path, tmp_path: Path) -> None:
    # what a killed plant leaves: the recording stops before the plant's final report
    from mcap.reader import make_reader
    from mcap.writer import Writer

    cut = tmp_path / "killed.mcap"
    with open(recorded_bag, "rb") as src, open(cut, "wb") as dst:
        reader = make_reader(src)
        writer = Writer(dst)
        writer.start(profile="ros2")
        summary = reader.get_summary()
        assert summary is not None
        schema_ids = {s.id: writer.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()}
        channel_ids = {c.id: writer.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id])
                       for c in summary.channels.values()}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic == "/diagnostics" and _says_finished(schema.name, message.data):
                continue  # the plant's final report never came
            writer.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
    score = score_bag(cut)
    assert score.file_complete and score.run_finished is not True and not score.complete


def _says_finished(msgtype: str, data: bytes) -> bool:
    from rosbags.typesys import Stores, get_typestore

    msg = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, msgtype)
    return any(s.name.endswith("timing (whole run)") and {kv.key: kv.value for kv in s.values}["finished"] == "True"
               for s in msg.status)

