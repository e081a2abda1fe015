"""`check` on the benchmark tasks: the reachability Table I relies on."""

import copy
import subprocess
import sys

import pytest

from conftest import SCENARIOS, TASKS, WORKCELL
from tamp_tether.check import check_scenario
from tamp_tether.errors import PlanningFailed
from tamp_tether.scenario import load_scenario
from tamp_tether.solver import solve
from tamp_tether.world import build_world

EXPECTED = {  # pose -> master arms that can grasp the tool there
    "start": {"master.rarm"},
    "goal1": {"master.rarm"},
    "goal2": {"master.rarm"},
    "goal3": {"master.rarm"},
    "goal4": {"master.larm"},
    "goal5": {"master.larm"},
}


@pytest.fixture(scope="module")
def report(world):
    return check_scenario(world)


def test_every_pose_has_exactly_the_expected_hands(report):
    got = {p.name: set(p.reachable_arms()) for p in report.poses}
    assert got == EXPECTED
    assert report.ok


def test_the_tool_on_its_side_forces_a_different_grasp_than_the_start(tmp_path):
    """The tool lying on its side where only the right hand reaches: that hand grasps
    it there, and at the (upright) start, but with no grasp in common."""
    f = tmp_path / "side.yaml"
    f.write_text(f"extends: {WORKCELL}\ntask:\n  poses:\n"
                 "    side: {xyz: [0.50, -0.30, 0.94], rpy: [90 deg, 0, 90 deg]}\n"
                 "  goals: [side]\n")
    by_name = {p.name: p for p in check_scenario(build_world(load_scenario(f))).poses}

    def grasps(name):
        hand = next(h for h in by_name[name].hands if h.arm == "master.rarm")
        return {g.index for g, _ in hand.feasible}

    assert grasps("start") and grasps("side")
    assert not grasps("start") & grasps("side")


def test_feasible_grasps_really_reach_and_are_collision_free(world, report):
    from tamp_tether.geometry import pose_error
    from tamp_tether.world import Scene

    for p in report.poses:
        for h in p.hands:
            for g, r in h.feasible[:3]:
                T = world.kin.tcp_pose(r.q_grasp, h.arm)
                dp, dr = pose_error(T, p.T_world_tool @ g.T_tool_tcp)
                assert dp < 1e-4 and dr < 1e-3
                scene = Scene(tool=p.T_world_tool, tool_holders=frozenset({h.arm}),
                              tool_resting=True)
                assert not world.collision.contacts(r.q_grasp, scene)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_each_task_lists_start_and_its_goals(task):
    sc = load_scenario(TASKS[task])
    names = [sc.task.start, *sc.task.goals]
    assert len(names) == 4 and all(n in EXPECTED for n in names)


def _check(path, *args):
    return subprocess.run([sys.executable, "-m", "tamp_tether.cli", "check", str(path), *args],
                          capture_output=True, text=True, timeout=300)


def _task_with(tmp_path, name, body):
    """A scenario extending the benchmark workcell with ``body`` (YAML) appended."""
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"extends: {WORKCELL}\n{body}")
    return p


def test_cli_check_succeeds_on_task_i_and_names_the_hands():
    out = _check(TASKS["i"])
    assert out.returncode == 0, out.stderr
    assert "goal4 (goal 2)" in out.stdout and "graspable by larm" in out.stdout
    assert "check: all poses fine" in out.stdout


def test_unreachable_goal_is_exit_1_and_said_per_pose(tmp_path):
    out = _check(_task_with(tmp_path, "far", "task:\n  poses:\n"
                            "    start: {xyz: [0.40, -0.40, 0.935]}\n"
                            "    far: {xyz: [0.90, 0.0, 0.935]}\n"
                            "  goals: [far]\n"))
    assert out.returncode == 1
    assert "far (goal 1)" in out.stdout and "rarm: NOT graspable" in out.stdout
    assert "larm: NOT graspable" in out.stdout


def test_colliding_goal_is_exit_1(tmp_path):
    out = _check(_task_with(tmp_path, "sunk", "task:\n  poses:\n"
                            "    start: {xyz: [0.40, -0.40, 0.935]}\n"
                            "    sunk: {xyz: [0.45, -0.2, 0.90]}\n"
                            "  goals: [sunk]\n"))
    assert out.returncode == 1
    assert "sunk (goal 1)" in out.stdout and "35.0 mm below the table top" in out.stdout


def test_goal_inside_an_obstacle_reports_the_colliding_pair(tmp_path):
    out = _check(_task_with(tmp_path, "blocked", "workcell:\n  obstacles:\n"
                            "    - {name: block, shape: box, size: [0.1, 0.1, 0.1],"
                            " pose: {xyz: [0.5, -0.3, 0.965]}}\n"
                            "task: {goals: [goal1]}\n"))
    assert out.returncode == 1
    assert "COLLIDES obstacle/block <-> tool" in out.stdout


