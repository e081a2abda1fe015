"""Timing: every move within the joint limits, both robots on one clock."""

import itertools

import numpy as np
import pytest

from tamp_tether.timing.parametrize import time_move
from tamp_tether.timing.schedule import WAIT_CAUSES, time_plan

LIMIT = 1.01  # the issue allows 1 %


@pytest.mark.parametrize(("n_waypoints", "smooth"), [(2, False), (3, False), (40, False),
                                                     (40, True)])
def test_a_move_respects_the_limits_and_ends_at_rest(n_waypoints, smooth):
    rng = np.random.default_rng(n_waypoints)
    if smooth:  # a smooth curve: one toppra profile beats stopping at every waypoint
        s = np.linspace(0.0, 1.0, n_waypoints)[:, None]
        wp = np.hstack([np.sin(2.0 * s + k) for k in range(6)])
    else:
        wp = np.cumsum(rng.uniform(-0.1, 0.1, (n_waypoints, 6)), axis=0)
    vmax = np.array([1.0, 1.5, 2.0, 2.5, 3.0, 1.2])
    amax = 2.0 * vmax
    m = time_move(wp, vmax, amax)
    if n_waypoints == 2 or smooth:
        assert m.method == ("ruckig" if n_waypoints == 2 else "toppra")
    assert np.all(np.diff(m.t) > 0)
    assert np.allclose(m.q[0], wp[0], atol=1e-9) and np.allclose(m.q[-1], wp[-1], atol=1e-6)
    assert np.allclose(m.qd[[0, -1]], 0.0, atol=1e-6)
    assert np.max(np.abs(m.qd) / vmax) <= LIMIT and np.max(np.abs(m.qdd) / amax) <= LIMIT
    # the limits are reached, not just respected: the move is not needlessly slow
    assert max(np.max(np.abs(m.qd) / vmax), np.max(np.abs(m.qdd) / amax)) > 0.9
    # and the positions are the integral of the velocities
    q_int = m.q[0] + np.concatenate([[np.zeros(6)], np.cumsum(
        0.5 * (m.qd[1:] + m.qd[:-1]) * np.diff(m.t)[:, None], axis=0)])
    assert np.max(np.abs(q_int - m.q)) < 0.02


def test_a_move_asked_again_is_the_one_timed_before():
    """time_move's memo: the same waypoints (near repeats aside) and limits give the
    move timed the first time, with each given waypoint's own time; anything else is
    timed afresh."""
    s = np.linspace(0.0, 1.0, 30)[:, None]
    wp = np.hstack([np.sin(2.0 * s + k) for k in range(6)])
    vmax = np.array([1.0, 1.5, 2.0, 2.5, 3.0, 1.2])
    amax = 2.0 * vmax
    memo: dict = {}
    fresh = time_move(wp, vmax, amax)
    first = time_move(wp, vmax, amax, memo=memo)
    # the same move with its first waypoint repeated (a move starting where it is)
    again = time_move(np.vstack([wp[:1], wp]), vmax, amax, memo=memo)
    assert len(memo) == 1
    for m in (first, again):
        np.testing.assert_array_equal(m.t, fresh.t)
        np.testing.assert_array_equal(m.qd, fresh.qd)
    np.testing.assert_array_equal(first.waypoint_times, fresh.waypoint_times)
    np.testing.assert_array_equal(again.waypoint_times[1:], fresh.waypoint_times)
    assert again.waypoint_times[0] == 0.0
    slower = time_move(wp, 0.5 * vmax, amax, memo=memo)
    assert len(memo) == 2 and slower.duration > fresh.duration
    first.qd[:] = 0.0  # a caller changing its copy changes no other
    np.testing.assert_array_equal(time_move(wp, vmax, amax, memo=memo).qd, fresh.qd)


def test_a_still_move_takes_no_time():
    m = time_move(np.zeros((3, 4)), np.ones(4), np.ones(4))
    assert m.duration == 0.0 and m.method == "still"


_FRESH_PROCESS = """
import sys
from tamp_tether.timing.parametrize import time_move
import numpy as np
time_move(np.array([[0.0, 0.0], [0.5, 0.2], [1.0, 0.1]]), np.ones(2), np.ones(2))
print("pyplot before:", "matplotlib.pyplot" in sys.modules)
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import toppra.algorithm.algorithm as algorithm
import toppra.parametrizer as parametrizer
print("real:", type(plt).__name__, plt is sys.modules["matplotlib.pyplot"],
      parametrizer.plt.figure is plt.figure, algorithm.plt.plot is plt.plot)
"""


