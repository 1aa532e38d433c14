"""The house's shape, as the README draws it: imports go one way between packages, and no two
modules import each other at run time (directly or round a cycle; a helper may name its
node's class for the type checker only)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PACKAGES = ("iwm_core", "iwm_msgs_py", "iwm_runtime", "iwm_road", "iwm_plant", "iwm_controller", "iwm_bag",
            "iwm_bringup")
NODE_BASE = {"iwm_core", "iwm_msgs_py", "iwm_runtime"}
# package -> the project's packages it may import: the 1 kHz nodes import none of each other nor the
# bag package; iwm_bringup (the launch file and the in-process harness) is the one that takes them all
ALLOWED = {"iwm_core": set(), "iwm_msgs_py": {"iwm_core"}, "iwm_runtime": {"iwm_core", "iwm_msgs_py"},
           "iwm_road": NODE_BASE, "iwm_plant": NODE_BASE, "iwm_controller": NODE_BASE, "iwm_bag": NODE_BASE,
           "iwm_bringup": NODE_BASE | {"iwm_road", "iwm_plant", "iwm_controller", "iwm_bag"}}
NODES = ("iwm_road", "iwm_plant", "iwm_controller")
# the bag package's offline half: read on machines without ROS, so no rclpy (nor the node runtime)
OFFLINE_BAG = ("read", "decode", "scoring", "write", "timing", "recovery", "metadata_check", "qos", "cli")


def test_the_nodes_import_no_bag_and_no_other_node() -> None:
    wrong = sorted((a, b) for a, targets in graph().items() if a.split(".")[0] in NODES for b in targets
                   if b.split(".")[0] in (*NODES, "iwm_bag", "iwm_bringup") and b.split(".")[0] != a.split(".")[0])
    assert not wrong, wrong


def test_the_offline_bag_tools_import_no_rclpy() -> None:
    found, offline = [], []
    for name, path in modules().items():
        parts = name.split(".")
        if parts[0] == "iwm_bag" and len(parts) > 1 and parts[1] in OFFLINE_BAG:
            offline.append(name)
            tree = ast.parse(path.read_text())
            roots = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                     for alias in node.names}
            roots |= {node.module.split(".")[0] for node in ast.walk(tree)
                      if isinstance(node, ast.ImportFrom) and node.module and node.level == 0}
            found += [f"{name}: {r}" for r in sorted(roots & {"rclpy", "iwm_runtime"})]
    assert not found, found
    assert "iwm_bag.read" in offline and "iwm_bag.cli.score" in offline  # the test sees them


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC / path.relative_to(SRC).parts[0]).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for package in PACKAGES:
        for path in (SRC / package / package).rglob("*.py"):
            found[module_name(path)] = path
    return found


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The project's modules ``name`` imports at module level or in functions (absolute and
    relative imports, and ``lazy_module("...")``, resolved to the longest known module name)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets: set[str] = set()
    tree = ast.parse(path.read_text(), filename=str(path))
    # imports under ``if TYPE_CHECKING:`` are for the type checker only: never run, no cycle
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and isinstance(block.test, ast.Name) and block.test.id == "TYPE_CHECKING"
                   for stmt in block.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            candidates = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            candidates = [f"{base}.{alias.name}" for alias in node.names] + [base]
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) == "lazy_module" and node.args \
                and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
            candidates = [node.args[0].value]  # imported on first use: still a dependency
        else:
            continue
        for candidate in candidates:
            while candidate and candidate not in known:
                candidate = candidate.rpartition(".")[0]
            if candidate and candidate != name:
                targets.add(candidate)
    return targets


def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imports_of(name, path, set(found)) for name, path in found.items()}


def test_packages_import_one_way() -> None:
    wrong = sorted((a, b) for a, targets in graph().items() for b in targets
                   if b.split(".")[0] != a.split(".")[0] and b.split(".")[0] not in ALLOWED[a.split(".")[0]])
    assert not wrong, wrong


def test_no_module_import_cycle() -> None:
    edges = graph()
    # a package's __init__ re-exporting its modules is not a cycle of meaning: drop those edges
    edges = {a: {b for b in targets if not (b.startswith(a + ".") and Path(modules()[a]).name == "__init__.py")}
             for a, targets in edges.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for start in sorted(edges):
        if start not in state and (cycle := visit(start)):
            raise AssertionError(" -> ".join(cycle))


# the core's rooms, bottom to top: a module imports another room's only from a lower rank (no
# arrow up, none sideways); the laws (control) sit below the closed loop (sim) that runs them
CORE_RANKS = {"": 0, "errors": 0, "lazy": 0, "yaml_files": 1, "physics": 2, "paper": 3, "control": 3, "graph": 3,
              "sim": 4, "loop": 4, "bag": 4, "optimize": 5, "study": 5, "plots": 5, "cli": 6, "precompile": 7}


def core_room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_the_core_imports_down_its_rooms() -> None:
    edges = graph()
    rooms = {core_room(a) for a in edges if a.startswith("iwm_core")}
    assert rooms <= set(CORE_RANKS), sorted(rooms - set(CORE_RANKS))  # a new room gets its rank here
    up = sorted(f"{a} -> {b}" for a, targets in edges.items() if a.startswith("iwm_core") for b in targets
                if b.startswith("iwm_core") and core_room(a) != core_room(b)
                and CORE_RANKS[core_room(b)] >= CORE_RANKS[core_room(a)])
    assert not up, up


def test_the_graph_is_read_from_the_sources() -> None:  # the two tests above see something
    edges = graph()
    assert "iwm_core.physics.plant" in edges and "iwm_core.physics.kernel" in edges["iwm_core.physics.plant"]
    assert any(t.startswith("iwm_core") for t in edges["iwm_plant.plant_node"])
    assert "iwm_bag.recorder_node" in edges["iwm_bringup.harness"]


DOCUMENTED = ("physics", "control", "sim", "optimize")  # the core's rooms with numpydoc on every public callable
ROS_LAYER = ("iwm_msgs_py", "iwm_runtime", "iwm_road", "iwm_plant", "iwm_controller", "iwm_bag", "iwm_bringup")


def undocumented_in(paths: list[Path]) -> list[str]:
    """The public callables of ``paths`` (what ``__all__`` exports, else every name without a
    leading underscore; functions and the public methods of classes) that take arguments but
    have no numpydoc ``Parameters`` section (python-control's habit)."""
    missing = []
    for path in paths:
        tree = ast.parse(path.read_text())
        exported = {elt.value for node in tree.body if isinstance(node, ast.Assign)
                    for target in node.targets if isinstance(target, ast.Name) and target.id == "__all__"
                    for elt in node.value.elts if isinstance(elt, ast.Constant)}  # type: ignore[attr-defined]
        for node in tree.body:
            if not isinstance(node, (ast.FunctionDef, ast.ClassDef)) or node.name.startswith("_") \
                    or (exported and node.name not in exported):
                continue
            members = [node] if isinstance(node, ast.FunctionDef) else \
                [m for m in node.body if isinstance(m, ast.FunctionDef) and not m.name.startswith("_")]
            for member in members:
                extra = [a for a in (member.args.vararg, member.args.kwarg) if a is not None]
                arguments = member.args.args + member.args.kwonlyargs + extra
                if member is not node:
                    arguments = arguments[1:]  # self
                if arguments and "Parameters\n----------" not in (ast.get_docstring(member) or ""):
                    missing.append(f"{path.name}:{member.lineno} {member.name}")
    return missing


def test_the_science_core_has_numpydoc_parameters_on_every_public_callable() -> None:
    paths = [p for part in DOCUMENTED for p in sorted((SRC / "iwm_core" / "iwm_core" / part).glob("*.py"))]
    assert len(paths) > 40  # the rooms are there
    assert not undocumented_in(paths), undocumented_in(paths)


def test_the_ros_layer_has_numpydoc_parameters_on_every_public_callable() -> None:
    paths = [p for package in ROS_LAYER for p in sorted((SRC / package / package).rglob("*.py"))]
    assert len(paths) > 40
    assert not undocumented_in(paths), undocumented_in(paths)


def test_the_node_modules_leave_numba_and_scipy_for_first_use() -> None:
    # numba (1.5 s with the compiled kernel's load) and scipy's fft and linalg (0.3-0.6 s each)
    # load on first use: --help, the road node and the recorder never pay for them
    import subprocess
    import sys

    heavy = ("numba", "scipy.fft", "scipy.linalg")
    code = ("import sys, iwm_plant.loop, iwm_road.road_node, iwm_bag.recorder_node, iwm_controller.controller_node\n"
            f"print([m for m in {heavy!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


MAX_FUNCTION, MAX_KERNEL, MAX_CLASS = 60, 100, 250  # lines, first to last as ast gives them


def test_no_function_or_class_is_too_long() -> None:
    """A function of at most 60 lines (a numba kernel 100), a class of at most 250, docstrings
    included: a longer one holds more than one idea."""
    long = []
    for package in PACKAGES:
        for path in sorted((SRC / package / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    kernel = any("jit" in ast.unparse(d) for d in node.decorator_list)
                    limit = MAX_KERNEL if kernel else MAX_FUNCTION
                elif isinstance(node, ast.ClassDef):
                    limit = MAX_CLASS
                else:
                    continue
                lines = (node.end_lineno or node.lineno) - node.lineno + 1
                if lines > limit:
                    long.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name} {lines} > {limit}")
    assert not long, long
