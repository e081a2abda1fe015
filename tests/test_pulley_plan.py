"""The pulley in a plan: motor commands wherever the cable's length and the length paid
out part by the threshold (and early where a stop costs less), the budget kept, the
validator replaying them."""

import copy
import itertools
from dataclasses import replace

import numpy as np
import pytest
from tamp_tether_pulley import Pulley

from conftest import SCENARIOS
from tamp_tether.cable.ends import WINDING_SLACK
from tamp_tether.cable.winding import plan_commands
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.scenario import load_scenario
from tamp_tether.solver import SolveOptions, assistant_samples, solve
from tamp_tether.timing.schedule import time_plan
from tamp_tether.timing.stops import stop_costs
from tamp_tether.validator import validate_plan

pytestmark = pytest.mark.slow

SCENARIO = SCENARIOS / "pulley" / "power_cord.yaml"
#: The plan file's rounding of a polyline's length [m].
TOL = 1e-5


@pytest.fixture(scope="module")
def pulley_plan(power_cord):
    """power_cord's tms+ams plan (solved in the suite's background, conftest.py)."""
    return power_cord.scenario, power_cord, plan_to_dict(power_cord, time_plan(power_cord))


def _length(points) -> float:
    p = np.asarray(points)
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def _replay(plan, thr, budget):
    """Replay the paid-out length over the slider steps from the plan file alone: at
    every step where it is ``thr`` off the cable there is a command that straightens
    the cable; commands elsewhere are early ones. The file's polylines are rounded to
    1 µm, so a mismatch within TOL of the threshold may go either way. Returns the
    master samples of the early commands."""
    events = [e for e in plan["gadget"]["events"] if e["kind"] in ("wind", "unwind")]
    assert events, "the tool's moves need the cable wound and paid out"
    paid = plan["gadget"]["initial_state"]
    pending = list(events)
    early = []
    for st in plan["assistant"]["samples"]:
        length = _length(st["cable"])
        assert length <= budget + TOL
        mismatch = abs(length - paid)
        here = bool(pending) and pending[0]["master_sample"] == st["master_sample"] and \
            pending[0]["length"] == pytest.approx(mismatch, abs=TOL)
        if mismatch >= thr + TOL:
            assert here, f"no motor command at master sample {st['master_sample']}"
        if here:
            e = pending.pop(0)
            assert e["kind"] == ("unwind" if length > paid else "wind")
            if mismatch < thr - TOL:
                early.append(e["master_sample"])
            paid = length
        assert abs(length - paid) < thr + TOL
    assert not pending, f"commands the replay did not meet: {pending[:3]}"
    times = [e["time"] for e in events]
    assert all(b >= a for a, b in itertools.pairwise(times))
    return early


def test_winding_commands_come_wherever_the_mismatch_reaches_the_threshold(pulley_plan):
    sc, sol, plan = pulley_plan
    assert sol.status == "success"
    g = sc.gadget.params
    thr, budget = g["threshold"], g["cable_length"] - g["min_on_reel"]
    # the slider is in the hand that does not hold the pulley; no tension holds
    assert plan["assistant"]["slider_arm"] == "assistant.larm" and sol.n_holds == 0
    early = _replay(plan, thr, budget)
    assert early == [c.sample for c in sol.commands if c.early]
    assert early == [e["master_sample"] for e in plan["gadget"]["events"] if e.get("early")]
    # commands are made at the steps: no step changes the cable by more than the slack
    lengths = [_length(st["cable"]) for st in plan["assistant"]["samples"]]
    assert max(abs(b - a) for a, b in itertools.pairwise(lengths)) <= WINDING_SLACK + 1e-9


def test_planned_stops_cost_less_than_stopping_at_the_threshold(pulley_plan):
    """The same slider plan with the paper's rule (wind_at: threshold): the motor runs
    exactly where the cable first is the threshold off; the planned stops (the
    default) cost no more by the schedule's own estimate, and the timed plan is
    shorter."""
    sc, sol, plan = pulley_plan
    assert _replay(plan, sc.gadget.params["threshold"], 10.0)
    g = scenario_gadget(sc)
    paper = Pulley.from_params({**sc.gadget.params, "wind_at": "threshold"}, "test")
    costs = stop_costs(sol.world.kin, sol.task.actions, _samples(sol), sol.assistant)
    state0, literal = plan_commands(paper, sol.assistant, costs)
    assert state0 == sol.gadget_state and not any(c.early for c in literal)
    at_threshold = replace(sol, commands=literal)
    g_params = sc.gadget.params
    assert _replay(plan_to_dict(at_threshold, time_plan(at_threshold)), g_params["threshold"],
                   g_params["cable_length"] - g_params["min_on_reel"]) == []

    def estimate(commands):
        return sum(c.command.duration + costs[c.step] for c in commands)

    assert any(c.early for c in sol.commands)
    assert estimate(sol.commands) <= estimate(literal) + 1e-9
    assert plan_commands(g, sol.assistant, costs)[1] == sol.commands
    assert time_plan(sol).duration < time_plan(at_threshold).duration


