"""The slider candidates of Algorithm 1 and the order in which it tries them.

A candidate is where the slider may go at a sample, relative to the tool's cable
exit (the attach frame ``t, R``): the slider bottom at ``s = t + omega R d``, with
``d`` a unit direction at ``theta`` from the exit axis z and ``gamma`` about it,
and a roll: how the slider hand is turned about the slider's vertical axis (the
cable through the slider). The roll is measured from the horizontal direction
from the slider arm's shoulder to the slider (0: the hand comes straight from the
shoulder); ``None`` leaves it to the IK, which keeps the previous step's turn.

Two presets (``cable.candidates``):

* ``paper``: the paper's list, ``theta = 0`` first, then every ``cable.theta`` x
  ``cable.gamma`` pair, theta-major (defaults: 30 and 60 deg x six gamma: 13
  candidates), all at ``cable.omega``, roll free. Tried in the paper's order
  ``i_last, i_last + 1, i_last - 1, ...`` (:func:`nexti`), index arithmetic on
  that list.
* ``wide``: theta every 15 deg up to 90 deg (the top ring at the bend limit Alg. 1
  keeps, :data:`BEND_MARGIN_DEG` inside ``cable.max_bend``), gamma every 30 deg,
  the scenario's theta and gamma added; omega at ``cable.omega`` and both ends of
  ``cable.omega_range``; rolls :data:`WIDE_ROLLS`. Tried nearest first: by the
  distance of the slider point from the last chosen one, plus
  :data:`ROLL_LEVER` per radian of roll (a free roll counts as 0), ties by index.
  The other distances and rolls are refinements near the slider: beyond
  :data:`REFINE_RADIUS` from the last chosen candidate only each direction's first
  candidate (``cable.omega``, free roll) is tried, so a stuck sample costs a
  check per direction, not per direction x distance x roll.

Both Alg. 1 (:mod:`tamp_tether.cable.ams`) and the grasp filter
(:mod:`tamp_tether.cable.room`) take their candidates from :func:`slider_candidates`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # a leaf module: the scenario package calls grid_directions
    from tamp_tether.scenario.schema import CableSpec

#: Alg. 1 keeps this far from the bend limit [deg] (the validator checks the limit itself
#: between the samples too).
BEND_MARGIN_DEG = 3.0
#: The wide preset's grid steps [rad].
WIDE_THETA_STEP = math.radians(15)
WIDE_GAMMA_STEP = math.radians(30)
#: The wide preset's rolls of the slider hand [rad] (None: left to the IK), first tried first.
WIDE_ROLLS: tuple[float | None, ...] = (None, math.radians(45), math.radians(-45))
#: Distance [m] one radian of roll counts for in the wide preset's order (about the
#: hand's size: turning it by 1 rad moves the wrist this far).
ROLL_LEVER = 0.1
#: The wide preset tries other distances and rolls only this near (in the order's
#: measure) the last chosen candidate [m].
REFINE_RADIUS = 0.1
#: Angles closer than this are the same [rad].
_SAME = 1e-9

Order = Literal["paper", "nearest"]


def nexti(i_last: int, n: int) -> Iterator[int]:
    """Candidate order of Algorithm 1: i_last, i_last+1, i_last-1, i_last+2, ... (mod n)."""
    yield i_last % n
    for k in range(1, n // 2 + 1):
        yield (i_last + k) % n
        if (i_last - k) % n != (i_last + k) % n:
            yield (i_last - k) % n


def grid_directions(thetas: Iterable[float], gammas: Iterable[float]) -> NDArray[np.float64]:
    """Unit directions in the attach frame: theta = 0 first, then every (theta, gamma)
    pair, theta-major (a theta of 0 is skipped: it is the first direction)."""
    gammas = tuple(gammas)
    dirs = [(0.0, 0.0, 1.0)]
    for th in thetas:
        if th == 0.0:
            continue
        for ga in gammas:
            dirs.append((math.sin(th) * math.cos(ga), math.sin(th) * math.sin(ga),
                         math.cos(th)))
    return np.array(dirs)


def _union(values: Iterable[float], period: float | None = None) -> list[float]:
    """Sorted distinct angles (modulo ``period`` when given)."""
    out: list[float] = []
    for v in sorted((v % period) if period else v for v in values):
        if not out or v - out[-1] > _SAME:
            out.append(v)
    if period and len(out) > 1 and out[0] + period - out[-1] <= _SAME:
        out.pop()
    return out


@dataclass(frozen=True, eq=False)
class Candidates:
    """Slider candidates and their order.

    Attributes:
        preset: ``paper`` or ``wide`` (``hold`` for :meth:`hold_extras`).
        directions: Unit directions d in the attach frame, shape (n, 3).
        omegas: Tool -> slider distances [m], shape (n,).
        rolls: Per candidate, the slider hand's roll about the slider's vertical
            axis [rad], or None (left to the IK).
        order_kind: ``paper`` (index arithmetic, :func:`nexti`) or ``nearest``.
        refine: Per candidate, True when it refines another one (the same direction
            at another distance or roll): ``nearest`` tries it only within
            ``refine_radius`` of the last chosen candidate.
        refine_radius: [m]; None: every candidate is tried.
    """

    preset: str
    directions: NDArray[np.float64]
    omegas: NDArray[np.float64]
    rolls: tuple[float | None, ...]
    order_kind: Order
    refine: tuple[bool, ...] = ()
    refine_radius: float | None = None

    def __len__(self) -> int:
        return len(self.rolls)

    @functools.cached_property
    def offsets(self) -> NDArray[np.float64]:
        """omega d per candidate [m] (attach frame), shape (n, 3)."""
        return self.omegas[:, None] * self.directions

    def point(self, i: int, t: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
        """Slider bottom point of candidate ``i`` for the attach point t, rotation R [m]."""
        return t + self.omegas[i] * (R @ self.directions[i])

    def nearest(self, s_pt: NDArray[np.float64], t: NDArray[np.float64],
                R: NDArray[np.float64]) -> int:
        """The candidate whose slider point (for the attach point t, rotation R) is
        nearest ``s_pt``; a refining one only when no other is as near (first wins)."""
        rel = R.T @ (np.asarray(s_pt) - t)
        return int(np.argmin(np.linalg.norm(self.offsets - rel, axis=1) + self._refine_bias))

    @functools.cached_property
    def _refine_bias(self) -> NDArray[np.float64]:
        """What :meth:`nearest` adds to a refining candidate's distance [m]: it wins
        only where no other is as near."""
        return np.where(np.array(self.refine or (False,) * len(self)), 1e-9, 0.0)

    def thetas(self) -> NDArray[np.float64]:
        """Angle of each direction from the exit axis [rad]."""
        return np.arccos(np.clip(self.directions[:, 2], -1.0, 1.0))

    def separation(self) -> NDArray[np.float64]:
        """The order's measure between every two candidates [m], shape (n, n): slider
        point distance plus :data:`ROLL_LEVER` per radian of roll (free counts as 0),
        rounded to 1e-9 m so that equal ones compare equal."""
        p = self.offsets
        dist = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        r = np.array([0.0 if x is None else x for x in self.rolls])
        turn = np.abs(np.arctan2(np.sin(r[:, None] - r[None, :]), np.cos(r[:, None] - r[None, :])))
        return np.round(dist + ROLL_LEVER * turn, 9)

    @functools.cached_property
    def _nearest(self) -> tuple[tuple[int, ...], ...]:
        idx = np.arange(len(self))
        refine = np.array(self.refine or (False,) * len(self))
        rows = []
        for row in self.separation():
            keep = ~refine | (row <= (np.inf if self.refine_radius is None
                                      else self.refine_radius))
            rows.append(tuple(int(i) for i in np.lexsort((idx, row)) if keep[i]))
        return tuple(rows)

    def order(self, i_last: int) -> Sequence[int]:
        """The candidate indices in the order Alg. 1 tries them after ``i_last``."""
        n = len(self)
        if not 0 <= i_last < n:
            raise ValueError(f"i_last {i_last} is not a candidate of the {self.preset} preset "
                             f"(0..{n - 1})")
        if self.order_kind == "paper":
            return tuple(nexti(i_last, n))
        return self._nearest[i_last]

    def distinct_points(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The distinct directions (first seen first) and the largest omega of each:
        what the cable may cover whatever the roll and the distance."""
        n = len(self.directions)
        dirs = np.empty((n, 3))
        reach = np.empty(n)
        m = 0
        for d, w in zip(self.directions, self.omegas, strict=True):
            same = np.flatnonzero(np.linalg.norm(dirs[:m] - d, axis=1) <= 1e-9)
            if same.size:  # the first one seen
                k = int(same[0])
                reach[k] = max(reach[k], float(w))
            else:
                dirs[m], reach[m] = d, float(w)
                m += 1
        return dirs[:m].copy(), reach[:m].copy()

    def hold_extras(self, omega: float) -> Candidates:
        """Extra candidates tried at the last sample before a tension hold window, when
        none of these lets the free hand grab the cable: theta in 15 deg steps up to
        the largest candidate theta, gamma in 30 deg steps, at ``omega`` with a free
        roll, without the candidates' own directions."""
        dirs = hold_directions(self.directions)
        return Candidates("hold", dirs, np.full(len(dirs), omega), (None,) * len(dirs),
                          "paper")


