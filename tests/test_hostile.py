"""Hostile input, second pass: every command and node entry against a corpus of bombs and
bad values (YAML alias bombs, numbers of 100,000 digits, resource bombs, wrong types, files
that are not what they say), and property tests of every bounded option. Each case must end
in one line naming what is wrong and the allowed range, with status 2, within seconds:
never a traceback, a hang or a silent acceptance. Commands run in this process (their
``main``); the node executables' checks run as they do before rclpy reads anything."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iwm_bag.cli import recover, score
from iwm_core.cli import optimize, simulate, sweep, tune
from iwm_core.cli.common import bounded_float, bounded_int
from iwm_core.errors import ConfigError
from iwm_runtime.environment import graph_environment
from iwm_runtime.params import override_problem, parameter_types, params_file_problem
from iwm_runtime.spin import StopWatchdog, _ros_args_problem

from .test_installed_graph import exe

ALIAS_BOMB = ('a: &a ["x","x","x","x","x","x","x","x","x"]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n'
              'c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n'
              'e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n')
HUGE_NUMBER = "k_s: " + "9" * 100_000 + "\n"
SECRET = "root:$6$secret-hash-that-must-not-be-echoed:19000:0:99999:7:::"


def run_cli(main: Callable[[list[str]], int], argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """A command's status and stderr, run in this process; it must end within 10 s."""
    start = time.monotonic()
    try:
        status = main(argv)
    except SystemExit as exc:
        status = int(exc.code or 0)
    assert time.monotonic() - start < 10.0, f"{argv} took {time.monotonic() - start:.1f} s"
    return status, capsys.readouterr().err


