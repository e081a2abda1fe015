"""The master's task plan (TMS) on the benchmark workcell."""

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import TASKS, WORKCELL
from tamp_tether.geometry import pose_error
from tamp_tether.scenario import load_scenario
from tamp_tether.solver import SolveOptions, solve
from tamp_tether.task.actions import Handover, Pick, Place, Regrasp, Release
from tamp_tether.task.trajectory import walk
from tamp_tether.world import Scene

pytestmark = pytest.mark.slow


def _goal_places(actions):
    """Places the hand lets go of (the others are intermediate regrasp placements)."""
    return [a.at for a, b in itertools.pairwise(actions)
            if isinstance(a, Place) and isinstance(b, Release)]


def _scenario(tmp_path, name, body):
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"extends: {WORKCELL}\nname: {name}\n{body}")
    return load_scenario(p)


@pytest.fixture(scope="module")
def plan_i():
    return solve(load_scenario(TASKS["i"]), SolveOptions(method="tms"))


def test_left_side_goal_forces_a_handover(left_handover):
    # regrasp spots only on the right: the left goal can only be reached in the air
    _, sol = left_handover
    kinds = [a.kind for a in sol.task.actions]
    assert "handover" in kinds
    h = next(a for a in sol.task.actions if isinstance(a, Handover))
    assert (h.from_arm, h.to_arm) == ("master.rarm", "master.larm")
    place, last = sol.task.actions[-2:]
    assert isinstance(place, Place) and place.arm == "master.larm" and place.at == "goal4"
    assert isinstance(last, Release) and last.arm == "master.larm"
    first = sol.task.actions[0]
    assert isinstance(first, Pick) and first.arm == "master.rarm"


#: The tool lying on its side, right hand only: no grasp of the upright start works there
#: (test_check.py), so the grasp must change on the way.
SIDE = "side: {xyz: [0.50, -0.30, 0.94], rpy: [90 deg, 0, 90 deg]}"


def test_goal_orientation_unreachable_with_the_start_grasp_forces_a_regrasp(tmp_path):
    sc = _scenario(tmp_path, "turn", f"task:\n  poses:\n    {SIDE}\n  goals: [side]\n")
    sol = solve(sc, SolveOptions(method="tms"))
    acts = sol.task.actions
    changes = [a for a in acts if isinstance(a, (Regrasp, Handover))]
    assert changes, [a.describe() for a in acts]
    assert acts[0].grasp != changes[-1].grasp


#: Random task 7 of `bench --random 50 --seed 0 --goals 3` (its obstacle and goals): the
#: left hand sets the tool down at goal 2 and lets go, then the right hand takes it there
#: to goal 3, next to where the left hand let go.
HANDS_MEET = """\
workcell:
  obstacles:
  - {name: box0, shape: box, size: [0.041, 0.0499, 0.0724],
     pose: {xyz: [0.5995, -0.4711, 0.9512], rpy: [0.0, 0.0, 0.8569]}}
task:
  poses:
    start: {xyz: [0.4941, 0.3187, 0.94], rpy: [0.0, 0.0, 2.6447]}
    goal1: {xyz: [0.6201, 0.273, 0.94], rpy: [0.0, 0.0, -2.8253]}
    goal2: {xyz: [0.3748, -0.1441, 0.94], rpy: [0.0, 0.0, 2.1818]}
    goal3: {xyz: [0.3153, -0.0219, 0.94], rpy: [0.0, 0.0, -2.3167]}
  start: start
  goals: [goal1, goal2, goal3]
"""


