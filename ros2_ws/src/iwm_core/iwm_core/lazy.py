"""Modules imported on first use.

numba's import and the load of the compiled kernel take 1-2 s of a process's start, scipy's
fft and linalg 0.3-0.6 s each (measured: ``python -X importtime``, cProfile of a node's
construction); ``--help``, the road node and the recorder need none of them.

``lazy_module(name)`` is a stand-in that imports the module on its first attribute read and
keeps each attribute it hands out, so a hot loop reads a plain attribute. It is not put in
``sys.modules``: ``importlib.util.LazyLoader``'s modules are, and the first rclpy log call
(``inspect.getmodule`` reads every module's ``__file__``) loaded them all.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

__all__ = ["lazy_module"]


class _Deferred:
    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:  # only for names not yet kept
        value = getattr(importlib.import_module(self._name), attr)
        setattr(self, attr, value)
        return value

    def __repr__(self) -> str:
        return f"<module {self._name!r}, imported on first use>"


def lazy_module(name: str) -> ModuleType:
    """The module ``name``, imported when one of its attributes is first read.

    Parameters
    ----------
    name : str
        The module's full dotted name.

    Returns
    -------
    ModuleType
        A stand-in whose attributes are the module's (typed as the module by the callers'
        ``TYPE_CHECKING`` import).
    """
    return _Deferred(name)  # type: ignore[return-value]