def test_a_block_stacked_on_an_obstacle_rests_on_it(tmp_path):
    stack = SCENARIOS / "pulley" / "suction_stack.yaml"
    out = _check(stack)
    assert out.returncode == 0, out.stdout
    high = tmp_path / "high.yaml"
    high.write_text(f"extends: {stack}\ntask:\n  poses:\n"
                    "    stacked: {xyz: [0.50, -0.15, 1.02]}\n")
    out = _check(high)
    assert out.returncode == 1
    assert "30.0 mm above the top of lower_block" in out.stdout
    beside = tmp_path / "beside.yaml"
    beside.write_text(f"extends: {stack}\ntask:\n  poses:\n"
                      "    stacked: {xyz: [0.53, -0.15, 0.992]}\n")
    out = _check(beside)
    assert out.returncode == 1 and "not inside the edges of the top of lower_block" in out.stdout
    heavy = tmp_path / "heavy.yaml"  # its centre of mass 4 cm off a 5 cm foot: it tips
    heavy.write_text(f"extends: {stack}\ntool: {{com: [0.04, 0.0, 0.0]}}\n")
    out = _check(heavy)
    assert out.returncode == 1 and "centre of mass is not over its footprint" in out.stdout


def test_every_shipped_scenario_passes_check():
    from tamp_tether.check import format_report
    from tamp_tether.world import build_world

    for path in sorted(SCENARIOS.rglob("*.yaml")):
        report = check_scenario(build_world(load_scenario(path)))
        assert report.ok, format_report(report)


@pytest.mark.parametrize("gadget, key", [
    ({"type": "spring9"}, "gadget.type"),
    ({"type": "balancer", "anchor": "up high"}, "gadget.anchor"),
    ({"type": "balancer", "anchor": [0.7, 0.0, 1.8], "tension": -5}, "gadget.tension"),
    ({"type": "balancer", "anchor": [0.7, 0.0, float("inf")]}, "gadget.anchor"),
    ({"type": "balancer", "anchor": [0.7, 0.0, 1.8], "tenshun": 10}, "gadget.tenshun"),
])
def test_check_rejects_the_gadgets_solve_rejects(world, gadget, key):
    """check loads the gadget through the call solve makes, before any IK."""
    from dataclasses import replace
    from types import MappingProxyType

    from tamp_tether.errors import GadgetError, ScenarioError
    from tamp_tether.gadgets.registry import load_gadget

    sc = world.scenario
    params = {k: v for k, v in gadget.items() if k != "type"}
    bad = replace(sc, gadget=replace(sc.gadget, type=gadget["type"],
                                     params=MappingProxyType(params)))
    with pytest.raises((ScenarioError, GadgetError)) as solve_err:
        load_gadget(bad.gadget.type, dict(bad.gadget.params), bad.source)  # what solve calls
    other = copy.copy(world)  # the same world, another gadget
    other.scenario = bad
    with pytest.raises((ScenarioError, GadgetError)) as check_err:
        check_scenario(other)
    assert str(check_err.value) == str(solve_err.value)
    assert key in str(check_err.value) and sc.source in str(check_err.value)
    if key == "gadget.type":
        assert "installed: balancer, pulley" in str(check_err.value)


def test_check_and_solve_agree_on_a_pose_whose_only_grasp_cannot_approach(tmp_path):
    """At this start the four-arm method's grasps leave one that passes the node test
    (IK and no collision at pre-grasp, grasp and lift), and its straight approach
    meets a joint jump: check says the pose cannot be grasped, with that reason, and
    solve fails at the start for it."""
    p = _task_with(tmp_path, "jump", "task:\n  poses:\n"
                   "    start: {xyz: [0.504, -0.1519, 0.935], rpy: [0, 0, 0.1517]}\n"
                   "    goal1: {xyz: [0.50, -0.30, 0.935], rpy: [0, 0, 90 deg]}\n"
                   "  start: start\n  goals: [goal1]\n")
    report = check_scenario(build_world(load_scenario(p)))
    start = next(r for r in report.poses if r.name == "start")
    rarm = next(h for h in start.hands if h.arm == "master.rarm")
    assert rarm.feasible and not rarm.lines_ok and not start.ok
    (why,) = rarm.line_failures
    assert why.startswith("approach failed: joint jump")
    out = _check(p)
    assert out.returncode == 1 and "every one fails its straight lines" in out.stdout
    with pytest.raises(PlanningFailed, match=r"at start.*approach failed: joint jump"):
        solve(load_scenario(p))
    # the master alone has other grasps there, and check says so
    assert _check(p, "--method", "tms").returncode == 0


def test_a_world_with_another_task_checks_as_one_built_for_it(world, scenario):
    """``World.with_task`` (the random suite's draw checks every candidate pose with
    the task's world) gives the report a world built from that scenario gives, after
    other poses were checked with the shared cell in between."""
    from dataclasses import replace

    from tamp_tether.check import CheckOptions, format_report
    from tamp_tether.scenario.schema import Pose, TaskSpec

    opt = CheckOptions(method="tms+ams")
    poses = [(0.45, -0.25, 0.6), (0.30, 0.40, -2.5), (0.55, 0.10, 3.0)]
    shared = []
    for x, y, yaw in poses:  # one after the other on the shared cell
        task = TaskSpec({"p": Pose((x, y, 0.935), (0.0, 0.0, yaw))}, "p", ("p",))
        shared.append(format_report(check_scenario(world.with_task(task), opt)))
    for (x, y, yaw), text in zip(reversed(poses), reversed(shared), strict=True):
        task = TaskSpec({"p": Pose((x, y, 0.935), (0.0, 0.0, yaw))}, "p", ("p",))
        fresh = build_world(replace(scenario, task=task))
        assert format_report(check_scenario(fresh, opt)) == text
    assert len(set(shared)) > 1, "the poses must not all give the same report"