def test_the_hand_that_let_go_goes_home_before_the_other_hand_picks(tmp_path):
    """The graph's node tests place the idle arm at home; the plan keeps it there: the
    hand that let go at the last goal moves home before the other picks (it stayed
    above goal 2, and every way of the right hand to goal 3 met it: no plan)."""
    sol = solve(_scenario(tmp_path, "meet", HANDS_MEET), SolveOptions(method="tms"))
    acts = sol.task.actions
    assert _goal_places(acts) == ["goal1", "goal2", "goal3"]
    k = next(k for k, a in enumerate(acts) if isinstance(a, Pick) and a.at == "goal2")
    assert isinstance(acts[k - 1], Release) and acts[k - 1].arm == "master.larm"
    assert acts[k].arm == "master.rarm"
    home_move = acts[k].segments[0]
    world = sol.world
    idx = world.kin.arms["master.larm"].q_index
    assert home_move.arm == "master.larm" and home_move.path[-1] == pytest.approx(
        world.home[idx], abs=1e-9)
    assert not np.allclose(home_move.path[0], world.home[idx])
    for s in walk(world, acts, sol.task.q_start, sol.task.T_tool_start, sol.task.grasps,
                  max_step=0.005):
        scene = Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=s.near_table)
        assert not world.collision.in_collision(s.q, scene), (s.index, s.action)


def test_every_path_is_collision_free_at_fine_resolution(plan_i):
    world = plan_i.world
    n = 0
    for s in walk(world, plan_i.task.actions, plan_i.task.q_start, plan_i.task.T_tool_start,
                  plan_i.task.grasps, max_step=0.005):
        scene = Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=s.near_table)
        assert not world.collision.in_collision(s.q, scene), (
            s.index, s.action, world.collision.contacts(s.q, scene))
        n += 1
    assert n > 1000


def test_plan_reaches_every_goal_with_the_tool_on_it(plan_i):
    sc = plan_i.scenario
    assert _goal_places(plan_i.task.actions) == list(sc.task.goals)
    # where the tool really is after each place: FK of the holding arm at the release
    samples = list(walk(plan_i.world, plan_i.task.actions, plan_i.task.q_start,
                        plan_i.task.T_tool_start, plan_i.task.grasps))
    acts = plan_i.task.actions
    for idx, p in enumerate(acts[:-1]):
        if not (isinstance(p, Place) and isinstance(acts[idx + 1], Release)):
            continue
        last_held = [s for s in samples if s.action == idx and s.holders][-1]
        dp, dr = pose_error(last_held.T_world_tool, sc.tool_pose(p.at))
        assert dp < 1e-3 and dr < 1e-2


def test_tms_is_judged_against_the_straight_cable(plan_i):
    v = plan_i.cable
    assert plan_i.status == v.status == "cable_collision"
    opens = [i for i, a in enumerate(plan_i.task.actions) if isinstance(a, (Release, Regrasp))]
    assert list(v.releases_under_tension) == opens  # the balancer pulls: no hold in TMS
    assert v.samples > 100


@pytest.mark.parametrize("task", ["ii", "iii", "iv", "v"])
def test_every_benchmark_task_gets_a_plan(task):
    sol = solve(load_scenario(TASKS[task]), SolveOptions(method="tms"))
    assert _goal_places(sol.task.actions) == list(sol.scenario.task.goals)
    assert sol.status in ("success", "cable_collision")


def _solve_cli(*args):
    return subprocess.run([sys.executable, "-m", "tamp_tether.cli", "solve", *args],
                          capture_output=True, text=True, timeout=600)


