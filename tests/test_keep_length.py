"""Alg. 1 with a gadget that winds on command: the slider turns about the tool as it
moves so that the cable keeps its length (beyond the paper: the motor then winds less)."""

import numpy as np
import pytest

from conftest import SCENARIOS
from tamp_tether.cable.ams import CARRIED, STEADY, AMSPlanner
from tamp_tether.cable.checks import CableChecks
from tamp_tether.gadgets.api import CableShape
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.scenario import load_scenario
from tamp_tether.task.trajectory import Sample
from tamp_tether.world import build_world

POWER_CORD = SCENARIOS / "pulley" / "power_cord.yaml"
#: the tool lowered by this much per master sample [m] (12 cm over 30 samples)
DROP = 0.004


@pytest.fixture(scope="module")
def worlds(tmp_path_factory):
    """power_cord's world, and the same with ``cable.keep_length: false``."""
    paper = tmp_path_factory.mktemp("keep") / "paper.yaml"
    paper.write_text(f"extends: {POWER_CORD}\nname: paper\ncable: {{keep_length: false}}\n")
    return {keep: build_world(load_scenario(p)) for keep, p in ((True, POWER_CORD),
                                                                (False, paper))}


def _descent(world, scenario, n=30):
    """The tool in the air over the table's right side, going straight down."""
    T0 = scenario.tool_pose(scenario.task.start).copy()
    T0[2, 3] += 0.16
    out = []
    for k in range(n):
        T = T0.copy()
        T[2, 3] -= DROP * k
        out.append(Sample(k, 0, 0, world.home, T, frozenset(), "free"))
    return out


def _plan(world, seed=0):
    sc = world.scenario
    ams = AMSPlanner(CableChecks(world, scenario_gadget(sc), np.random.default_rng(seed)))
    return ams, ams.plan(_descent(world, sc), world.home)


def _lengths(plan):
    return np.array([CableShape(np.asarray(s.cable)).length for s in plan.steps])


#: Seeds of Alg. 1's random streams: each starts the slider elsewhere (its first pose
#: is an IK with random restarts), with more or less room to turn there.
SEEDS = (0, 1, 2, 3)


def test_the_slider_keeps_the_cable_s_length_as_the_tool_goes_down(worlds):
    """From every start: the poses off the candidates stay on the sphere within a step
    of the last, a turned one keeps the length (or turns as far as a step allows),
    and the cable's length changes less than with the paper's candidates from the same
    start. Where the start leaves the slider room to turn (its cable clear by more
    than Alg. 1's margin), it turns at almost every step and the length changes by
    under a quarter of the paper's (whose cable's length moves by 3 cm or more)."""
    world = worlds[True]
    sc = world.scenario
    samples = _descent(world, sc)
    ratios, turns = [], []
    for seed in SEEDS:
        ams, plan = _plan(world, seed)
        steps = [s for s in plan.steps if not s.transition]
        assert len(steps) == 30
        off = [k for k, s in enumerate(plan.steps) if s.candidate in (STEADY, CARRIED)]
        turned = [k for k in off if plan.steps[k].candidate == STEADY]
        L = _lengths(plan)
        for k in off:
            s, before = plan.steps[k], plan.steps[k - 1]
            assert not before.transition  # a slider step's move, no transition
            t, R = ams.checks.attach(samples[s.sample])
            t0, R0 = ams.checks.attach(samples[before.sample])
            # on a sphere about the attach point, within 90 % of a slider step of the last
            assert abs(np.linalg.norm(s.slider - t) - sc.cable.omega) <= sc.cable.omega_tolerance
            limit = 0.9 * ams.opt.step
            assert np.linalg.norm(s.slider - before.slider) <= limit + 1e-9
            carried = t + R @ R0.T @ (before.slider - t0)  # the last point, moved with the tool
            turn = np.linalg.norm(s.slider - carried)
            if k in turned:
                # the length of the step before, or the slider turned as far as it may
                room = limit - np.linalg.norm(carried - before.slider)
                assert abs(L[k] - L[k - 1]) < 1e-4 or turn > room - 1e-4
            else:
                assert turn < 1e-9
        # the paper's Alg. 1 carries its candidate with the tool: the cable's length moves
        _, paper = _plan(worlds[False], seed)
        assert all(s.candidate >= -1 for s in paper.steps)
        Lp = _lengths(paper)
        assert np.abs(np.diff(Lp)).sum() > 0.03
        ratio = np.abs(np.diff(L)).sum() / np.abs(np.diff(Lp)).sum()
        assert ratio < 0.9, (seed, ratio)
        ratios.append(ratio)
        turns.append(len(turned))
    best = int(np.argmin(ratios))
    assert ratios[best] < 0.25 and turns[best] >= 20, (ratios, turns)


def test_the_nearest_candidate_to_a_candidate_s_point_is_at_that_point(worlds):
    """After a pose off the candidates Alg. 1 tries the candidates nearest the slider
    first: the candidate nearest a candidate's own point sits at that point."""
    world = worlds[True]
    cs = AMSPlanner(CableChecks(world, scenario_gadget(world.scenario),
                                np.random.default_rng(0))).candidates
    t, R = np.array([0.4, -0.3, 1.1]), np.eye(3)[[1, 2, 0]]
    for i in range(len(cs)):
        p = cs.point(i, t, R)
        j = cs.nearest(p, t, R)
        np.testing.assert_allclose(cs.point(j, t, R), p, atol=1e-12)
        assert j <= i