def hold_directions(dirs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Directions theta in 15 deg steps up to the largest theta of ``dirs``, gamma in 30
    deg steps, without ``dirs`` themselves (see :meth:`Candidates.hold_extras`)."""
    top = max(math.acos(max(-1.0, min(1.0, float(d[2])))) for d in dirs)
    out = []
    for th in np.arange(math.radians(15), top + 1e-9, math.radians(15)):
        for ga in np.arange(0.0, 2 * math.pi - 1e-9, math.radians(30)):
            d = np.array([math.sin(th) * math.cos(ga), math.sin(th) * math.sin(ga),
                          math.cos(th)])
            if min(float(np.linalg.norm(d - e)) for e in dirs) > 1e-6:
                out.append(d)
    return np.array(out).reshape(-1, 3)


def wide_omegas(cable: CableSpec) -> tuple[float, ...]:
    """The wide preset's distances [m]: ``cable.omega`` first, then the ends of
    ``cable.omega_range`` (default ``omega -+ omega_tolerance / 2``)."""
    lo, hi = cable.omega_range or (cable.omega - cable.omega_tolerance / 2,
                                   cable.omega + cable.omega_tolerance / 2)
    out = [cable.omega] if lo - 1e-12 <= cable.omega <= hi + 1e-12 else []
    for w in (lo, hi):
        if all(abs(w - v) > 1e-9 for v in out):
            out.append(w)
    return tuple(out)


def slider_candidates(cable: CableSpec) -> Candidates:
    """The candidates of ``cable.candidates`` (see the module doc)."""
    if cable.candidates == "paper":
        dirs = grid_directions(cable.theta, cable.gamma)
        return Candidates("paper", dirs, np.full(len(dirs), cable.omega),
                          (None,) * len(dirs), "paper")
    top = min(math.pi / 2, cable.max_bend - math.radians(BEND_MARGIN_DEG))
    grid = [k * WIDE_THETA_STEP for k in range(1, round(math.pi / 2 / WIDE_THETA_STEP) + 1)]
    thetas = [th for th in _union([*grid, *cable.theta, top]) if 0.0 < th <= top + _SAME]
    gammas = _union([*(k * WIDE_GAMMA_STEP for k in range(round(2 * math.pi / WIDE_GAMMA_STEP))),
                     *cable.gamma], period=2 * math.pi)
    base = grid_directions(thetas, gammas)
    dirs, omegas, rolls, refine = [], [], [], []
    for d in base:
        for k, w in enumerate(wide_omegas(cable)):
            for m, r in enumerate(WIDE_ROLLS):
                dirs.append(d)
                omegas.append(w)
                rolls.append(r)
                refine.append(k + m > 0)
    return Candidates("wide", np.array(dirs), np.array(omegas), tuple(rolls), "nearest",
                      tuple(refine), REFINE_RADIUS)
