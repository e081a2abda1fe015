"""Time one rest-to-rest joint move under velocity and acceleration limits.

A move through several waypoints is time-parameterised with toppra on a
monotone (PCHIP) interpolation of the waypoints: it never overshoots them, so
the timed move stays next to the polyline the planner checked; it starts and
ends at rest. toppra enforces
the limits at its grid points only, so the result is sampled densely and, where
a joint would exceed a limit between grid points, the whole move is slowed
down uniformly until it does not (velocities scale with 1/k, accelerations with
1/k²). A straight move (two waypoints) is jerk-limited with ruckig, with phase
synchronisation so that it stays on the straight line in joint space.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import ruckig
from numpy.typing import NDArray

from tamp_tether.errors import PlanningFailed
from tamp_tether.timing.toppra_import import ta, talgo, tcon

ta.setup_logging("ERROR")

#: Jerk limit used for ruckig moves: this many times the acceleration limit [1/s].
JERK_PER_ACCEL = 10.0
#: Resolution [s] of the dense check of the limits.
CHECK_DT = 0.002
#: A toppra move is slowed down until its dense samples stay within this share
#: of the limits (the rest covers what happens between them).
LIMIT_SHARE = 0.99


class TimingFailed(PlanningFailed):
    """A move could not be time-parameterised (why says what)."""


@dataclass(frozen=True)
class TimedMove:
    """A timed rest-to-rest move of some joints.

    Attributes:
        t: (K,) times from the start of the move [s] (t[0] = 0, t[-1] = duration).
        q, qd, qdd: (K, n) positions [rad], velocities [rad/s], accelerations [rad/s^2].
        method: ``toppra``, ``ruckig`` or ``still`` (no motion).
        waypoint_times: (W,) when the move passes each of the waypoints it was given
            (nearest point of a 2 ms resampling) [s].
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    method: str
    waypoint_times: NDArray[np.float64]

    @property
    def duration(self) -> float:
        return float(self.t[-1])


#: Waypoints closer than this to the previous one are dropped [rad]: a nearly
#: repeated waypoint makes the spline's parameter jump and the move crawl.
MIN_WAYPOINT_STEP = 1e-4


def _dedupe(waypoints: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[int]]:
    """Waypoints without (near) repeats, the last one kept exactly, and for each given
    waypoint its index among them."""
    keep = [0]
    where = [0]
    for i in range(1, len(waypoints)):
        if np.max(np.abs(waypoints[i] - waypoints[keep[-1]])) > MIN_WAYPOINT_STEP:
            keep.append(i)
        where.append(len(keep) - 1)
    last = len(waypoints) - 1
    if keep[-1] != last and np.max(np.abs(waypoints[last] - waypoints[keep[-1]])) > 1e-12:
        if len(keep) > 1:
            keep[-1] = last  # end exactly where the move must end
        else:
            keep.append(last)
            where[-1] = 1
    return waypoints[keep], where


def time_move(waypoints: NDArray[np.float64], vmax: NDArray[np.float64],
              amax: NDArray[np.float64], dt: float = 0.02,
              lower: NDArray[np.float64] | None = None,
              upper: NDArray[np.float64] | None = None,
              memo: dict | None = None) -> TimedMove:
    """Time a move through ``waypoints`` (K, n), at rest at both ends.

    Args:
        vmax, amax: Per-joint velocity [rad/s] and acceleration [rad/s^2] limits.
        dt: Spacing of the returned samples [s] (the end is always included).
        lower, upper: Joint position limits [rad]: where the timed move would leave
            them, it stops at every waypoint instead (straight ruckig pieces stay
            inside). The waypoints are never moved: they are what was checked.
        memo: The moves timed so far by the caller, by their exact inputs: a move
            asked again (the same waypoints once near repeats are dropped, the same
            limits, bit for bit) is the one timed before, not timed again.
    """
    wp, where = _dedupe(np.asarray(waypoints, dtype=float))
    if memo is None:
        return _time_deduped(wp, where, vmax, amax, dt, lower, upper)
    key = tuple(None if a is None else (np.asarray(a, dtype=float).tobytes(), np.shape(a))
                for a in (wp, vmax, amax, lower, upper)) + (dt,)
    hit = memo.get(key)
    if hit is None:
        hit = memo[key] = _time_deduped(wp, list(range(len(wp))), vmax, amax, dt, lower, upper)
    return TimedMove(hit.t.copy(), hit.q.copy(), hit.qd.copy(), hit.qdd.copy(), hit.method,
                     hit.waypoint_times[np.array(where)])


