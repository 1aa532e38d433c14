"""Every command line of README.md and docs/ as written: its executable exists, its options parse
with the command's own parser (values, ranges and choices), the files it names exist, and each
``ros2 run`` node's ``-p`` and ``--params-file`` are parameters that node declares with allowed
values. Commands are parsed, not run (``tune`` takes minutes); the ones that run are tested
elsewhere (the main job, the harness example, the by-hand graph: ``test_installed_graph``)."""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import importlib.util
import io
import itertools
import re
import runpy
import shlex
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from iwm_core.yaml_files import loads_yaml
from iwm_runtime.params import Param, check, params_file_problem

TOP = Path(__file__).resolve().parents[1]
WS = TOP / "ros2_ws"
PAGES = (TOP / "README.md", *sorted((TOP / "docs").glob("*.md")))
# the project's commands (console scripts, also `ros2 run <package> <name>`)
COMMANDS = ("simulate", "optimize", "tune", "sweep", "ceiling", "table5", "score", "recover", "replay")
NODES = ("plant_node", "road_node", "controller_node", "recorder")
# what a page may name that is not this project's to check: the ROS 2 CLI of a real install (not on
# this machine: no ros2cli wheel), Dask's own CLI, the shell's
FOREIGN = ("ros2 bag", "ros2 launch", "dask ", "source ", "colcon ", "cd ", "git ")


@dataclass(frozen=True)
class DocCommand:
    page: str
    line: str
    fenced: bool  # a line of a fenced shell block (a whole command) or a span in the prose (maybe a fragment)
    refused: bool = False  # shown as refused (a row of a table of bad inputs saying "refused")

    def __str__(self) -> str:
        return f"{self.page}: {self.line}"


def _fenced_lines(text: str) -> Iterator[str]:
    for block in re.finditer(r"```(\w*)\n(.*?)```", text, re.S):
        if block.group(1) not in ("bash", "sh", "shell", "console"):
            continue
        for line in block.group(2).splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip().removesuffix("&").strip()
            if line and not line.startswith("#"):
                yield line


def _is_command(text: str) -> bool:
    """A command line, not a mention of a tool ("`ros2 run`" alone names how nodes start)."""
    words = text.split()
    if words[0] == "ros2" and words[1:2] == ["run"]:
        return len(words) >= 4
    return words[0] in (*COMMANDS, "ros2", "python", "bash") and len(words) > 1


def doc_commands() -> list[DocCommand]:
    """Every command line of the pages: fenced shell lines and prose spans that start with a command."""
    found: list[DocCommand] = []
    for page in PAGES:
        text = page.read_text()
        name = str(page.relative_to(TOP))
        found += [DocCommand(name, line, True) for line in _fenced_lines(text)]
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        for line in prose.splitlines():
            refused = line.startswith("|") and "refused" in line
            found += [DocCommand(name, m.group(1), False, refused) for m in re.finditer(r"`([^`\n]+)`", line)
                      if _is_command(m.group(1))]
    return found


def _synopsis(line: str) -> bool:
    """A usage synopsis, not a command: alternatives and optional parts ("{a,b}", "[--x]", "a | b")."""
    return bool(re.search(r"[{}\[\]]| \| |\.\.\.", line))


# -- parsing a command with its own parser, without running it ----------------------------------
class _Parsed(BaseException):
    """Raised once a command's parser has accepted its arguments (BaseException: no command's
    error handling takes it for its own)."""

    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__()
        self.parser = parser


