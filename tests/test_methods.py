"""The methods as objects, and `check` seeing what each method's planner sees."""

from __future__ import annotations

import json

import pytest

from conftest import WORKCELL
from tamp_tether.cli import main
from tamp_tether.errors import ScenarioError
from tamp_tether.methods import METHODS, get_method
from tamp_tether.scenario.schema import METHODS as METHOD_NAMES

# a goal the right hand reaches only with grasps that cover the cable's cone (the
# cable exit turned towards the master): graspable for the master alone, not with
# the grasps that leave the slider room
NON_ROOMY = f"""extends: {WORKCELL}
name: non_roomy
task:
  poses:
    probe: {{xyz: [0.50, -0.30, 0.935], rpy: [0, 0, 0]}}
  goals: [probe]
"""


def test_every_method_has_one_object_and_one_name():
    assert tuple(METHODS) == METHOD_NAMES
    assert get_method("tms+ams").by_assistant and not get_method("tms").has_slider
    assert get_method("cms").slider_arms == ("master.larm",)
    assert get_method("csh").straight_cable and get_method("csh").via == "air"
    with pytest.raises(ScenarioError, match="one of the methods tms\\+ams, tms, cms, csh"):
        get_method("magic", "x.yaml")


@pytest.fixture
def non_roomy(tmp_path):
    p = tmp_path / "non_roomy.yaml"
    p.write_text(NON_ROOMY)
    return p


def test_check_and_solve_agree_on_a_goal_only_non_roomy_grasps_reach(non_roomy, tmp_path,
                                                                     capsys):
    assert main(["check", str(non_roomy), "--method", "tms"]) == 0
    out = capsys.readouterr().out
    assert "as method tms sees it" in out and "probe (goal 1)" in out
    # the four-arm method (the scenario's) uses the roomy grasps only: check says so ...
    assert main(["check", str(non_roomy)]) == 1
    out = capsys.readouterr().out
    probe = out[out.index("probe (goal 1)"):]
    assert "rarm: NOT graspable" in probe and "-> PROBLEM" in probe
    # ... and solve fails there for the same reason, before any motion is planned
    plan = tmp_path / "p.json"
    assert main(["solve", str(non_roomy), "--out", str(plan)]) == 1
    doc = json.loads(plan.read_text())
    assert doc["status"] == "no_plan"
    assert "no master hand can grasp the tool at probe" in doc["reason"]


def test_a_master_with_no_sequence_under_the_cable_room_limits_tries_them_relaxed(
        world, scenario, monkeypatch):
    """The relaxed problem has every grasp and the 45 deg exit limit (its poses include
    the strict ones); solve tries it when the strict search finds no sequence, says so
    in the solution, and names both failures when neither works."""
    import math

    import tamp_tether.solver as solver_mod
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.methods import master_problem
    from tamp_tether.task.grasp_cache import cached_grasps
    from tamp_tether.task.tms import NoSequence

    method = get_method("tms+ams")
    gadget = scenario_gadget(scenario)
    strict = master_problem(method, world, gadget)
    loose = master_problem(method, world, gadget, relaxed=True)
    assert len(loose.grasps) == len(cached_grasps(world, "master.rarm")) > len(strict.grasps)
    assert loose.options.carry.max_exit_tilt == pytest.approx(math.radians(45))
    assert strict.options.carry.max_exit_tilt == pytest.approx(math.radians(20))
    names = {p.name for p in loose.via}
    assert {p.name for p in strict.via} <= names

    graphs = []

    def fake(sc, w, g, graph, rng, opt, *rest):
        graphs.append((len(graph.grasps), opt.tms.carry.max_exit_tilt))
        if len(graphs) == 1:
            raise NoSequence("goal 1 (goal1): no sequence (strict)")
        return solver_mod.Solution(sc, "tms+ams", 0, "success", None, None, {}, w)

    monkeypatch.setattr(solver_mod, "_solve_with_slider", fake)
    sol = solver_mod.solve(scenario, solver_mod.SolveOptions(method="tms+ams"), world)
    assert sol.cable_room == "relaxed"
    assert graphs == [(len(strict.grasps), strict.options.carry.max_exit_tilt),
                      (len(loose.grasps), loose.options.carry.max_exit_tilt)]

    def never(*args):
        raise NoSequence("goal 1 (goal1): no sequence")

    monkeypatch.setattr(solver_mod, "_solve_with_slider", never)
    with pytest.raises(NoSequence, match="no sequence; with the cable-room limits relaxed: "
                                         "goal 1"):
        solver_mod.solve(scenario, solver_mod.SolveOptions(method="tms+ams"), world)