def one_line(status: int, err: str, *words: str) -> None:
    assert status == 2, (status, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    made = {"bomb": tmp_path / "bomb.yaml", "huge": tmp_path / "huge.yaml", "secret": tmp_path / "shadow",
            "dup": tmp_path / "dup.yaml"}
    made["bomb"].write_text(ALIAS_BOMB)
    made["huge"].write_text(HUGE_NUMBER)
    made["secret"].write_text(SECRET + "\nbin:x:1:1::/bin:/usr/sbin/nologin\n")
    made["dup"].write_text("k_s: 1.0\nk_s: 2.0\n")
    made["empty"] = tmp_path / "empty.yaml"
    made["empty"].write_text("# nothing here\n")
    made["tilde"] = tmp_path / "tilde.yaml"
    made["tilde"].write_text("~\n")
    return made


@pytest.mark.parametrize(("command", "argv", "words"), [
    (simulate.main, ["--params", "{bomb}"], ["aliases"]),
    (simulate.main, ["--gains", "{bomb}"], ["aliases"]),
    (simulate.main, ["--params", "{huge}"], ["more than 64 characters"]),
    (simulate.main, ["--params", "{dup}"], ["twice"]),
    (simulate.main, ["--params", "{secret}"], ["parameter file"]),
    (simulate.main, ["--params", "{empty}"], ["holds no overrides"]),
    (simulate.main, ["--params", "{tilde}"], ["holds no overrides"]),
    (simulate.main, ["--out", "{tmp}/o", "--window", "-5", "-1"], ["--window", "must lie in the run"]),
    (simulate.main, ["--out", "{tmp}/o", "--window", "0", "1e9"], ["--window", "must lie in the run"]),
    (tune.main, ["--params", "{bomb}"], ["aliases"]),
    (sweep.main, ["{bomb}", "--out", "{tmp}/s"], ["aliases"]),
    (score.main, ["/proc/self/mem"], ["cannot be read"]),
    (recover.main, ["/proc/self/mem"], ["cannot be read"]),
])
def test_files_that_are_bombs_or_not_what_they_say(command: Callable[[list[str]], int], argv: list[str],
                                                    words: list[str], files: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    argv = [a.format(tmp=tmp_path, **files) for a in argv]
    status, err = run_cli(command, argv, capsys)
    one_line(status, err, *words)
    assert "secret-hash" not in err  # a file's contents are never echoed


def test_a_bags_metadata_that_is_a_bomb(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(ALIAS_BOMB)
    (bag / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    for command, extra in ((score.main, ["--timing"]), (recover.main, [])):
        status, err = run_cli(command, [str(bag), *extra], capsys)
        one_line(status, err, "aliases")


@pytest.mark.parametrize(("command", "argv", "words"), [
    (optimize.main, ["--speed", "1e9"], ["--speed", "250"]),
    (optimize.main, ["--nests", "100000000"], ["--nests", "10000"]),
    (optimize.main, ["--iterations", "1000000000"], ["--iterations", "10000"]),
    (optimize.main, ["--workers", "10000"], ["--workers", "256"]),
    (optimize.main, ["--pa", "nan"], ["--pa"]),
    (tune.main, ["--duration", "1e9"], ["--duration", "600"]),
    (tune.main, ["--check-duration", "1e9"], ["--check-duration", "3600"]),
    (tune.main, ["--population", "100000000"], ["--population", "2000"]),
    (tune.main, ["--check-seeds", "100000000"], ["--check-seeds", "1000"]),
    (tune.main, ["--seed", "9" * 5000], ["--seed"]),
    (sweep.main, ["spec.yaml", "--out", "x", "--workers", "10000"], ["--workers", "256"]),
    (simulate.main, ["--speed", "1e9"], ["--speed", "250"]),
    (simulate.main, ["--duration", "1e6"], ["steps"]),
])
def test_resource_bombs_are_one_line_before_any_work(command: Callable[[list[str]], int], argv: list[str],
                                                     words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run_cli(command, argv, capsys)
    one_line(status, err, *words)


def test_gains_beyond_the_range_are_refused_offline_as_by_the_node(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    gains = tmp_path / "gains.yaml"
    gains.write_text("c_sp: 1.0e300\nc_dp: 500.0\nc_sky1: 1.0\nc_sky2: 1.0\nc_grd: 1.0\n")
    status, err = run_cli(simulate.main, ["--controller", "hybrid", "--gains", str(gains)], capsys)
    one_line(status, err, "c_sp", "100000")


def test_replay_refuses_a_rate_that_would_wait_forever(tmp_path: Path) -> None:
    from iwm_bag.replay_node import parse_options
    from iwm_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"--rate 1e-09: must be 0 \(no delay\) or in \[0.001, 1000\]"):
        parse_options(["replay", str(tmp_path), "--rate", "1e-9"])


# -- the node executables' arguments, checked before rcl reads them ---------------------
PLANT_TYPES = {"duration": float, "wait_subscribers": int, "radial_force": bool, "mode": str,
               "use_sim_time": bool}


@pytest.mark.parametrize(("arg", "words"), [
    ("duration:=abc", ["duration must be a float, got a str"]),
    ("wait_subscribers:=abc", ["wait_subscribers must be an int, got a str"]),
    ("radial_force:=maybe", ["radial_force must be a bool, got a str"]),
    ("radial_force:=1", ["radial_force must be a bool, got an int"]),
    ("duration:=[1.0,2.0]", ["duration must be a float, got a list"]),
    ("wait_subscribers:=0x10", ["decimal"]),
    ("duration:=" + "9" * 100_000, ["more than 64 characters"]),
    ("durration:=5.0", ["unknown parameter 'durration'", "did you mean duration"]),
])
def test_bad_node_overrides_are_refused_naming_the_parameter(arg: str, words: list[str]) -> None:
    problem = override_problem(["plant_node", "--ros-args", "-p", arg], PLANT_TYPES)
    assert problem is not None
    for word in words:
        assert word in problem, problem
    assert override_problem(["plant_node", "--ros-args", "-p", "duration:=5"], PLANT_TYPES) is None  # an int: a double


@pytest.mark.parametrize(("text", "words"), [
    ("/**:\n  ros__parameters:\n    duration: 1.0\n    duration: 2.0\n", ["twice"]),
    ("/**:\n  ros__parameters:\n    wait_subscribers: 0x10\n", ["decimal"]),
    ("/**:\n  ros__parameters:\n    duration: \"five\"\n", ["duration must be a float"]),
    (ALIAS_BOMB, ["aliases"]),
    ("/**:\n  ros__parameters:\n    durration: 5.0\n", ["unknown parameter 'durration'"]),
    ("- 1\n- 2\n", ["must map node names"]),
])
def test_bad_params_files_are_refused_before_rcl_reads_them(tmp_path: Path, text: str, words: list[str]) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    problem = params_file_problem(path, PLANT_TYPES, "iwm_plant")
    assert problem is not None
    for word in words:
        assert word in problem, problem
    # a second file that sets a value the first set right is still checked (not dropped)
    good = tmp_path / "good.yaml"
    good.write_text("/**:\n  ros__parameters:\n    duration: 3\n")
    assert _ros_args_problem(["x", "--ros-args", "--params-file", str(good)], lambda: PLANT_TYPES, "iwm_plant") is None
    assert _ros_args_problem(["x", "--ros-args", "--params-file", str(good), "--params-file", str(path)],
                             lambda: PLANT_TYPES, "iwm_plant") is not None


def test_one_params_file_for_the_whole_graph(tmp_path: Path) -> None:
    """A ``/**`` section may hold other nodes' parameters (a ROS habit); a name no node has, a
    section named for this node, and a ``-p`` of another node's parameter are still refused."""
    from iwm_controller.controller_node import parameter_types_of_node

    controller = parameter_types_of_node()
    shared = tmp_path / "graph.yaml"
    shared.write_text("/**:\n  ros__parameters:\n    duration: 30.0\n    road: C\n    output: bags/x\n"
                      "    c_sky1: 3000\n")
    assert params_file_problem(shared, controller, "iwm_controller") is None
    typo = tmp_path / "typo.yaml"
    typo.write_text("/**:\n  ros__parameters:\n    durration: 30.0\n")
    assert "did you mean duration" in str(params_file_problem(typo, controller, "iwm_controller"))
    own = tmp_path / "own.yaml"
    own.write_text("iwm_controller:\n  ros__parameters:\n    duration: 30.0\n")
    assert "unknown parameter 'duration'" in str(params_file_problem(own, controller, "iwm_controller"))
    assert "unknown parameter 'duration'" in str(override_problem(
        ["controller_node", "--ros-args", "-p", "duration:=30.0"], controller))
    bad_type = tmp_path / "bad.yaml"
    bad_type.write_text("/**:\n  ros__parameters:\n    duration: 30.0\n    c_sky1: fast\n")
    assert "c_sky1 must be a float" in str(params_file_problem(bad_type, controller, "iwm_controller"))


def test_an_empty_params_file_is_refused(tmp_path: Path) -> None:
    for text in ("", "# nothing\n", "{}\n"):
        path = tmp_path / "empty.yaml"
        path.write_text(text)
        assert "empty" in str(params_file_problem(path, PLANT_TYPES, "iwm_plant"))


def test_another_nodes_section_of_a_shared_params_file_is_left_to_that_node(tmp_path: Path) -> None:
    path = tmp_path / "all.yaml"
    path.write_text("iwm_road:\n  ros__parameters:\n    road: C\niwm_plant:\n  ros__parameters:\n    duration: 3.0\n")
    assert params_file_problem(path, PLANT_TYPES, "iwm_plant") is None


# -- properties: every bounded option accepts exactly its range --------------------------
@settings(max_examples=200, deadline=None)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30).map(float),
                 st.text(max_size=30)))
def test_a_bounded_float_accepts_exactly_its_range(value: object) -> None:
    import argparse
    import math

    parse = bounded_float(0.0, 250.0, "km/h", open_low=True)
    text = repr(value) if isinstance(value, float) else str(value)
    try:
        number = float(text)
    except ValueError:
        number = math.nan
    expected = math.isfinite(number) and 0.0 < number <= 250.0
    try:
        got = parse(text)
    except argparse.ArgumentTypeError as exc:
        assert not expected and "(0, 250] km/h" in str(exc) and len(str(exc)) < 400  # the text cut to 40
    else:
        assert expected and got == number


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.integers(-10**6, 10**6).map(str), st.text(max_size=25), st.integers(0, 10**40).map(str)))
def test_a_bounded_int_accepts_exactly_its_range(text: str) -> None:
    import argparse

    parse = bounded_int(2, 10_000)
    try:
        expected = 2 <= int(text) <= 10_000 and len(text) <= 20
    except ValueError:
        expected = False
    try:
        got = parse(text)
    except argparse.ArgumentTypeError as exc:
        assert not expected and "[2, 10000]" in str(exc)
    else:
        assert expected and got == int(text)


