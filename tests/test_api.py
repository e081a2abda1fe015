"""The Python API (``tamp_tether``: load_scenario, build_world, solve, Plan, validate,
write_replay) and the examples that use it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import tamp_tether as tt
from conftest import POWER_CORD, ROOT, TASKS, WORKCELL
from tamp_tether.errors import NoPlanInFile, PlanFileError, ScenarioError
from tamp_tether.export.planfile import plan_to_dict


def _planned(plan: tt.Plan) -> dict:
    """The plan's content that depends only on scenario, method and seed."""
    return {k: v for k, v in plan.data.items() if k != "run"}


@pytest.fixture(scope="module")
def iii():
    """mid_spot task iii and its world, reused by the tests below."""
    sc = tt.load_scenario(TASKS["iii"])
    return sc, tt.build_world(sc)


@pytest.fixture(scope="module")
def tms_plan(iii):
    return tt.solve(iii[1], method="tms", seed=2)


def test_import_is_light_until_the_api_is_used():
    code = ("import sys, tamp_tether as tt; heavy = 'pinocchio' in sys.modules; "
            "tt.Plan; print(heavy, 'pinocchio' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "True"]


def test_a_scenario_written_in_code_extends_a_file_relative_to_base_dir():
    sc = tt.load_scenario({"extends": "workcell.yaml", "name": "mine",
                           "task": {"goals": ["goal2", "goal1"]}}, base_dir=WORKCELL.parent)
    base = tt.load_scenario(WORKCELL)
    assert sc.name == "mine" and list(sc.task.goals) == ["goal2", "goal1"]
    assert sc.tool_pose("goal2").tolist() == base.tool_pose("goal2").tolist()
    assert sc.content_hash != base.content_hash


def test_a_bad_key_in_a_mapping_names_the_mapping_and_the_key(tmp_path):
    with pytest.raises(ScenarioError) as e:
        tt.load_scenario({"extends": str(WORKCELL), "task": {"goals": ["goal2"], "goals2": 1}},
                         base_dir=tmp_path)
    assert "<mapping>" in str(e.value) and "task.goals2" in str(e.value)


def test_a_reused_world_gives_the_plan_of_a_new_one(iii, tms_plan):
    sc, world = iii
    again = tt.solve(world, method="tms", seed=2)
    fresh = tt.solve(sc, method="tms", seed=2)  # its own world
    assert _planned(again) == _planned(tms_plan) == _planned(fresh)


def test_four_arm_plan_on_a_reused_world_equals_the_fresh_process_one(power_cord):
    """tms+ams on a world that has already planned with another method equals the
    background worker's plan (its own world, its own process): the pulley's
    power_cord, a four-arm plan with a gadget that has state."""
    world = tt.build_world(tt.load_scenario(POWER_CORD))
    tt.solve(world, method="tms", seed=1)  # whatever ran before on this world
    plan = tt.solve(world)
    assert plan.ok, plan.reason
    fresh = plan_to_dict(power_cord)
    assert plan.data["assistant"] == json.loads(json.dumps(fresh["assistant"]))
    assert [(a["description"], [s["waypoints"] for s in a["segments"]])
            for a in plan.data["actions"]] == [
        (a["description"], [s["waypoints"] for s in a["segments"]]) for a in fresh["actions"]]
    assert plan.report is not None and plan.report.ok


def test_plan_write_then_read_is_the_same_plan(iii, tms_plan, tmp_path):
    path = tms_plan.write(tmp_path / "p.json")
    back = tt.Plan.read(path, iii[0])
    assert back == tms_plan
    assert path.read_text() == tms_plan.to_json()
    assert not list(tmp_path.glob("*.tmp*"))


def test_a_plan_read_for_another_scenario_is_refused(tms_plan, tmp_path):
    path = tms_plan.write(tmp_path / "p.json")
    with pytest.raises(PlanFileError, match=r"scenario\.content_hash"):
        tt.Plan.read(path, tt.load_scenario(TASKS["ii"]))
    with pytest.raises(PlanFileError, match=r"scenario\.content_hash"):
        tt.write_replay(tt.Plan.read(path), tmp_path / "r.html", tt.load_scenario(TASKS["ii"]))
    assert not (tmp_path / "r.html").exists()


def test_reading_a_broken_plan_file_names_the_key(tms_plan, tmp_path):
    data = json.loads(tms_plan.to_json())
    data["seed"] = "zero"
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(PlanFileError) as e:
        tt.Plan.read(tmp_path / "bad.json")
    assert "seed" in str(e.value)


def test_plan_fields_and_joint_table_follow_the_file(iii, tms_plan):
    _sc, world = iii
    p = tms_plan
    assert (p.method, p.seed, p.status) == ("tms", 2, "cable_collision")
    assert p.reason.startswith("cable_collision: cable touches")
    assert p.metrics["handovers"] == sum(a["kind"] == "handover" for a in p.actions)
    t, names, q = p.joint_table()
    assert names == list(world.kin.joint_names) and q.shape == (len(t), len(names))
    assert np.all(np.diff(t) > 0)
    last = p.trajectories["master"]["points"][-1]
    cols = [names.index(f"master/{n}") for n in p.trajectories["master"]["joint_names"]]
    assert np.allclose(q[-1, cols], last["positions"])
    assert t[-1] == pytest.approx(p.metrics["execution_duration"], abs=0.03)


def test_validate_takes_a_plan_or_its_content(iii, tms_plan):
    sc, world = iii
    report = tt.validate(world, tms_plan)
    assert not report.ok  # the master alone: its cable touches the hand
    assert any(v.what == "collision" and "cable" in v.detail for v in report.violations)
    assert tt.validate(sc, json.loads(tms_plan.to_json())).violations == report.violations
    bad = {**json.loads(tms_plan.to_json()), "q_start": "home"}
    with pytest.raises(PlanFileError):
        tt.validate(world, bad)
    with pytest.raises(PlanFileError, match="q_start"):
        tt.validate(world, {**json.loads(tms_plan.to_json()), "q_start": [float("nan")] * 30})
    other = tt.load_scenario(TASKS["ii"])  # the same workcell, other goals
    with pytest.raises(PlanFileError, match=r"scenario\.content_hash"):
        tt.validate(other, tms_plan)


def test_a_failed_plan_has_a_reason_and_nothing_to_check(iii, tmp_path):
    _sc, world = iii
    plan = tt.solve(world, method="tms", seed=0, time_limit=1e-3)
    assert plan.status == "timeout" and plan.reason and plan.actions == []
    with pytest.raises(NoPlanInFile):
        tt.validate(world, plan)
    with pytest.raises(NoPlanInFile):
        tt.write_replay(plan, tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()


def test_write_replay_needs_the_scenario(iii, tms_plan, tmp_path):
    alone = tt.Plan.read(tms_plan.write(tmp_path / "p.json"))
    with pytest.raises(ValueError, match="scenario"):
        tt.write_replay(alone, tmp_path / "r2.html")
    assert not (tmp_path / "r2.html").exists()
    page = tt.write_replay(alone, tmp_path / "r.html", iii[0]).read_text()
    timeline = page[page.index("tamp-tether-timeline"):].split("</table>")[0]
    assert all(a["description"] in timeline for a in tms_plan.actions)


def _example(name: str, *args: str) -> str:
    run = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout


def test_example_plan_in_code_plans_writes_and_replays(example_plan_in_code):
    """The example run as a user runs it (its own process; the suite's background
    worker runs it)."""
    code, out, err, folder = example_plan_in_code
    assert code == 0, err[-2000:]
    assert out.startswith("there_and_back: success (tms+ams, seed 0)")
    plan = tt.Plan.read(folder / "there_and_back.plan.json")
    assert plan.ok and [a["description"] for a in plan.actions] == [
        line.split("s  ", 1)[1] for line in out.splitlines()[1:1 + len(plan.actions)]]
    assert plan.data["assistant"] is not None
    assert "tamp-tether-timeline" in (folder / "there_and_back.html").read_text()


def test_example_sweep_prints_one_row_per_seed():
    rows = _example("sweep_seeds.py", "balancer/mid_spot/task_iii.yaml", "--seeds", "2"
                    ).splitlines()
    assert rows[0].split()[:2] == ["seed", "status"]
    assert [r.split()[:2] for r in rows[1:]] == [["0", "cable_collision"],
                                                 ["1", "cable_collision"]]