def test_timing_does_not_import_pyplot_and_toppra_s_plots_still_get_it():
    """toppra is imported with ``matplotlib.pyplot`` deferred
    (:mod:`tamp_tether.timing.toppra_import`): a process that times moves never
    imports pyplot, and an import of it afterwards, and toppra's own plotting
    helpers, get the real module. In a fresh process: this one may have pyplot."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", _FRESH_PROCESS], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines() == ["pyplot before: False", "real: module True True True"]


@pytest.mark.parametrize("task", ["i", "iii"])
def test_four_arm_plan_is_timed_on_one_clock(solutions, task):
    sol = solutions[task]
    tp = time_plan(sol)
    kin = sol.world.kin
    v, a = np.asarray(kin.velocity_limits), np.asarray(kin.acceleration_limits)
    assert np.all(np.diff(tp.t) > 0)
    assert np.max(np.abs(tp.qd) / v) <= LIMIT and np.max(np.abs(tp.qdd) / a) <= LIMIT
    # the master's actions follow each other and cover the whole plan; the free
    # hand's grab and let-go lie in between, but for their tied free moves
    starts, ends = np.array(tp.action_times).T
    assert starts[0] == 0.0 and ends[-1] == tp.duration and np.all(ends >= starts)
    master = [i for i, a in enumerate(sol.actions) if a in sol.task.actions]
    assert all(ends[i] <= starts[j] + 1e-9 for i, j in itertools.pairwise(master))
    for i, (a, st) in enumerate(zip(sol.actions, tp.segment_times, strict=True)):
        if i in master:
            continue
        on_own = [(b, e) for seg, (b, e) in zip(a.segments, st, strict=True)
                  if not _tied(sol, seg)]
        for b, e in on_own:  # while the free hand moves on its own, nobody else does
            assert not any(min(e, ends[j]) - max(b, starts[j]) > 1e-9 for j in master)
    # each master action ends on its planned configuration, the slider arm with it
    for i, act in enumerate(sol.actions):
        if not act.segments:
            continue
        seg = act.segments[-1]
        idx = kin.arms[seg.arm].q_index
        k = int(np.searchsorted(tp.t, ends[i] - 1e-9))
        assert np.allclose(tp.q[k, idx], seg.path[-1], atol=1e-5), (i, act.describe())
    # the assistant costs time: four-arm >= master alone
    assert tp.duration >= tp.master_only > 0
    # and says where: the waits by cause add up to the difference, and each cause is
    # the time of what it names (transitions: the slider steps the master waits for)
    w = tp.waits
    assert set(w) == set(WAIT_CAUSES)
    assert sum(w.values()) == pytest.approx(tp.duration - tp.master_only, abs=1e-6)
    assert all(v >= 0.0 for k, v in w.items() if k != "master_slowed_by_the_assistant")
    assert w["motor"] == 0.0  # a balancer has no motor
    transitions = any(st.transition for st in sol.assistant.steps)
    assert (w["slider_transitions"] > 0) == transitions
    grabs = [(b, e) for a, st in zip(sol.actions, tp.segment_times, strict=True)
             if a.kind in ("cable_hold", "cable_release")
             for seg, (b, e) in zip(a.segments, st, strict=True)
             if seg.kind != "free" and not _tied(sol, seg)]  # a tied one is no wait
    assert w["cable_grabs"] == pytest.approx(sum(e - b for b, e in grabs), abs=1e-6)
    # every wait is listed, with where and why: they add up to their causes' totals
    for cause in WAIT_CAUSES[:-1]:
        listed = [x for x in tp.stops if x.cause == cause]
        assert sum(x.end - x.start for x in listed) == pytest.approx(w[cause], abs=1e-6)
        assert all(x.why and x.end > x.start for x in listed)
    trans_at = {st.sample for st in sol.assistant.steps if st.transition}
    assert {x.sample for x in tp.stops if x.cause == "slider_transitions"} == trans_at
    starts = [x.start for x in tp.stops]
    assert starts == sorted(starts)


def _tied_segments(h):
    """(samples, segment) of each of a hold's moves tied to the master's samples."""
    rel = h.release.segments if h.release is not None else (None, None)
    return [(on, seg) for on, seg in ((h.lead, h.hold.segments[0]),
                                      (h.approach, h.hold.segments[-1]),
                                      (h.depart, rel[0]), (h.trail, rel[-1])) if on]


def _tied(sol, seg) -> bool:
    return any(seg is s for h in sol.holds for _, s in _tied_segments(h))


def test_free_hand_moves_while_the_master_carries(solutions):
    """A tied free move really runs during the master's motion: along its samples
    the free hand and the master both move, and the plan is shorter for it."""
    tied = 0
    for sol in solutions.values():
        tp = time_plan(sol)
        kin = sol.world.kin
        free_idx = kin.arms[sol.assistant.free_arm].q_index
        master_idx = np.concatenate([kin.arms[a].q_index for a in sol.world.arms_of("master")])
        for h in sol.holds:
            for on, seg in _tied_segments(h):
                tied += 1
                t0, t1 = tp.sample_times[on[0]], tp.sample_times[on[-1]]
                k = (tp.t > t0) & (tp.t < t1)
                both = (np.max(np.abs(tp.qd[k][:, free_idx]), axis=1) > 1e-3) & \
                    (np.max(np.abs(tp.qd[k][:, master_idx]), axis=1) > 1e-3)
                assert np.any(both)
                assert len(seg.path) == len(on)
    assert tied > 0


@pytest.mark.tasks("iii")
def test_the_plan_keeps_the_limits_at_1_ms(solutions):
    """Timed at 1 ms, the four-arm plan keeps every joint's velocity and acceleration
    limits (1 % allowance), and its velocities are its positions' rate of change (a
    controller that differentiates the positions sees the same limits kept)."""
    sol = solutions["iii"]
    tp = time_plan(sol, dt=0.001)
    kin = sol.world.kin
    v, a = np.asarray(kin.velocity_limits), np.asarray(kin.acceleration_limits)
    dt = np.diff(tp.t)
    assert np.max(dt) <= 0.001 + 1e-9 and len(tp.t) > tp.duration / 0.001
    assert np.max(np.abs(tp.qd) / v) <= LIMIT and np.max(np.abs(tp.qdd) / a) <= LIMIT
    rate = np.diff(tp.q, axis=0) / dt[:, None]
    assert np.max(np.abs(rate) / v) <= LIMIT
    mean_v = 0.5 * (tp.qd[1:] + tp.qd[:-1])
    assert np.max(np.abs(rate - mean_v)) < 0.01 * np.max(v)