def test_same_seed_gives_the_same_plan(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"p{k}.json"
        r = _solve_cli(str(TASKS["iii"]), "--method", "tms", "--seed", "3", "--out", str(out))
        assert r.returncode == 1, r.stderr  # a Δ plan (the cable ignored): written, exit 1
        data = json.loads(out.read_text())
        assert data["status"] == "cable_collision"
        del data["run"]
        outs.append(data)
    assert outs[0] == outs[1]


def test_unreachable_goal_says_which_goal_and_why(tmp_path):
    p = tmp_path / "far.yaml"
    p.write_text(f"extends: {WORKCELL}\ntask:\n  poses:\n"
                 "    start: {xyz: [0.40, -0.40, 0.935]}\n"
                 "    far: {xyz: [0.90, 0.0, 0.935]}\n"
                 "  goals: [far]\n")
    r = _solve_cli(str(p), "--method", "tms", "--out", str(tmp_path / "x.json"))
    assert r.returncode == 1
    assert "goal 1 (far)" in r.stderr and "no master hand can grasp the tool at far" in r.stderr
    assert "no IK at grasp" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    # the run is recorded: status no_plan with the reason, valid against the plan schema
    import jsonschema

    from tamp_tether.export.plan_schema import PLAN_SCHEMA

    data = json.loads((tmp_path / "x.json").read_text())
    jsonschema.validate(data, PLAN_SCHEMA)
    assert data["status"] == "no_plan" and "goal 1 (far)" in data["reason"]


def _graph(path, method="tms+ams"):
    import numpy as np

    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.methods import get_method, master_problem
    from tamp_tether.task.placements import task_poses
    from tamp_tether.task.tms import build_graph
    from tamp_tether.world.world import build_world

    sc = load_scenario(path)
    world = build_world(sc)
    p = master_problem(get_method(method, sc.source), world, scenario_gadget(sc))
    graph = build_graph(world, p.grasps, task_poses(sc), p.via, np.random.default_rng(0),
                        p.options, p.arms)
    return sc, graph, [n for n in graph.poses if n not in sc.task.poses]


def test_a_later_stages_trouble_sends_the_search_another_way_without_blocking_it(tmp_path):
    """Trouble on an edge or at a pose makes it dearer: the next path goes round it,
    and with the trouble gone the first path comes back (nothing was blocked). The
    goal is on the left (goal4): the tool crosses the table on the way."""
    f = tmp_path / "left.yaml"
    f.write_text(f"extends: {TASKS['i']}\ntask: {{goals: [goal4]}}\n")
    sc, graph, via = _graph(f)
    start, goal = sc.task.start, sc.task.goals[0]
    first = [s.node for s in graph.search(start, goal, via)]
    assert len(first) > 2, first  # the tool goes through an intermediate pose
    edge = (first[0], first[1])
    graph.trouble[edge] += 1
    second = [s.node for s in graph.search(start, goal, via)]
    assert edge not in set(itertools.pairwise(second)), second
    middle = first[1][0]
    graph.trouble_at[middle] += 1
    third = [s.node for s in graph.search(start, goal, via)]
    assert middle not in {n[0] for n in third}, third
    assert not (graph.blocked or graph.blocked_nodes)
    graph.trouble.clear()
    graph.trouble_at.clear()
    assert [s.node for s in graph.search(start, goal, via)] == first


def _count_groundings(monkeypatch) -> list:
    """A list that gets an entry for every call of ``Grounder.ground`` from now on."""
    from tamp_tether.task.ground import Grounder

    calls: list = []
    real = Grounder.ground

    def counted(self, *args, **kwargs):
        calls.append(1)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Grounder, "ground", counted)
    return calls


def test_a_replan_on_the_same_graph_reuses_the_grounded_motions(monkeypatch):
    """The master's motions of a node path are grounded once per solve: planning again
    on the same graph grounds nothing and gives the same actions."""
    import numpy as np

    from tamp_tether.task import tms

    _, graph, _ = _graph(TASKS["iii"])
    calls = _count_groundings(monkeypatch)
    first = tms.plan_task(graph)
    n = len(calls)
    again = tms.plan_task(graph)
    assert n >= 1 and len(calls) == n
    assert again.edges == first.edges and len(again.actions) == len(first.actions)
    for a, b in zip(first.actions, again.actions, strict=True):
        assert a.describe() == b.describe()
        for sa, sb in zip(a.segments, b.segments, strict=True):
            assert np.array_equal(sa.path, sb.path) and not sb.path.flags.writeable


