"""The ``concurrent_winding`` policy: the gadget's motor runs while the robots move.

With stop-and-wind (``over_extension`` alone) the robots stand still while the
motor winds in or pays out. Here the motor runs with the motion instead: the
cable's length is known at every slider step of the timed plan (the cable Alg. 1
planned there) and changes only while a robot that carries the cable moves (the
master's moves and the slider's). The motor's profile is piecewise linear in the
cable paid out, one piece per step interval, run while those moves run; its speed
never exceeds the gadget's ``MotorLimits.speed`` and the cable paid out stays
within ``MotorLimits.slack`` of the cable's length at every step.

Which profile: the set of paid-out lengths from which the rest of the plan can
still be followed is an interval at every step (the steps' tubes, narrowed from
the end by what the motor can reach in each interval). Going forward, the motor
goes as near to the cable's length as it can while it stays inside those
intervals. Where no profile exists (the cable changes faster than the motor can
follow for longer than the slack absorbs), the move that carries the most of
that interval is timed again with the cable's length as one more coordinate of
its path, limited to the motor's speed (it slows down only where the cable
changes fast), and, if that still leaves no profile, to a lower speed. Which
moves: on the current times, each failing interval's move is scaled by the
factor that would make room there, until the times allow a profile (slowing a
move only lengthens intervals, so it never breaks a step that was feasible
before); the plan is then timed again, up to ``ROUNDS`` times.

Nothing here depends on wall-clock time: the same timed plan gives the same
profile.
"""

from __future__ import annotations

import bisect
import itertools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tamp_tether.gadgets.api import Gadget, GadgetCommand, MotorLimits

log = logging.getLogger(__name__)

#: How many times the plan is timed again with slowed moves at most.
ROUNDS = 6
#: The scale estimate of a failing interval's move asks this much more time than the
#: interval lacks (the estimate only picks the moves and, for a move slowed already,
#: its new speed: the moves are then timed again).
MARGIN = 1.03
#: Consecutive motor pieces whose speeds differ by less than this share are one piece.
MERGE_SHARE = 0.02
#: Below this the motor does not move in an interval [m].
STILL = 1e-7
#: The profile keeps the cable paid out this much inside the gadget's slack at the
#: steps (at most a fifth of the slack) [m]: between two steps the cable's length
#: is not exactly linear in time, the motor's is.
INSIDE = 0.003


@dataclass(frozen=True)
class MotorRun:
    """The motor running at a constant speed.

    Attributes:
        start, duration: When [s].
        kind: ``wind`` (cable in) or ``unwind`` (cable out).
        length: Cable moved [m]; speed: length / duration [m/s].
        state: The gadget's state once it is done.
        cable_length: The cable's length at the step it ends at [m].
        sample: The master sample of that step.
    """

    start: float
    duration: float
    kind: str
    length: float
    speed: float
    state: Any
    cable_length: float
    sample: int


@dataclass(frozen=True)
class Spans:
    """The moves of a timed plan: (start, end) [s] and whether each moves the cable
    (a master's or the slider's move), in time order."""

    start: NDArray[np.float64]
    end: NDArray[np.float64]
    cable: NDArray[np.bool_]


class _Intervals:
    """The time between consecutive steps, split by the moves that carry the cable."""

    def __init__(self, times: NDArray[np.float64], spans: Spans) -> None:
        self.parts: list[list[tuple[int, float, float]]] = []  # (move, from, to)
        moving = np.flatnonzero(spans.cable)
        starts = spans.start[moving]
        keys = starts.tolist()
        for a, b in itertools.pairwise(times):
            parts = []
            k = max(bisect.bisect_right(keys, a) - 1, 0)
            while k < len(moving) and starts[k] < b:
                m = int(moving[k])
                lo, hi = max(a, spans.start[m]), min(b, spans.end[m])
                if hi > lo:
                    parts.append((m, float(lo), float(hi)))
                k += 1
            self.parts.append(parts)

    def motor_time(self, factors: dict[int, float]) -> NDArray[np.float64]:
        """Per interval, how long the cable moves once the moves are slowed by
        ``factors`` (move index -> factor) [s]."""
        return np.array([sum((hi - lo) * factors.get(m, 1.0) for m, lo, hi in parts)
                         for parts in self.parts])


