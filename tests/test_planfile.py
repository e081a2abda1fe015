"""The plan file: round trip through its JSON Schema, times that agree."""

import itertools
import json

import jsonschema
import numpy as np
import pytest

from conftest import TASKS
from tamp_tether.cli import main
from tamp_tether.export.plan_schema import PLAN_SCHEMA
from tamp_tether.export.planfile import FORMAT, write_plan
from tamp_tether.export.planread import joint_table
from tamp_tether.timing.schedule import time_plan

#: the tests of the shared plans read task iii's (see conftest.py)
pytestmark = pytest.mark.tasks("iii")


@pytest.fixture(scope="module")
def plan_iii(solutions, tmp_path_factory):
    sol = solutions["iii"]
    path = write_plan(sol, tmp_path_factory.mktemp("plan") / "iii.json", time_plan(sol))
    return sol, json.loads(path.read_text())


def test_four_arm_plan_file_matches_its_schema(plan_iii):
    _, plan = plan_iii
    jsonschema.validate(plan, PLAN_SCHEMA)
    assert plan["format"] == FORMAT and plan["status"] == "success"
    assert plan["package_versions"]["placo"] and plan["package_versions"]["tamp-tether"]
    # Alg. 1 went through every master sample at least once
    n_master = len({s["master_sample"] for s in plan["assistant"]["samples"]})
    assert plan["metrics"]["assistant_samples_evaluated"] >= n_master > 0
    # a broken file does not pass
    bad = json.loads(json.dumps(plan))
    bad["trajectories"]["master"]["points"][0]["positions"] = "zero"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, PLAN_SCHEMA)


def test_times_in_the_plan_file_agree(plan_iii):
    sol, plan = plan_iii
    actions = plan["actions"]
    assert [a["kind"] for a in actions] == [a.kind for a in sol.actions]
    free = plan["assistant"]["free_arm"]
    segs = [s for a in actions for s in a["segments"]]
    master = [s for s in segs if s["arm"] != free]
    for a, b in itertools.pairwise(master):  # the master's in order, one at a time
        assert a["end_time"] <= b["start_time"] + 1e-6
    # the free hand's moves: its free moves, approaches onto the cable and departs off
    # it may run with the master's, the rest between
    alongside = [s for s in segs if s["arm"] == free and any(
        min(s["end_time"], m["end_time"]) - max(s["start_time"], m["start_time"]) > 1e-6
        for m in master)]
    assert alongside and all(s["kind"] in ("free", "approach", "depart") for s in alongside)
    rest = sorted((s for s in segs if s not in alongside), key=lambda s: s["start_time"])
    for a, b in itertools.pairwise(rest):
        assert a["end_time"] == pytest.approx(b["start_time"], abs=1e-6)
    for a in actions:
        assert a["start_time"] <= a["end_time"]
        assert a["start_time"] == pytest.approx(min(s["start_time"] for s in a["segments"]))
        assert a["end_time"] == pytest.approx(max(s["end_time"] for s in a["segments"]))
    times = [s["time"] for s in plan["samples"]]
    assert np.all(np.diff(times) >= -1e-6), "samples are reached in order"
    master_idx = [i for i, a in enumerate(sol.actions) if a in sol.task.actions]
    for s in plan["samples"]:  # each sample lies within its master action's time
        a = actions[master_idx[s["action"]]]
        assert a["start_time"] - 1e-6 <= s["time"] <= a["end_time"] + 1e-6
    for robot, traj in plan["trajectories"].items():
        t = [p["time_from_start"] for p in traj["points"]]
        assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(
            plan["metrics"]["execution_duration"], abs=1e-5), robot
        assert len(traj["joint_names"]) == len(traj["points"][0]["positions"])
        assert not any("/" in n for n in traj["joint_names"])  # the controller's names
    holds = [e for e in plan["gadget"]["events"] if e["kind"] == "cable_hold"]
    assert len(holds) == sum(a.kind == "cable_hold" for a in sol.actions) > 0


def test_cli_plan_schema_is_the_one_the_file_follows(capsys):
    assert main(["schema", "--plan"]) == 0
    assert json.loads(capsys.readouterr().out)["title"].endswith(FORMAT + ")")


def test_master_only_plan_file_matches_the_schema(tmp_path):
    out = tmp_path / "tms.json"
    # a Δ plan is written in full and exits 1 (only a validated success exits 0)
    assert main(["solve", str(TASKS["iii"]), "--method", "tms", "--out", str(out)]) == 1
    plan = json.loads(out.read_text())
    jsonschema.validate(plan, PLAN_SCHEMA)
    assert plan["assistant"] is None and plan["status"] == "cable_collision"
    assert all(len(s["cable"]) == 2 for s in plan["samples"])  # the straight cable