def test_a_search_is_run_again_only_when_a_block_or_trouble_it_read_changed(monkeypatch):
    sc, graph, via = _graph(TASKS["ii"])
    start, goal = sc.task.start, sc.task.goals[0]
    runs = []
    real = graph._search

    def counted(*args):
        runs.append(1)
        return real(*args)

    monkeypatch.setattr(graph, "_search", counted)
    first = graph.search(start, goal, via)
    assert graph.search(start, goal, via) == first and len(runs) == 1
    far = (("nowhere", 0, "master.rarm"), ("nowhere", 1, "master.rarm"))
    graph.trouble[far] += 1  # an edge this search never looked at
    graph.blocked_nodes.add(("nowhere", 2, "master.larm"))
    assert graph.search(start, goal, via) == first and len(runs) == 1
    graph.trouble[(first[0].node, first[1].node)] += 1  # one it took
    second = graph.search(start, goal, via)
    assert len(runs) == 2 and second != first
    _, fresh, _ = _graph(TASKS["ii"])
    fresh.trouble.update(graph.trouble)
    fresh.blocked_nodes |= graph.blocked_nodes
    assert fresh.search(start, goal, via) == second  # the memo changes nothing


def test_a_start_whose_every_node_is_blocked_says_why_each_was_blocked():
    from tamp_tether.task.regrasp import NoPath

    sc, graph, via = _graph(TASKS["iii"])
    start, goal = sc.task.start, sc.task.goals[0]
    nodes = [(start, gi, arm) for gi in range(len(graph.grasps)) for arm in graph.arms
             if graph.reach((start, gi, arm)) is not None]
    assert nodes
    for node in nodes:
        graph.blocked_nodes.add(node)
        graph.block_reasons[node] = "pick failed: a stand-in reason"
    with pytest.raises(NoPath) as e:
        graph.search(start, goal, via)
    msg = str(e.value)
    assert f"no master hand can grasp the tool at {start} and pick it up" in msg
    assert f"blocked (pick failed: a stand-in reason): {len(nodes)}" in msg


def test_a_leg_grounded_twice_gives_actions_of_their_own_and_every_sample_a_time(
        tmp_path, monkeypatch):
    """goal2 -> goal1 three times: from the second on the memo's grounded motions come back;
    the plan still has distinct action and segment objects, and the timing gives every
    sample its own time (with shared objects, the first leg's samples kept time 0)."""
    import numpy as np

    from tamp_tether.solver import SolveOptions, solve
    from tamp_tether.timing.schedule import time_plan

    f = tmp_path / "twice.yaml"
    f.write_text(f"extends: {TASKS['iii']}\nname: twice\n"
                 "task: {goals: [goal2, goal1, goal2, goal1, goal2, goal1]}\n")
    grounded = _count_groundings(monkeypatch)
    sol = solve(load_scenario(f), SolveOptions(method="tms"))
    assert len(grounded) < 6  # a leg came from the memo
    assert len({id(a) for a in sol.actions}) == len(sol.actions)
    segs = [s for a in sol.actions for s in a.segments]
    assert len({id(s) for s in segs}) == len(segs)
    timed = time_plan(sol)
    t = np.asarray(timed.sample_times)
    assert np.all(np.diff(t) >= 0) and np.all(t[1:] > 0)
    for (a0, a1), (b0, _) in itertools.pairwise(timed.action_times):
        assert a0 <= a1 <= b0 + 1e-9


def test_a_line_that_fails_by_its_own_kinematics_blocks_its_node(monkeypatch):
    """A straight line between two of a node's own configurations (here the lower onto
    the first goal) depends on that node alone: when it fails by its kinematics (a
    joint jump), the node is blocked and never tried again from another edge, and the
    plan reaches the goal with another grasp."""
    import numpy as np

    from tamp_tether.motion.cartesian import CartesianFailed
    from tamp_tether.task import ground, tms

    sc, graph, _ = _graph(TASKS["iii"])
    goal = sc.task.goals[0]
    first = tms.plan_task(graph)
    bad = next(e[1] for e, a in zip(first.edges, first.actions, strict=True)
               if isinstance(a, Place) and a.at == goal)
    _, graph, _ = _graph(TASKS["iii"])
    real = ground.cartesian_line
    tries = []

    def jumping(world, q_start, arm, T_end, scene, *args, **kwargs):
        r = graph.reach(bad)
        idx = world.kin.arms[arm].q_index
        if arm == bad[2] and np.allclose(q_start[idx], r.q_lift[idx]):
            tries.append(1)
            raise CartesianFailed("joint jump", 8)
        return real(world, q_start, arm, T_end, scene, *args, **kwargs)

    monkeypatch.setattr(ground, "cartesian_line", jumping)
    plan = tms.plan_task(graph)
    assert bad in graph.blocked_nodes and "joint jump" in graph.block_reasons[bad]
    assert len(tries) == 1
    assert bad not in {e[1] for e in plan.edges}
    assert any(isinstance(a, Place) and a.at == goal for a in plan.actions)