def test_the_stop_cost_estimate_is_what_the_stops_cost(pulley_plan):
    """timing/stops.py's estimate against the timing stage: the paper-rule plan timed
    with its commands, less their motor time, less the plan timed without any, is
    what the stops cost in braking and speeding up again."""
    sc, sol, _ = pulley_plan
    samples = _samples(sol)
    costs = stop_costs(sol.world.kin, sol.task.actions, samples, sol.assistant)
    # where a segment starts or ends the robots stand still: stopping there is free
    steps = sol.assistant.steps
    ends = {s.index for a, b in itertools.pairwise(samples)
            if (a.action, a.segment) != (b.action, b.segment) for s in (a, b)}
    last = {st.sample: k for k, st in enumerate(steps)}
    assert all(costs[last[i]] == pytest.approx(0.0, abs=1e-3) for i in ends)
    assert max(costs) > 0.1
    paper = Pulley.from_params({**sc.gadget.params, "wind_at": "threshold"}, "test")
    _, literal = plan_commands(paper, sol.assistant, costs)
    with_stops = time_plan(replace(sol, commands=literal)).duration
    without = time_plan(replace(sol, commands=())).duration
    braking = with_stops - without - sum(c.command.duration for c in literal)
    estimate = sum(costs[c.step] for c in literal)
    assert braking > 1.0  # 4.7 s on this plan
    assert 0.7 < estimate / braking < 1.3  # 1.09 measured


def _samples(sol):
    task = sol.task
    return assistant_samples(sol.world, task)


def test_the_robots_wait_while_the_motor_runs(pulley_plan):
    _, sol, _ = pulley_plan
    tp = time_plan(sol)
    for (t0, t1), c in zip(tp.command_times, sol.commands, strict=True):
        assert t1 - t0 == pytest.approx(c.command.duration)
        k = (tp.t > t0 + 1e-9) & (tp.t < t1 - 1e-9)
        assert np.all(np.abs(tp.qd[k]) < 1e-9)  # nothing moves meanwhile


def test_the_validator_replays_the_commands(pulley_plan):
    sc, _, plan = pulley_plan
    report = validate_plan(sc, plan)
    assert report.ok, report.summary()
    bad = copy.deepcopy(plan)
    # the motor runs none of its commands: the paid-out length stays where it started
    # while the cable's length changes by far more than the validator's allowance
    bad["gadget"]["events"] = [e for e in bad["gadget"]["events"]
                               if e["kind"] not in ("wind", "unwind")]
    whats = {v.what for v in validate_plan(sc, bad).violations}
    assert any(w.startswith("gadget: cable") for w in whats), whats


def test_tms_alone_is_judged_against_the_pulley_cable():
    sol = solve(load_scenario(SCENARIO), SolveOptions(method="tms"))
    assert sol.status == "cable_collision"
    assert sol.cable.hits and not sol.cable.releases_under_tension  # the pulley does not pull
    assert sol.cable.uncommanded > 0  # nor does it wind the cable for it


def test_a_master_only_plan_with_a_clear_cable_still_leaves_the_pulley_unwound():
    """CSH keeps its straight cable clear, but plans no motor command: the cable would
    go slack or over-extend, so it is not a success."""
    sol = solve(load_scenario(SCENARIO), SolveOptions(method="csh"))
    assert not sol.cable.hits and sol.cable.uncommanded > 0
    assert sol.status == "cable_collision" and "motor commands" in sol.cable.summary()


def test_the_motor_commands_are_counted_as_waits(pulley_plan):
    """Every motor command stops both robots: the plan's waits give their time."""
    plan = pulley_plan[2]
    ev = [e for e in plan["gadget"]["events"] if e["kind"] in ("wind", "unwind")]
    assert ev and plan["metrics"]["waits"]["motor"] == pytest.approx(
        sum(e["duration"] for e in ev), abs=1e-4 * len(ev))


def test_transitions_in_a_row_are_spread_as_one_move(power_cord):
    """Where Alg. 1 moves the slider on its own at two samples close together, the
    blend spreads both as one move over all the samples up to the later one: neither
    stays a transition, the earlier one's sample gets a pose on that move (not Alg. 1's
    own), and every step of it passes the checks of a reused pose again, with the
    sweep from the step before and no cable length jump (the cable is wound)."""
    from tamp_tether.cable.ams import AMSPlanner
    from tamp_tether.cable.blend import blend_transitions
    from tamp_tether.cable.checks import CableChecks
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.solver import assistant_samples

    sol = power_cord
    checks = CableChecks(sol.world, scenario_gadget(sol.scenario), np.random.default_rng(0))
    task = sol.task
    samples = assistant_samples(sol.world, task)
    held = [False] * len(samples)
    raw = AMSPlanner(checks).plan(samples, task.q_start, held)
    out = blend_transitions(checks, raw, samples, held)
    raw_at, out_at = raw.by_sample(), out.by_sample()
    trans = sorted(k for k, st in raw_at.items() if any(x.transition for x in st))
    moving = {k for k, st in out_at.items() if any(x.transition for x in st)}
    merged = [(a, b) for a, b in itertools.pairwise(trans)
              if a not in moving and b not in moving and out_at[a][0] is not raw_at[a][-1]]
    assert merged
    g = raw.grasp
    arm = sol.world.kin.arms[g.arm]
    for a, b in merged:
        lo = a
        while lo > 1 and lo - 1 not in moving and out_at[lo - 1][0] is not raw_at[lo - 1][-1]:
            lo -= 1  # the move's first sample
        for j in range(lo, b + 1):
            step, before = out_at[j][-1], out_at[j - 1][-1]
            prev = checks.q_from(before, samples[j - 1], g)
            q = checks.q_from(step, samples[j], g)
            c = checks.check(step.slider, samples[j], g, prev, q_arm=step.q_arm, margin=False)
            assert c.ok, (j, c.why)
            assert not checks.sweep_collides(prev, q, arm, checks.scene(samples[j], g, c.cable))
            assert not checks.cable_jump(before.cable, step.cable)