def _tubes(L: NDArray[np.float64], T: NDArray[np.float64], limits: MotorLimits
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | tuple[int, float]:
    """The paid-out lengths from which the rest can be followed, per step (lo, hi);
    or (the interval where none is left, the cable [m] the motor lacks there). At the
    first step the paid-out length is the cable's length."""
    n = len(L)
    lo, hi = np.empty(n), np.empty(n)
    lo[-1], hi[-1] = L[-1] - limits.slack, L[-1] + limits.slack
    for i in range(n - 2, -1, -1):
        reach = limits.speed * T[i]
        a, c = lo[i + 1] - reach, hi[i + 1] + reach
        w = 0.0 if i == 0 else limits.slack
        x, y = max(L[i] - w, a), min(L[i] + w, c)
        if x > y + 1e-12:
            return i, float(max((L[i] - w) - c, a - (L[i] + w)))
        lo[i], hi[i] = x, y
    return lo, hi


def _slow_down(L, intervals: _Intervals, limits: MotorLimits,
               slowed: dict[int, float]) -> dict[int, float]:
    """The moves to slow down (move index -> k: the cable's length may change at most
    at ``speed / k`` in it), given those slowed already: every move that carries the
    most of an interval where no profile exists on these times, first at the motor's
    speed, and, if it already was, at a speed lower by the share the interval lacks.
    Found on these times, each move's time scaled by the factor that would make room
    (an estimate: the moves are then timed again)."""
    scale: dict[int, float] = {}
    for _ in range(4 * len(intervals.parts) + 1):
        T = intervals.motor_time(scale)
        out = _tubes(L, T, limits)
        if not isinstance(out[0], int):
            break
        i, lack = out
        parts = intervals.parts[i]
        if not parts:  # the cable changes while nothing that carries it moves
            log.warning("the cable's length changes by %.3f m between slider steps %d and "
                        "%d while nothing that carries it moves", lack, i, i + 1)
            break
        m, lo, hi = max(parts, key=lambda p: p[2] - p[1])
        scale[m] = scale.get(m, 1.0) + MARGIN * lack / limits.speed / (hi - lo)
    return {m: slowed[m] * f if m in slowed else 1.0 for m, f in scale.items()}


def _profile(L, T, limits: MotorLimits) -> NDArray[np.float64] | None:
    """The cable paid out at every step (None: no profile on these times)."""
    out = _tubes(L, T, limits)
    if isinstance(out[0], int):
        return None
    return _follow(L, T, limits.speed, *out)


def _follow(L, T, speed: float, lo=None, hi=None) -> NDArray[np.float64]:
    """The cable paid out at every step, from the cable's length at the first, each
    step as near to the cable's length as the motor reaches in the interval before
    it, kept inside the tube ``lo .. hi`` where one is given."""
    p = np.empty(len(L))
    p[0] = L[0]
    for i in range(len(L) - 1):
        reach = speed * T[i]
        p[i + 1] = min(max(L[i + 1], p[i] - reach), p[i] + reach)
        if lo is not None:
            p[i + 1] = min(max(p[i + 1], lo[i + 1]), hi[i + 1])
    return p


def _runs(p, L, samples: Sequence[int], intervals: _Intervals, gadget: Gadget,
          state0: Any) -> tuple[MotorRun, ...]:
    """The motor's pieces: each interval's change of the cable paid out, run at one
    speed while the moves that carry the cable run; nearly equal speeds merged."""
    T = intervals.motor_time({})
    pieces: list[list] = []  # [start, end, signed length, step]
    for i, parts in enumerate(intervals.parts):
        d = p[i + 1] - p[i]
        if abs(d) <= STILL or T[i] <= 0.0:
            continue
        for _, lo, hi in parts:
            share = d * (hi - lo) / T[i]
            last = pieces[-1] if pieces else None
            if last is not None and abs(last[1] - lo) < 1e-9 and last[2] * share > 0 and abs(
                    abs(share) / (hi - lo) - abs(last[2]) / (last[1] - last[0])
            ) <= MERGE_SHARE * abs(share) / (hi - lo):
                last[1], last[2], last[3] = hi, last[2] + share, i + 1
            else:
                pieces.append([lo, hi, share, i + 1])
    runs = []
    state = state0
    for lo, hi, d, step in pieces:
        cmd = GadgetCommand("unwind" if d > 0 else "wind", abs(d), abs(d) / (hi - lo))
        state = gadget.apply(state, cmd)
        runs.append(MotorRun(lo, hi - lo, cmd.kind, cmd.length, cmd.speed, state,
                             float(L[step]), int(samples[step])))
    return tuple(runs)


def wind_while_moving(timed, retime: Callable[[dict[int, float]], Any], lengths,
                      samples: Sequence[int], gadget: Gadget, limits: MotorLimits,
                      state0: Any):
    """The timed plan with the motor's profile (``timed.motor``), its moves slowed
    where the motor could not keep up otherwise.

    Args:
        timed: The plan timed with no move slowed (a ``TimedPlan`` with ``step_times``
            and ``spans``).
        retime: Times the plan again with the given moves slowed down (move index ->
            k: the cable's length changes at most at ``limits.speed / k`` in it).
        lengths: The cable's length at every slider step [m]; samples: each step's
            master sample.
        state0: The gadget's state at the first step.
    """
    from dataclasses import replace

    L = np.asarray(lengths, dtype=float)
    limits = MotorLimits(limits.speed, limits.slack - min(INSIDE, 0.2 * limits.slack))
    first = timed
    slowed: dict[int, float] = {}
    p = None
    for _ in range(ROUNDS):
        # in time order (a step never reached, NaN, at the time of the one before)
        times = np.fmax.accumulate(np.asarray(timed.step_times, dtype=float))
        intervals = _Intervals(times, timed.spans)
        p = _profile(L, intervals.motor_time({}), limits)
        if p is not None:
            break
        more = _slow_down(L, intervals, limits, slowed)
        if not more:
            break
        slowed.update(more)
        timed = retime(slowed)
        log.info("the motor: %d moves slowed down where the cable changes fast (down to "
                 "1/%.2f of the motor's speed), %.2f s more", len(slowed),
                 max(slowed.values()), timed.duration - first.duration)
    if p is None:  # the validator will say where the cable goes slack or over-extends
        log.warning("no motor profile keeps the cable within %.3f m after %d timings",
                    limits.slack, ROUNDS)
        p = _follow(L, intervals.motor_time({}), limits.speed)
    runs = _runs(p, L, samples, intervals, gadget, state0)
    # the time the slowed moves added is the motor's: the other causes stay as they
    # were without it, so that they still add up to duration - master_only
    waits = dict(first.waits or {})
    waits["motor"] = waits.get("motor", 0.0) + timed.duration - first.duration
    return replace(timed, motor=runs, motor_gap=float(np.max(np.abs(L - p))), waits=waits)
