"""The one YAML loader of every configuration file (parameters, gains, motor, limits, dampers).

Checked at the boundary, each with one line naming the file and what is wrong: the path is
a regular file, at most MAX_BYTES, UTF-8 text, valid YAML, nested at most MAX_DEPTH deep,
with no key twice in a mapping (PyYAML keeps the last silently) and numbers written in
decimal (PyYAML's YAML 1.1 reads ``0x10`` as 16, ``017`` as 15, ``1_000`` as 1000 and
``1:20`` as 80).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

__all__ = ["MAX_BYTES", "MAX_DEPTH", "load_yaml"]

MAX_BYTES = 1 << 20
MAX_DEPTH = 16
# decimal only: no leading zeros (YAML 1.1 reads 017 as octal 15), no 0x, 0b, _ or sexagesimal
_DECIMAL = re.compile(r"^[-+]?((0|[1-9]\d*)(\.\d*)?|\.\d+)([eE][-+]?\d+)?$|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$")


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and non-decimal numbers."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)  # type: ignore[no-untyped-call]
            if key in seen:
                raise ConfigError(f"key {key!r} appears twice (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def _decimal(self, node: yaml.ScalarNode) -> None:
        if not _DECIMAL.match(str(node.value)):
            raise ConfigError(f"{node.value!r} (line {node.start_mark.line + 1}): write numbers in decimal")


def _int(loader: _StrictLoader, node: yaml.ScalarNode) -> int:
    loader._decimal(node)
    return int(node.value)


def _float(loader: _StrictLoader, node: yaml.ScalarNode) -> float:
    loader._decimal(node)
    return loader.construct_yaml_float(node)  # type: ignore[no-any-return, no-untyped-call]


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _int)
_StrictLoader.add_constructor("tag:yaml.org,2002:float", _float)


def _depth(node: yaml.Node) -> int:
    deepest, stack = 0, [(node, 1)]
    while stack:  # iterative: a deep document must not exhaust the stack
        current, depth = stack.pop()
        deepest = max(deepest, depth)
        if isinstance(current, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in current.value)
        elif isinstance(current, yaml.MappingNode):
            stack.extend((child, depth + 1) for pair in current.value for child in pair)
    return deepest


def load_yaml(path: Path, what: str = "parameter file") -> Any:
    """The document in ``path``; ConfigError naming ``what`` and the file otherwise."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{what} {path}: does not exist")
    if not path.is_file():
        raise ConfigError(f"{what} {path}: is not a regular file")
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise ConfigError(f"{what} {path}: {size} bytes, more than {MAX_BYTES}")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {path}: not UTF-8 text") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path}: cannot be read ({exc.strerror})") from None
    try:
        node = yaml.compose(text, Loader=_StrictLoader)
        if node is not None and _depth(node) > MAX_DEPTH:
            raise ConfigError(f"nested deeper than {MAX_DEPTH} levels")
        return _StrictLoader(text).get_single_data() if node is not None else None  # type: ignore[no-untyped-call]
    except ConfigError as exc:
        raise ConfigError(f"{what} {path}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{what} {path}: nested deeper than {MAX_DEPTH} levels") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{what} {path}: not valid YAML{where}") from None
