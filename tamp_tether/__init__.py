"""tamp-tether: task and motion planning for tethered tools with four arms.

The pipeline (one direction):
``Scenario -> World -> TaskPlan -> grounded motion -> AssistantPlan -> TimedPlan
-> ValidationReport -> plan file``. See ``docs/architecture.md``.

The Python API (``docs/api.md``): :func:`load_scenario`, :func:`build_world`,
:func:`solve` (a :class:`Plan`), :func:`validate` (a :class:`Report`),
:func:`write_replay`. They are imported on first use, so that ``import
tamp_tether.<module>`` (the CLI, the gadget plugins) stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: name -> the module that defines it
_API = {
    "Plan": "tamp_tether.api",
    "build_world": "tamp_tether.api",
    "load_scenario": "tamp_tether.api",
    "solve": "tamp_tether.api",
    "validate": "tamp_tether.api",
    "write_replay": "tamp_tether.api",
    "Report": "tamp_tether.validator",
    "Violation": "tamp_tether.validator",
    "World": "tamp_tether.world.world",
}

__all__ = ["Plan", "Report", "Violation", "World", "__version__", "build_world",
           "load_scenario", "solve", "validate", "write_replay"]

if TYPE_CHECKING:
    from tamp_tether.api import Plan, build_world, load_scenario, solve, validate, write_replay
    from tamp_tether.validator import Report, Violation
    from tamp_tether.world.world import World


def __getattr__(name: str) -> Any:
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tamp_tether' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
