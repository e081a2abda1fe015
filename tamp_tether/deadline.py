"""The wall-clock safety cap of one run (``solve --timeout``, ``planner.time_limit``).

No planner decision depends on the clock: every search is bounded by a work
budget (iterations, expansions, replans), so the same scenario and seed give the
same plan on a fast or a busy machine. The cap only ends a run that is taking too
long: the loops call :func:`check` (or poll :func:`expired` where they cannot
raise, e.g. inside OMPL's termination condition) and the run stops with
:class:`~tamp_tether.errors.PlanningTimeout`, which the CLI writes as
``status: timeout``.

The cap is carried by a :class:`contextvars.ContextVar`, set by :func:`time_cap`
around one run: cancellation is the one concern that crosses every stage, and a
context variable keeps it out of every signature without a process-wide global
(two runs in two threads or contexts each see their own cap).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

from tamp_tether.errors import PlanningTimeout


@dataclass(frozen=True)
class _Cap:
    end: float  # time.monotonic() at which the run must stop
    limit: float  # [s]


_cap: ContextVar[_Cap | None] = ContextVar("tamp_tether_time_cap", default=None)


@contextmanager
def time_cap(seconds: float | None) -> Iterator[None]:
    """Run the block under a wall-clock cap of ``seconds`` (None: no cap). A cap set
    outside stays in force when it ends sooner."""
    outer = _cap.get()
    if seconds is None:
        yield
        return
    cap = _Cap(time.monotonic() + float(seconds), float(seconds))
    if outer is not None and outer.end < cap.end:
        cap = outer
    token = _cap.set(cap)
    try:
        yield
    finally:
        _cap.reset(token)


def expired() -> bool:
    """Whether the current run is past its cap (False without a cap)."""
    cap = _cap.get()
    return cap is not None and time.monotonic() > cap.end


def check(where: str, last: str = "") -> None:
    """Raise PlanningTimeout when the current run is past its cap.

    Args:
        where: The stage and place, for the message ("Alg. 1 at sample 120").
        last: The best diagnosis so far (e.g. the last failure), if any.
    """
    cap = _cap.get()
    if cap is not None and time.monotonic() > cap.end:
        raise PlanningTimeout(cap.limit, where, last)


def remaining() -> float | None:
    """Seconds left before the cap (None without a cap)."""
    cap = _cap.get()
    return None if cap is None else cap.end - time.monotonic()
