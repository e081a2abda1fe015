"""Timing: every move within the joint limits, both robots on one clock."""

import numpy as np
import pytest

from tamp_tether.timing.parametrize import time_move
from tamp_tether.timing.schedule import time_plan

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


def test_a_still_move_takes_no_time():
    m = time_move(np.zeros((3, 4)), np.ones(4), np.ones(4))
    assert m.duration == 0.0 and m.method == "still"


@pytest.mark.parametrize("task", ["i", "iii"])
def test_four_arm_plan_is_timed_on_one_clock(solutions, task):
    sol = solutions[task]
    tp = time_plan(sol)
    kin = sol.world.kin
    v, a = np.asarray(kin.velocity_limits), np.asarray(kin.acceleration_limits)
    assert np.all(np.diff(tp.t) > 0)
    assert np.max(np.abs(tp.qd) / v) <= LIMIT and np.max(np.abs(tp.qdd) / a) <= LIMIT
    # the actions follow each other and cover the whole plan
    starts, ends = np.array(tp.action_times).T
    assert starts[0] == 0.0 and np.allclose(starts[1:], ends[:-1]) and ends[-1] == tp.duration
    assert np.all(ends >= starts)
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
