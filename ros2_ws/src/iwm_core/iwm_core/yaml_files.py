"""The one YAML loader of every configuration file (parameters, gains, motor, limits, dampers,
study specs, ROS parameter files, a bag's metadata.yaml).

Checked at the boundary, each with one line naming the file and what is wrong (never its
contents): the path is a regular file, at most MAX_BYTES, UTF-8 text, valid YAML, nested at
most MAX_DEPTH deep, with no anchors or aliases (an alias bomb expands a few hundred bytes
into billions of nodes: PyYAML builds it, and any walk over it hangs), no key twice in a
mapping (PyYAML keeps the last silently), numbers written in decimal (PyYAML's YAML 1.1
reads ``0x10`` as 16, ``017`` as 15, ``1_000`` as 1000 and ``1:20`` as 80), integers within
int64 and floats within a double's range, each at most MAX_NUMBER_CHARS characters.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import yaml

from iwm_core.errors import ConfigError

__all__ = ["CONFIG_DIR", "MAX_BYTES", "MAX_DEPTH", "MAX_NUMBER_CHARS", "load_yaml", "loads_yaml"]

CONFIG_DIR = Path(__file__).parent / "config"  # the shipped configuration files (installed with the package)

MAX_BYTES = 1 << 20
MAX_DEPTH = 16
MAX_NUMBER_CHARS = 64  # a double needs 24; more is a mistake or an attack (int() of 10**5 digits raises)
INT64 = 1 << 63
# decimal only: no leading zeros (YAML 1.1 reads 017 as octal 15), no 0x, 0b, _ or sexagesimal
_DECIMAL = re.compile(r"^[-+]?((0|[1-9]\d*)(\.\d*)?|\.\d+)([eE][-+]?\d+)?$|^[-+]?\.(inf|Inf|INF)$|^\.(nan|NaN|NAN)$")


# libyaml's parser where PyYAML was built with it: the pure-Python one took 0.1 s a file of
# a node's start-up (five files); the checks below are the same on either
_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _StrictLoader(_SafeLoader):  # type: ignore[misc, valid-type]
    """SafeLoader that refuses duplicate keys and non-decimal numbers."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)  # type: ignore[no-untyped-call]
            if key in seen:
                raise ConfigError(f"key {key!r} appears twice (line {key_node.start_mark.line + 1})")
            seen.add(key)
        mapping: dict[Any, Any] = super().construct_mapping(node, deep=deep)
        return mapping

    def _decimal(self, node: yaml.ScalarNode) -> None:
        line = node.start_mark.line + 1
        if len(str(node.value)) > MAX_NUMBER_CHARS:
            raise ConfigError(f"a number of more than {MAX_NUMBER_CHARS} characters (line {line})")
        if not _DECIMAL.match(str(node.value)):
            raise ConfigError(f"a number not written in decimal (line {line}): write e.g. 16, 0.5 or 1.5e3")


def _int(loader: _StrictLoader, node: yaml.ScalarNode) -> int:
    loader._decimal(node)
    value = int(node.value)
    if not -INT64 <= value < INT64:
        raise ConfigError(f"an integer beyond the 64-bit range (line {node.start_mark.line + 1})")
    return value


def _float(loader: _StrictLoader, node: yaml.ScalarNode) -> float:
    loader._decimal(node)
    value: float = loader.construct_yaml_float(node)  # type: ignore[no-untyped-call]
    if math.isinf(value) and "inf" not in str(node.value).lower():
        raise ConfigError(f"a number beyond a double's range (line {node.start_mark.line + 1})")
    return value


# YAML 1.2 floats too: 1e5 and 1e400 are numbers (YAML 1.1 reads them as text, so a huge
# exponent would slip past the range check as a string)
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(r"^[-+]?(\d+(\.\d*)?|\.\d+)[eE][-+]?\d+$"),
                                    list("-+0123456789."))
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


def _no_anchors(text: str) -> None:
    """Refuse anchors and aliases before anything is built (one linear pass of events)."""
    for event in yaml.parse(text, Loader=_SafeLoader):
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            line = event.start_mark.line + 1 if event.start_mark is not None else "?"
            raise ConfigError(f"anchors and aliases (&, *) are not allowed (line {line})")


def loads_yaml(text: str, what: str = "parameter file") -> Any:
    """The document in ``text``, checked as ``load_yaml`` checks a file; ConfigError naming
    ``what`` otherwise."""
    try:
        _no_anchors(text)
        loader = _StrictLoader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            if _depth(node) > MAX_DEPTH:
                raise ConfigError(f"nested deeper than {MAX_DEPTH} levels")
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except ConfigError as exc:
        raise ConfigError(f"{what}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{what}: nested deeper than {MAX_DEPTH} levels") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{what}: not valid YAML{where}") from None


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
        with path.open("rb") as stream:  # a /proc or device file may say 0 bytes and give more
            data = stream.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            raise ConfigError(f"{what} {path}: more than {MAX_BYTES} bytes")
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {path}: not UTF-8 text") from None
    except OSError as exc:
        raise ConfigError(f"{what} {path}: cannot be read ({exc.strerror})") from None
    return loads_yaml(text, f"{what} {path}")
