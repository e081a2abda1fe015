"""toppra, imported without matplotlib's pyplot.

toppra imports ``matplotlib.pyplot`` when it is imported, for plotting helpers
that tamp-tether never calls. That import took 0.53 s and 16 MiB of resident
memory in every process that plans or times a plan (measured on 2026-12-25,
with numpy and scipy already imported).

While toppra is imported here, ``matplotlib.pyplot`` is a stand-in
(:class:`_DeferredModule`). The first attribute read on it imports the real
module, so toppra's plotting helpers still work. Once toppra is in, the name is
free again: any ``import matplotlib.pyplot`` gets the real module, as the
keyframe viewer's does. Nothing changes when pyplot was imported before.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Iterator
from contextlib import contextmanager

_PYPLOT = "matplotlib.pyplot"


class _DeferredModule(types.ModuleType):
    """A module that imports the real one of its name when an attribute is first read."""

    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)  # the import system's probes: not a reason to load
        if sys.modules.get(self.__name__) is self:
            del sys.modules[self.__name__]
        return getattr(importlib.import_module(self.__name__), name)


@contextmanager
def _pyplot_deferred() -> Iterator[None]:
    if _PYPLOT in sys.modules:
        yield
        return
    stand_in = _DeferredModule(_PYPLOT)
    sys.modules[_PYPLOT] = stand_in
    try:
        yield
    finally:
        if sys.modules.get(_PYPLOT) is stand_in:
            del sys.modules[_PYPLOT]


def _import_toppra() -> tuple[types.ModuleType, types.ModuleType, types.ModuleType]:
    with _pyplot_deferred():
        import toppra
        import toppra.algorithm
        import toppra.constraint
    return toppra, toppra.algorithm, toppra.constraint


ta, talgo, tcon = _import_toppra()