def _time_deduped(wp: NDArray[np.float64], where: list[int], vmax, amax, dt: float,
                  lower, upper) -> TimedMove:
    """:func:`time_move` once the near repeats are dropped (``where``: each given
    waypoint's index among ``wp``)."""
    n = wp.shape[1]
    if len(wp) == 1:
        z = np.zeros((1, n))
        return TimedMove(np.zeros(1), wp.copy(), z, z.copy(), "still", np.zeros(len(where)))
    if len(wp) == 2:
        m, wt = _ruckig(wp[0], wp[1], vmax, amax, dt)
    else:
        dense, at = _densify(wp, DENSE_STEP)
        try:
            m, wt = _toppra(dense, vmax, amax, dt)
            wt = wt[at]
        except TimingFailed:  # badly conditioned: stop at every waypoint instead
            m, wt = _stop_and_go(wp, vmax, amax, dt)
        outside = lower is not None and upper is not None and (
            np.any(m.q < lower - 1e-9) or np.any(m.q > upper + 1e-9))
        # toppra can crawl on some splines (tens of seconds for a short move):
        # stopping at every waypoint is then faster, and always within the limits
        if outside or m.duration > _stop_and_go_duration(wp, vmax, amax):
            m, wt = _stop_and_go(wp, vmax, amax, dt)
    return TimedMove(m.t, m.q, m.qd, m.qdd, m.method, wt[np.array(where)])


#: Largest joint step [rad] between the waypoints the spline goes through: longer
#: straight pieces get points in between, so the spline (which rounds corners
#: joint by joint) stays within about this much of the checked polyline.
DENSE_STEP = 0.05


def _densify(wp: NDArray[np.float64], step: float) -> tuple[NDArray[np.float64], list[int]]:
    """Waypoints with points added on the straight pieces longer than ``step``, and
    the index of each given waypoint among them."""
    out, at = [wp[0]], [0]
    for a, b in itertools.pairwise(wp):
        k = max(1, math.ceil(float(np.max(np.abs(b - a))) / step))
        out.extend(a + (b - a) * (j / k) for j in range(1, k + 1))
        at.append(len(out) - 1)
    return np.array(out), at


def _stop_and_go_duration(wp, vmax, amax) -> float:
    return sum(_ruckig(a, b, vmax, amax, 1e9)[0].duration for a, b in itertools.pairwise(wp))


def _stop_and_go(wp, vmax, amax, dt):
    """Rest-to-rest straight pieces between consecutive waypoints."""
    ts, qs, qds, qdds, wt = [np.zeros(1)], [wp[:1]], [np.zeros((1, wp.shape[1]))], \
        [np.zeros((1, wp.shape[1]))], [0.0]
    t0 = 0.0
    for a, b in itertools.pairwise(wp):
        m, _ = _ruckig(a, b, vmax, amax, dt)
        ts.append(t0 + m.t[1:])
        qs.append(m.q[1:])
        qds.append(m.qd[1:])
        qdds.append(m.qdd[1:])
        t0 += m.duration
        wt.append(t0)
    move = TimedMove(np.concatenate(ts), np.vstack(qs), np.vstack(qds), np.vstack(qdds),
                     "ruckig", np.zeros(0))
    return move, np.array(wt)