def test_the_graph_s_work_budget_ends_a_search_with_a_reason_not_a_wall_clock():
    """With a budget of node evaluations smaller than task iii needs, its plan fails
    saying so, where (the goal, the search), and after exactly that many
    evaluations; the same budget gives the same failure again."""
    from dataclasses import replace

    from tamp_tether.errors import PlanningFailed
    from tamp_tether.task import tms

    _, graph, _ = _graph(TASKS["iii"], method="tms")
    needed = tms.plan_task(graph).nodes_evaluated
    budget = needed // 2
    messages = []
    for _ in range(2):
        _, graph, _ = _graph(TASKS["iii"], method="tms")
        graph.opt = replace(graph.opt, max_evaluations=budget)
        with pytest.raises(PlanningFailed) as err:
            tms.plan_task(graph)
        assert graph.stats.evaluated == budget
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert f"work budget is spent ({budget} nodes evaluated), in the search from" in messages[0]
    assert messages[0].startswith("goal ")


def test_a_carry_that_fails_one_way_is_the_earlier_carry_backwards(monkeypatch):
    """Task iii's first carry between two poses, grounded; then the carry back, with
    every planner failing: it is the first carry's path backwards, from the second
    node's joints to the first's, and every point of it is collision-free and keeps
    the carry limits. With no earlier carry the failure stands."""
    import numpy as np

    import tamp_tether.task.ground as ground_mod
    from tamp_tether.motion.cartesian import CartesianFailed
    from tamp_tether.motion.rrt import MotionFailed
    from tamp_tether.task.ground import Grounder, GroundingFailed, carry_test

    sc, graph, via = _graph(TASKS["iii"])
    steps = graph.search(sc.task.start, sc.task.goals[0], via)
    k = next(i for i, s in enumerate(steps) if s.edge == "transfer")
    a, b = steps[k - 1].node, steps[k].node
    world = graph.world
    carry = ground_mod.CABLE_CARRY  # the four-arm method's limits, as _graph's
    g = Grounder(graph, None, carry)

    def config(node):
        r = graph.reach(node)
        return r.q_lift if graph.poses[node[0]].kind == "table" else r.q_grasp

    q_a = world.home.copy()
    idx = world.kin.arms[a[2]].q_index
    q_a[idx] = config(a)[idx]
    there = g._carry(ground_mod._Cursor(q_a.copy()), b, config(b), (a, b))

    def fail(*args, **kw):
        raise CartesianFailed("forced", 0)

    def fail_free(*args, **kw):
        raise MotionFailed("forced")

    monkeypatch.setattr(ground_mod, "cartesian_line", fail)
    monkeypatch.setattr(ground_mod, "plan_free_move", fail_free)
    q_b = q_a.copy()
    q_b[idx] = there.path[-1]
    back = g._carry(ground_mod._Cursor(q_b.copy()), a, config(a), (b, a))
    np.testing.assert_array_equal(back.path, there.path[::-1])
    np.testing.assert_array_equal(back.path[-1], config(a)[idx])
    test = carry_test(world, carry)
    T_tcp_tool = np.linalg.inv(graph.grasps[a[1]].T_tool_tcp)
    scene = g._carried(a)
    for p in back.path:
        q = q_b.copy()
        q[idx] = p
        assert not world.collision.in_collision(q, scene)
        assert not test(q, world.kin.tcp_pose(q, a[2]) @ T_tcp_tool, a[2])
    graph.carries.clear()
    with pytest.raises(GroundingFailed):
        g._carry(ground_mod._Cursor(q_b.copy()), a, config(a), (b, a))