def _node_tables() -> list[tuple[str, dict[str, type]]]:
    from iwm_bag import recorder_node
    from iwm_controller import controller_node
    from iwm_plant import plant_params
    from iwm_road import road_node

    return [(module.__name__, parameter_types(module.PARAMETERS))
            for module in (plant_params, road_node, controller_node, recorder_node)]


@settings(max_examples=150, deadline=None)
@given(table=st.sampled_from(_node_tables()), data=st.data())
def test_any_override_of_any_node_parameter_is_taken_or_refused_by_its_type(table: tuple[str, dict[str, type]],
                                                                            data: st.DataObject) -> None:
    _, types = table
    name = data.draw(st.sampled_from(sorted(types)))
    value = data.draw(st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(-1e6, 1e6, allow_nan=False),
                                st.text(st.characters(codec="ascii", categories=("L", "N")), max_size=8)))
    text = ("true" if value else "false") if isinstance(value, bool) else repr(value) if isinstance(value, float) \
        else str(value)
    problem = override_problem(["node", "--ros-args", "-p", f"{name}:={text}"], types)
    from iwm_core.yaml_files import loads_yaml

    try:
        parsed = loads_yaml(text) if text else None
    except ConfigError:  # e.g. "00", YAML 1.1's octal: refused by the strict parser, so must be by the node
        ok = False
    else:
        ok = type(parsed) is types[name] or (types[name] is float and type(parsed) is int)
    assert (problem is None) == ok, (name, text, problem)