def _ruckig(q0, q1, vmax, amax, dt) -> TimedMove:
    n = len(q0)
    otg = ruckig.Ruckig(n)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(map(float, q0))
    inp.target_position = list(map(float, q1))
    inp.current_velocity = inp.current_acceleration = [0.0] * n
    inp.target_velocity = inp.target_acceleration = [0.0] * n
    inp.max_velocity = list(map(float, vmax))
    inp.max_acceleration = list(map(float, amax))
    inp.max_jerk = [float(a) * JERK_PER_ACCEL for a in amax]
    inp.synchronization = ruckig.Synchronization.Phase
    traj = ruckig.Trajectory(n)
    res = otg.calculate(inp, traj)
    if res not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise TimingFailed(f"ruckig: {res}")
    T = float(traj.duration)
    ts = _times(T, dt)
    q, qd, qdd = (np.array(v) for v in zip(*(traj.at_time(float(t)) for t in ts), strict=True))
    return TimedMove(ts, q, qd, qdd, "ruckig", np.zeros(0)), np.array([0.0, T])


def _times(T: float, dt: float) -> NDArray[np.float64]:
    k = max(1, math.ceil(T / dt - 1e-9))
    return np.linspace(0.0, T, k + 1)


class _MonotonePath(ta.interpolator.AbstractGeometricPath):
    """A C1 path through the waypoints that never overshoots them (PCHIP per joint):
    between two waypoints each joint stays between their values, so the timed move
    stays as close to the checked polyline as the waypoints are to each other."""

    def __init__(self, s: NDArray[np.float64], wp: NDArray[np.float64]) -> None:
        from scipy.interpolate import PchipInterpolator

        self._f = PchipInterpolator(s, wp, axis=0)
        self._d = [self._f, self._f.derivative(1), self._f.derivative(2)]
        self._s = s
        self._dof = wp.shape[1]

    def __call__(self, path_positions, order: int = 0):
        return self._d[order](path_positions)

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self):
        return np.array([self._s[0], self._s[-1]])

    @property
    def waypoints(self):
        return self._s, self._f(self._s)


#: toppra grid points inside each interval between two waypoints.
GRID_INNER = 3


def _grid(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """toppra's grid: both sides of every waypoint (the PCHIP's second derivative
    jumps there; a grid that sees only one side lets the other break the limits,
    and the whole move then has to be slowed down) and GRID_INNER points between."""
    h = np.diff(s)
    f = np.concatenate([[0.01], np.arange(1, GRID_INNER + 1) / (GRID_INNER + 1), [0.99]])
    inner = (s[:-1, None] + h[:, None] * f[None, :]).ravel()
    return np.unique(np.concatenate([s[:1], inner, s[-1:]]))


def _toppra(wp, vmax, amax, dt) -> TimedMove:
    seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s /= s[-1]
    path = _MonotonePath(s, wp)
    grid = _grid(s)
    cons = [tcon.JointVelocityConstraint(np.c_[-vmax, vmax]),
            tcon.JointAccelerationConstraint(np.c_[-amax, amax])]
    inst = talgo.TOPPRA(cons, path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = inst.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise TimingFailed("toppra found no parameterisation")
    T = float(traj.duration)
    dense = _times(T, CHECK_DT)
    rv = float(np.max(np.abs(traj(dense, 1)) / vmax))
    ra = float(np.max(np.abs(traj(dense, 2)) / amax))
    k = max(1.0, rv / LIMIT_SHARE, math.sqrt(ra / LIMIT_SHARE))  # slow it down until it fits
    for _ in range(3):  # the returned samples must fit too
        ts = _times(T * k, dt)
        tau = ts / k
        rv = float(np.max(np.abs(traj(tau, 1)) / vmax)) / k
        ra = float(np.max(np.abs(traj(tau, 2)) / amax)) / k**2
        if rv <= LIMIT_SHARE and ra <= LIMIT_SHARE:
            break
        k *= max(rv / LIMIT_SHARE, math.sqrt(ra / LIMIT_SHARE))
    # when each waypoint is passed: nearest dense sample, searching forwards
    qs = traj(dense)
    wt, j = [], 0
    for w in wp:
        d = np.linalg.norm(qs[j:] - w, axis=1)
        j += int(np.argmin(d[: max(1, len(d))]))
        wt.append(dense[j] * k)
    wt[0], wt[-1] = 0.0, T * k
    move = TimedMove(ts, traj(tau), traj(tau, 1) / k, traj(tau, 2) / k**2, "toppra", np.zeros(0))
    return move, np.array(wt)
