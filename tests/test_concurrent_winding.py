"""Concurrent winding: the pulley's motor runs while the robots move (``winding:
concurrent``), within its speed, with the cable paid out within the slack of the
cable's length at every 10 ms, and no stop for it."""

import copy
import dataclasses
import itertools

import numpy as np
import pytest
import tamp_tether_pulley

from conftest import SCENARIOS
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.gadgets.api import MotorLimits
from tamp_tether.scenario import load_scenario
from tamp_tether.timing import motor
from tamp_tether.timing.schedule import time_plan
from tamp_tether.validator import validate_plan

CONCURRENT = SCENARIOS / "pulley" / "concurrent" / "power_cord.yaml"


def _concurrent(sol, **gadget):
    """``sol`` (power_cord, stop-and-wind) under the concurrent scenario: the same
    slider plan as a concurrent solve makes (the policy changes the timing only:
    no commands at the steps), with ``gadget`` parameters changed."""
    sc = load_scenario(CONCURRENT)
    if gadget:
        sc = dataclasses.replace(sc, gadget=dataclasses.replace(
            sc.gadget, params={**sc.gadget.params, **gadget}))
    return dataclasses.replace(sol, scenario=sc, commands=())


@pytest.fixture(scope="module")
def concurrent(power_cord):
    sol = _concurrent(power_cord)
    timed = time_plan(sol)
    return sol, timed, plan_to_dict(sol, timed)


def _runs(plan):
    return [e for e in plan["gadget"]["events"] if e["kind"] in ("wind", "unwind")]


def _gaps(monkeypatch, sc, plan):
    """The validator's report and, at every state check it makes (every 10 ms), the
    cable's length less the cable paid out [m]."""
    gaps = []
    check = tamp_tether_pulley.Pulley.check_state

    def spy(self, state, shape, slack=0.0):
        gaps.append(shape.length - float(state))
        return check(self, state, shape, slack)

    monkeypatch.setattr(tamp_tether_pulley.Pulley, "check_state", spy)
    return validate_plan(sc, plan), np.array(gaps)


@pytest.mark.slow
def test_the_motor_runs_while_the_robots_move(concurrent, power_cord):
    sol, timed, plan = concurrent
    speed = sol.scenario.gadget.params["speed"]
    assert not timed.command_times and not any(w.cause == "motor" for w in timed.stops)
    runs = timed.motor
    assert runs and {r.kind for r in runs} == {"wind", "unwind"}
    assert all(r.speed <= speed * (1 + 1e-9) and r.duration > 0 for r in runs)
    for a, b in itertools.pairwise(runs):  # one after the other
        assert b.start >= a.start + a.duration - 1e-9
    # the robots move while the motor runs (most of its time)
    running = np.zeros(len(timed.t), bool)
    for r in runs:
        running |= (timed.t > r.start + 1e-9) & (timed.t < r.start + r.duration - 1e-9)
    moving = np.any(np.abs(timed.qd) > 1e-6, axis=1)
    assert np.mean(moving[running]) > 0.9
    # the plan file carries the runs, the state once each is done
    ev = _runs(plan)
    assert len(ev) == len(runs) and ev[-1]["state"] == pytest.approx(runs[-1].state)
    # shorter than stop-and-wind on the same slider plan, the master alone unchanged
    stop = time_plan(power_cord)
    assert timed.master_only == pytest.approx(stop.master_only)
    assert timed.duration < stop.duration - sum(c.command.duration for c in power_cord.commands
                                                ) / 2
    assert sum(timed.waits.values()) == pytest.approx(timed.duration - timed.master_only)


@pytest.mark.slow
def test_the_cable_stays_within_the_slack_at_every_10_ms(concurrent, monkeypatch):
    sol, timed, plan = concurrent
    report, gaps = _gaps(monkeypatch, sol.scenario, plan)
    assert report.ok, report.summary()
    assert len(gaps) >= timed.duration / 0.01
    assert np.max(np.abs(gaps)) <= sol.scenario.gadget.params["threshold"]
    # the runs are what keeps it there: a motor at half their speeds falls behind
    slow = copy.deepcopy(plan)
    for e in _runs(slow):
        e["speed"] /= 2
        e["length"] /= 2
    whats = {v.what for v in validate_plan(sol.scenario, slow).violations}
    assert any(w.startswith("gadget: cable") for w in whats), whats