# -- processes: Ctrl-C honoured during start-up, one line, no traceback --------------------
@pytest.mark.parametrize(("package", "name"), [("iwm_plant", "plant_node"), ("iwm_controller", "controller_node"),
                                               ("iwm_road", "road_node"), ("iwm_bag", "recorder")])
def test_ctrl_c_during_start_up_ends_the_node_at_once(package: str, name: str, tmp_path: Path) -> None:
    args = ["-p", f"output:={tmp_path / 'bag'}"] if name == "recorder" else []
    proc = subprocess.Popen([exe(package, name), "--ros-args", "--log-level", "warn", *args],
                            env=graph_environment(90), cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)  # imports, the node's construction (numba, DDS discovery)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"{name} did not end within 15 s of Ctrl-C during start-up")
    assert proc.returncode == 0 and "Traceback" not in err and "RCLError" not in err, err


# -- processes: a stop is bounded even when the main thread never gets back to Python -------
_STUCK_NODE = """
import sys, time
from rclpy.node import Node
from iwm_runtime.spin import StopWatchdog, run_node

StopWatchdog.CLEANUP_GRACE = 1.0
where = sys.argv[1]

class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")

    def destroy_node(self):
        if where == "cleanup":
            time.sleep(3600)  # a node that never finishes going away
        if where == "gil":  # ... in a C call that keeps the GIL (rclpy's destroy calls do)
            import ctypes
            ctypes.PyDLL(None).sleep(3600)
        return super().destroy_node()

def hold_forever(executor, node, stop):
    print("running", flush=True)
    while True:
        time.sleep(3600)  # deaf to the stop request: the main thread held elsewhere

def loop(executor, node, stop):
    print("running", flush=True)

run_node(Stuck, "stuck_node", ["stuck_node"], loop=hold_forever if where == "loop" else loop,
         on_exit=lambda node, stop: 0, stop_grace=1.0)
"""