def test_plan_schema_is_a_valid_draft_2020_12_schema():
    jsonschema.Draft202012Validator.check_schema(PLAN_SCHEMA)


def test_the_written_plan_file_passes_the_plan_reader(plan_iii, tmp_path):
    from tamp_tether.export.plan_reader import read_plan

    sol, plan = plan_iii
    path = write_plan(sol, tmp_path / "iii.json", time_plan(sol))
    assert read_plan(path) == plan


def _with_a_transition(sol, steps: int = 3):
    """The solution with its slider's largest step between two samples (outside the
    tension holds and the free hand's moves tied to the master) made a transition: the
    master arrives at the later sample with the slider where it was and waits while
    the slider moves there in ``steps`` steps along the straight joint line. The
    planner makes such moves where it cannot spread them over the master's motion
    (Table I task ii has some); task iii's plan has none left, and this tests how
    the plan file and the timing show one. Returns (solution, slider step [m])."""
    from dataclasses import replace

    from tamp_tether.cable.checks import CableChecks
    from tamp_tether.gadgets.registry import load_gadget
    from tamp_tether.solver import assistant_samples

    w, sc, task, plan = sol.world, sol.scenario, sol.task, sol.assistant
    checks = CableChecks(w, load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source),
                         np.random.default_rng(0))
    samples = assistant_samples(w, task)
    busy = set()
    for h in sol.holds:
        busy.update(range(h.start - 1, h.end + 2))
        for tied in (h.lead, h.trail, h.approach, h.depart):
            busy.update(range(min(tied, default=0) - 1, max(tied, default=-1) + 2))
    by = plan.by_sample()
    assert not any(st.transition for st in plan.steps)
    g = plan.grasp

    def step(k):
        return float(np.linalg.norm(by[k][-1].slider - by[k - 1][-1].slider))

    k = max((k for k in range(2, len(samples)) if k not in busy and k - 1 not in busy),
            key=step)
    a, b, s = by[k - 1][-1], by[k][-1], samples[k]
    t = checks.attach(s)[0]

    def pose(q_arm, transition):
        q = checks.q_from(replace(b, q_arm=q_arm), s, g)
        pt = checks.slider_point(q, g)
        cable = checks.cable_shape(t, pt, checks.source(q)).points
        return replace(b, transition=transition, q_arm=q_arm, slider=pt, cable=cable,
                       candidate=-1)

    moving = [pose(a.q_arm + (b.q_arm - a.q_arm) * (j / (steps + 1)), True)
              for j in range(1, steps + 1)]
    moving[0] = replace(moving[0], cable_before=pose(a.q_arm, True).cable,
                        wait_why="made a transition by the test")
    new = tuple(st for j in sorted(by) for st in ([*moving, b] if j == k else by[j]))
    return replace(sol, assistant=replace(plan, steps=new)), step(k)


def test_every_sample_is_the_cable_at_its_time(plan_iii, tmp_path):
    """Each sample's slider point is where the plan's trajectory puts the slider at the
    sample's time (FK of the slider arm, 1 mm); where the slider moves while the master
    waits, the master's arrival and every step of the move are samples of their own,
    with the tool standing still meanwhile."""
    sol, d = _with_a_transition(plan_iii[0])
    assert d > 1e-3
    plan = json.loads(write_plan(sol, tmp_path / "iii.json", time_plan(sol)).read_text())
    w = sol.world
    t_all, Q, _, _ = joint_table(plan, w.kin.joint_names)
    arm = plan["assistant"]["slider_arm"]
    b = sol.scenario.cable.slider.offset
    for s in plan["samples"]:
        q = np.array([np.interp(s["time"], t_all, Q[:, j]) for j in range(Q.shape[1])])
        at = w.kin.tcp_pose(q, arm)[:3, 3] - np.array([0.0, 0.0, b / 2])
        assert np.linalg.norm(at - s["slider"]) < 1e-3, (s["index"], s["time"])
        assert np.allclose(s["cable"][1], s["slider"], atol=1e-6)
    moves = [list(g) for _, g in itertools.groupby(plan["samples"], key=lambda s: s["index"])]
    moves = [g for g in moves if len(g) > 1]
    assert moves, "task iii's plan has slider moves while the master waits"
    far = 0.0
    for g in moves:
        *trans, own = g
        assert all(s["transition"] for s in trans) and not own["transition"]
        assert [s["time"] for s in g] == sorted(s["time"] for s in g)
        assert all(s["T_world_tool"] == own["T_world_tool"] for s in trans)
        far = max(far, float(np.linalg.norm(np.subtract(trans[0]["slider"], own["slider"]))))
    # the slider really travels while the master waits (at the arrival it is not
    # where the sample's own cable says): the first of the 3 steps is 3/4 of the way off
    assert far > 0.7 * d