@contextlib.contextmanager
def _stop_after_parsing(before: bool = False) -> Iterator[None]:
    """The command's argparse stops the command once it has parsed (``before``: as it starts to)."""
    original_args, original_known = argparse.ArgumentParser.parse_args, argparse.ArgumentParser.parse_known_args
    depth = [0]

    def parse_args(self: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> Any:
        if before:
            raise _Parsed(self)
        depth[0] += 1
        try:
            original_args(self, *args, **kwargs)
        finally:
            depth[0] -= 1
        raise _Parsed(self)

    def parse_known_args(self: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> Any:
        if depth[0]:  # inside parse_args (or a subparser): argparse's own work
            return original_known(self, *args, **kwargs)
        if before:
            raise _Parsed(self)
        original_known(self, *args, **kwargs)
        raise _Parsed(self)

    argparse.ArgumentParser.parse_args = parse_args  # type: ignore[method-assign,assignment]
    argparse.ArgumentParser.parse_known_args = parse_known_args  # type: ignore[method-assign,assignment]
    try:
        yield
    finally:
        argparse.ArgumentParser.parse_args = original_args  # type: ignore[method-assign]
        argparse.ArgumentParser.parse_known_args = original_known  # type: ignore[method-assign]


def _command_main(name: str) -> Callable[[list[str]], Any]:
    """The command's entry, taking its arguments (without the program's name)."""
    if name == "replay":
        from iwm_bag.replay_node import parse_options
        return lambda args: parse_options(["replay", *args])
    modules = {"score": "iwm_bag.cli.score", "recover": "iwm_bag.cli.recover"}
    module = importlib.import_module(modules.get(name, f"iwm_core.cli.{name}"))
    return module.main  # type: ignore[no-any-return]


def _parse(run: Callable[[], Any], what: str, before: bool = False) -> argparse.ArgumentParser:
    """The parser ``run`` built, once it accepted its arguments; a refusal fails the test naming
    ``what`` and the parser's reason."""
    said = io.StringIO()
    try:
        with _stop_after_parsing(before), contextlib.redirect_stderr(said):
            status = run()  # a command's main returns argparse's exit status
    except _Parsed as parsed:
        return parsed.parser
    except SystemExit as exc:
        status = exc.code
    pytest.fail(f"{what}: its parser refused it (status {status}): {said.getvalue().strip()[-300:]}")


def _script(path: Path, args: list[str]) -> Callable[[], Any]:
    def run() -> None:  # the script's own __main__, to its argparse
        argv = sys.argv
        sys.argv = [str(path), *args]
        try:
            runpy.run_path(str(path), run_name="__main__")
        finally:
            sys.argv = argv
    return run


def _options(words: list[str]) -> list[str]:
    return [w.partition("=")[0] for w in words if w.startswith("--") and len(w) > 2]


def _check_parsed(parser: argparse.ArgumentParser, words: list[str], cmd: DocCommand) -> None:
    unknown = [o for o in _options(words) if o not in parser._option_string_actions]
    assert not unknown, f"{cmd}: no option {', '.join(unknown)}"


def _run_argv(main: Callable[[list[str]], Any], words: list[str], cmd: DocCommand) -> None:
    try:  # parsed as the command parses it
        _parse(lambda: main(words), str(cmd))
    except pytest.fail.Exception as refused:
        # a span of the prose may be a fragment ("score --timing", no bag): then each option it names exists
        if cmd.fenced or not re.search("arguments are required|expected one argument", str(refused)):
            raise
        _check_parsed(_parse(lambda: main(words), str(cmd), before=True), words, cmd)


# -- a node's ROS arguments ----------------------------------------------------------------------
def _node_table(executable: str) -> dict[str, Param]:
    module = {"plant_node": "iwm_plant.plant_params", "road_node": "iwm_road.road_node",
              "controller_node": "iwm_controller.controller_node", "recorder": "iwm_bag.recorder_node"}[executable]
    specs: tuple[Param, ...] = importlib.import_module(module).PARAMETERS
    return {spec.name: spec for spec in specs}


def _node_types(executable: str) -> dict[str, type]:
    module = {"plant_node": "iwm_plant.loop", "road_node": "iwm_road.road_node",
              "controller_node": "iwm_controller.controller_node", "recorder": "iwm_bag.recorder_node"}[executable]
    types: dict[str, type] = importlib.import_module(module).parameter_types_of_node()
    return types


def _check_ros_args(executable: str, ros: list[str], cmd: DocCommand) -> None:
    table, types = _node_table(executable), _node_types(executable)
    for flag, value in itertools.pairwise(ros):
        if flag in ("-p", "--param"):
            name, _, text = value.partition(":=")
            assert name in types, f"{cmd}: {executable} has no parameter {name!r}"
            if name in table:
                problem = check(table[name], loads_yaml(text, f"-p {name}"))
                assert problem is None, f"{cmd}: {problem}"
        elif flag == "--params-file":
            path = WS / value if not Path(value).is_absolute() else Path(value)
            assert path.is_file(), f"{cmd}: no file {value} (from ros2_ws/, where `ros2 run` runs)"
            problem = params_file_problem(path, types, {"plant_node": "iwm_plant", "road_node": "iwm_road",
                                                        "controller_node": "iwm_controller",
                                                        "recorder": "iwm_recorder"}[executable])
            assert problem is None, f"{cmd}: {problem}"


def _installed(package: str, executable: str) -> bool:
    return (WS / "install" / package / "lib" / package / executable).is_file()


def _console_scripts() -> dict[str, str]:
    """executable -> package, from every package's setup.py."""
    found = {}
    for setup in sorted(WS.glob("src/*/setup.py")):
        for node in ast.walk(ast.parse(setup.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and re.match(r"^\w+ = [\w.]+:\w+$",
                                                                                           node.value):
                found[node.value.split(" = ")[0]] = setup.parent.name
    return found


# -- the checks ----------------------------------------------------------------------------------
def _check_files(words: list[str], cmd: DocCommand) -> None:
    """A repository file a command names (a config, a spec, a script) exists."""
    for word in words:
        value = word.partition(":=")[2] or word.partition("=")[2] or word
        if re.search(r"\.(yaml|json|py|xml|sh)$", value) and "/" in value and not re.search(r"[A-Z]{2,}", value):
            candidates = (TOP / value, WS / value)
            assert any(p.exists() for p in candidates), f"{cmd}: no file {value}"


def check_command(cmd: DocCommand) -> None:
    words = shlex.split(cmd.line)
    if "--" in words:  # a command run by another (benchmarks/load.py ... -- bash scripts/run): both checked
        inner = words[words.index("--") + 1:]
        check_command(DocCommand(cmd.page, shlex.join(inner), cmd.fenced))
        words = words[:words.index("--") + 1]
    _check_files(words, cmd)
    head = words[0]
    if head == "bash":
        script = TOP / words[1]
        assert script.is_file(), f"{cmd}: no script {words[1]}"
        text = script.read_text()
        for option in _options(words[2:]):
            assert option in text, f"{cmd}: {words[1]} takes no {option}"
    elif head == "python" and words[1] == "-m":
        assert importlib.util.find_spec(words[2]) is not None, f"{cmd}: no module {words[2]}"
    elif head == "python":
        script = TOP / words[1]
        assert script.is_file(), f"{cmd}: no script {words[1]}"
        if cmd.fenced or len(words) > 2:
            _run_argv(lambda args: _script(script, args)(), words[2:], cmd)
    elif head == "ros2":
        assert words[1] == "run", f"{cmd}: not a `ros2 run` line"
        package, executable = words[2], words[3]
        assert _console_scripts().get(executable) == package, f"{cmd}: {package} has no executable {executable}"
        assert _installed(package, executable), f"{cmd}: not where `ros2 run` looks (ros2_ws/install/{package}/lib)"
        own, ros = (words[4:words.index("--ros-args")], words[words.index("--ros-args") + 1:]) \
            if "--ros-args" in words else (words[4:], [])
        if executable in NODES:
            _check_ros_args(executable, ros, cmd)
        else:
            _run_argv(_command_main(executable), own, cmd)
    else:
        _run_argv(_command_main(head), words[1:], cmd)


def _checkable() -> list[DocCommand]:
    return [c for c in doc_commands() if not c.line.startswith(FOREIGN) and not _synopsis(c.line)]


def test_the_pages_hold_commands_and_this_test_finds_them() -> None:
    found = doc_commands()
    lines = {c.line for c in found}
    assert "bash scripts/run" in lines and "bash scripts/test" in lines  # README's two commands
    assert "ros2 run iwm_bag recorder --ros-args -p output:=bags/run" in lines
    assert "simulate --road drive --controller hybrid" in lines  # a span of the prose
    assert len(_checkable()) >= 60


@pytest.mark.parametrize("cmd", [c for c in _checkable() if not c.refused], ids=str)
def test_every_command_line_of_the_docs_runs_as_written(cmd: DocCommand) -> None:
    check_command(cmd)


@pytest.mark.parametrize("cmd", [c for c in _checkable() if c.refused], ids=str)
def test_every_command_the_docs_show_refused_is_refused_naming_the_allowed_range(cmd: DocCommand,
                                                                                  tmp_path: Path) -> None:
    # run for real (the docs say: refused before any work), from an empty folder
    words = shlex.split(cmd.line)
    assert words[0] in COMMANDS, f"{cmd}: not a command of this project"
    done = subprocess.run(words, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "must be" in done.stderr and len(done.stderr.strip().splitlines()) == 1, \
        f"{cmd}: status {done.returncode}, {done.stderr[-300:]!r}"


def test_a_command_the_docs_get_wrong_is_caught() -> None:
    # the check itself can fail: a removed option, a wrong value, a missing file, an undeclared parameter
    bad = ["simulate --road Q", "score bags/run --segmnt 10", "sweep docs/results/none/spec.yaml",
           "ros2 run iwm_plant plant_node --ros-args -p duraton:=30",
           "ros2 run iwm_plant plant_node --ros-args -p duration:=-1",
           "ros2 run iwm_road road_node --ros-args --params-file install/iwm_road/share/iwm_road/config/no.yaml",
           "python benchmarks/realtime.py --duraton 30", "bash scripts/run --fast", "ros2 run iwm_plant simulate"]
    for line in bad:
        with pytest.raises((AssertionError, pytest.fail.Exception)):
            check_command(DocCommand("test", line, True))
    with pytest.raises(pytest.fail.Exception, match="invalid choice: 'Q'"):  # in the prose too
        check_command(DocCommand("test", "simulate --road Q", False))