@pytest.mark.slow
def test_a_slow_motor_slows_the_moves_down_and_keeps_the_slack(power_cord, monkeypatch):
    """With a motor at a third of the speed, the moves where the cable changes fast are
    timed again slower (toppra with the cable's length limited to the motor's speed):
    the plan gets longer by the motor's wait, the cable stays within the slack."""
    sol = _concurrent(power_cord, speed=0.03)
    timed = time_plan(sol)
    assert timed.waits["motor"] > 0.5
    assert all(r.speed <= 0.03 * (1 + 1e-9) for r in timed.motor)
    report, gaps = _gaps(monkeypatch, sol.scenario, plan_to_dict(sol, timed))
    assert report.ok, report.summary()
    assert np.max(np.abs(gaps)) <= sol.scenario.gadget.params["threshold"]


def _spans(*moves):
    a = np.array(moves, dtype=float)
    return motor.Spans(a[:, 0], a[:, 1], np.ones(len(a), bool))


def test_the_profile_follows_the_cable_within_the_slack_and_the_speed():
    """Steps 0.1 s apart, the cable 5 cm longer over 0.2 s (twice the motor's speed):
    the slack (2 cm) absorbs it, so the motor pays out before and after; the profile
    stays in the tube and within the speed."""
    times = np.arange(11) * 0.1
    L = np.array([1.0] * 4 + [1.025, 1.05] + [1.05] * 5)
    iv = motor._Intervals(times, _spans((0.0, 1.0)))
    lim = MotorLimits(0.1, 0.02)
    T = iv.motor_time({})
    np.testing.assert_allclose(T, 0.1)
    p = motor._profile(L, T, lim)
    assert p is not None and p[0] == L[0]
    assert np.all(np.abs(p - L) <= lim.slack + 1e-12)
    assert np.all(np.abs(np.diff(p)) <= lim.speed * T + 1e-12)
    assert p[3] > L[3]  # paid out ahead of the cable's own change


def test_no_profile_where_the_cable_changes_too_fast_until_its_move_is_slowed():
    times = np.arange(11) * 0.1
    L = np.array([1.0] * 4 + [1.1, 1.2] + [1.2] * 5)  # 20 cm in 0.2 s, at 0.1 m/s
    iv = motor._Intervals(times, _spans((0.0, 0.3), (0.3, 0.6), (0.6, 1.0)))
    lim = MotorLimits(0.1, 0.02)
    assert motor._profile(L, iv.motor_time({}), lim) is None
    slowed = motor._slow_down(L, iv, lim, {})
    assert slowed == {1: 1.0}  # the move that carries the fast change, at the motor's speed
    # timed again and still too fast (here: the same times): slowed further, below the
    # motor's speed by the share the interval lacks
    again = motor._slow_down(L, iv, lim, slowed)
    assert set(again) == {1} and again[1] > 1.5


def _unexplained_stops(sol, timed):
    """Times the master stands still inside the plan that are neither a segment's
    start or end (a grasp, a release, a handover contact, a corner of the checked
    path: a move ends at rest there) nor inside one of the plan's listed waits."""
    kin = sol.world.kin
    idx = np.concatenate([kin.arms[a].q_index for a in sol.world.arms_of("master")])
    still = np.all(np.abs(timed.qd[:, idx]) < 1e-9, axis=1)
    ends = np.array(sorted({t for segs in timed.segment_times for seg in segs for t in seg}))
    out = []
    for t in timed.t[still]:
        if t <= 1e-9 or t >= timed.duration - 1e-9:
            continue
        if np.min(np.abs(ends - t)) < 1e-6:
            continue
        if any(w.start - 1e-6 <= t <= w.end + 1e-6 for w in timed.stops):
            continue
        out.append(float(t))
    return out


@pytest.mark.slow
def test_the_master_stops_only_at_contacts_corners_and_listed_waits(concurrent, power_cord):
    """Zero-velocity instants of the master against the plan's events: with
    stop-and-wind, every motor command is a listed wait; with concurrent winding there
    is none, and no other stop either."""
    sol, timed, _ = concurrent
    assert _unexplained_stops(sol, timed) == []
    stop = time_plan(power_cord)
    assert _unexplained_stops(power_cord, stop) == []
    motor_stops = [w for w in stop.stops if w.cause == "motor"]
    assert len(motor_stops) == len(power_cord.commands) > 0
    assert not [w for w in timed.stops if w.cause == "motor"]
    assert len(timed.stops) == len(stop.stops) - len(motor_stops)
