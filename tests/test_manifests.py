"""Package manifests tell the truth: every module a package imports is declared in its
package.xml (an exec_depend by rosdep key, or a pip requirement with no rosdep key), and
each executable is installed by the package whose code it runs."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
# import name -> rosdep key (ROS packages are their own key)
ROSDEP = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "numba": "python3-numba",
          "matplotlib": "python3-matplotlib", "websockets": "python3-websockets"}
PIP_NAME = {"foxglove": "foxglove-sdk"}  # import name -> PyPI name, where they differ


def imported_modules(package: str) -> set[str]:
    names: set[str] = set()
    if package == "iwm_msgs_py":  # message_class imports the recorded topics' types by name
        from iwm_msgs_py.graph import ALL_TOPICS

        names |= {msgtype.split("/")[0] for msgtype in ALL_TOPICS.values()}
    for path in (SRC / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {package, "__future__"}


def declared(package: str) -> tuple[set[str], set[str]]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    depends = {e.text or "" for tag in ("exec_depend", "depend") for e in root.iter(tag)}
    pip = set(" ".join(e.text or "" for e in root.iter("pip_requirements")).split())
    return depends, pip


def test_every_package_is_found() -> None:
    assert PACKAGES == ["iwm_bag", "iwm_bringup", "iwm_controller", "iwm_core", "iwm_msgs_py", "iwm_plant", "iwm_road",
                        "iwm_runtime"]


@pytest.mark.parametrize("package", PACKAGES)
def test_every_import_is_declared(package: str) -> None:
    depends, pip = declared(package)
    missing = sorted(m for m in imported_modules(package)
                     if ROSDEP.get(m, m) not in depends and PIP_NAME.get(m, m) not in pip)
    assert not missing, f"{package}/package.xml does not declare {missing}"


@pytest.mark.parametrize("package", PACKAGES)
def test_nothing_declared_is_unused(package: str) -> None:
    depends, pip = declared(package)
    used = {ROSDEP.get(m, m) for m in imported_modules(package)} | imported_modules(package) | \
        {PIP_NAME.get(m, m) for m in imported_modules(package)}
    unused = sorted(d for d in depends | pip if d not in used)
    assert not unused, f"{package}/package.xml declares {unused}, which its code does not import"


@pytest.mark.parametrize("package", PACKAGES)
def test_executables_run_their_own_package_s_code(package: str) -> None:
    tree = ast.parse((SRC / package / "setup.py").read_text())
    scripts = [ast.literal_eval(n) for n in ast.walk(tree) if isinstance(n, ast.List)
               for n in n.elts if isinstance(n, ast.Constant) and isinstance(n.value, str) and " = " in n.value]
    for entry in scripts:
        name, target = (part.strip() for part in entry.split("="))
        assert target.startswith(f"{package}."), f"{package} installs {name}, which runs {target}"
    package_data = [n.value for n in ast.walk(tree) if isinstance(n, ast.keyword) and n.arg == "package_data"]
    for mapping in package_data:  # each pattern matches something
        assert isinstance(mapping, ast.Dict)
        for patterns in mapping.values:
            for pattern in ast.literal_eval(patterns):
                assert list((SRC / package / package).glob(pattern)), f"{package}: package_data {pattern} is empty"