@pytest.mark.parametrize(("where", "status"), [("loop", 1), ("cleanup", 0)])
def test_a_stop_that_hangs_is_ended_with_the_stacks_printed(where: str, status: int, tmp_path: Path) -> None:
    """A main thread that never returns to the interpreter (CI saw a road node still running
    30 s after SIGINT): the watchdog ends the process a grace period after the signal (or
    after the exit work, when the cleanup hangs), says so in one line and prints where each
    thread was; the status is the node's own when its exit work was done, else 1."""
    script = tmp_path / "stuck.py"
    script.write_text(_STUCK_NODE)
    proc = subprocess.Popen([sys.executable, str(script), where], env=graph_environment(91), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        if where == "loop":
            assert proc.stdout.readline().strip() == "running"  # the node is up; the stop must come now
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == status, err
    what = "the stop signal" if where == "loop" else "the end of the run"
    assert "stuck_node: error: not ended" in err and f"after {what}: leaving now (exit status {status})" in err, err
    assert ("hold_forever" if where == "loop" else "destroy_node") in err, err  # the stack says where it hung


def test_a_cleanup_that_keeps_the_gil_is_ended_by_the_c_watchdog(tmp_path: Path) -> None:
    """A destroy call that hangs in C holding the GIL (a road node of four graphs at once hung
    14 min in Fast DDS's shutdown): the Python watchdog cannot run, faulthandler's can; the
    process ends GIL_BACKSTOP s after the Python watchdog's deadline, status 1, stacks printed."""
    script = tmp_path / "stuck.py"
    script.write_text(_STUCK_NODE)
    start = time.monotonic()
    proc = subprocess.run([sys.executable, str(script), "gil"], env=graph_environment(92), capture_output=True,
                          text=True, timeout=60)
    took = time.monotonic() - start
    assert proc.returncode == 1, proc.stderr
    assert "Timeout" in proc.stderr and "destroy_node" in proc.stderr, proc.stderr  # faulthandler's dump
    assert took < 1.0 + StopWatchdog.GIL_BACKSTOP + 15.0, took  # CLEANUP_GRACE 1 s here, start-up on top


_UNRAISABLE = """
import weakref
from iwm_runtime.spin import StopRequest

stop = StopRequest()
stop.signals = {signals}  # as after a Ctrl-C during start-up
stop.install("probe")

def interrupted(_ref):
    raise KeyboardInterrupt  # what the handler raises, here inside a weakref callback

class Thing:
    pass

thing = Thing()
ref = weakref.ref(thing, interrupted)
del thing  # CPython cannot raise from the callback: it calls sys.unraisablehook
print("went on", flush=True)
"""


@pytest.mark.parametrize(("signals", "quiet"), [(1, True), (0, False)])
def test_a_stop_request_raised_where_python_cannot_take_it_prints_no_traceback(signals: int, quiet: bool) -> None:
    # a Ctrl-C that lands in an import lock's callback during start-up printed "Exception
    # ignored ... Traceback" (CI, plant_node); the request stands and the node ends at its
    # loop's first check. Without a stop request the same exception is still reported.
    probe = subprocess.run([sys.executable, "-c", _UNRAISABLE.format(signals=signals)], capture_output=True,
                           text=True, timeout=60)
    assert probe.returncode == 0 and "went on" in probe.stdout, probe.stderr
    assert ("Traceback" not in probe.stderr) == quiet, probe.stderr


def test_every_commands_option_has_help_and_its_default() -> None:
    import importlib
    import pkgutil

    import iwm_core.cli as cli

    for info in pkgutil.iter_modules(cli.__path__):
        parser = getattr(importlib.import_module(f"iwm_core.cli.{info.name}"), "build_parser", None)
        if parser is None:
            continue
        p = parser()
        missing = [a.option_strings or [a.dest] for a in p._actions if not a.help and a.dest != "help"]
        assert not missing, (info.name, missing)
        text = p.format_help()
        if info.name == "tune":
            assert "in [0, 2000] (default 60)" in text and "(default 40)" in text  # --population, --generations
