"""The four-arm method (tms+ams) on the benchmark tasks i-v, re-checked with the
world model only: the planner's own clearance figures are not trusted."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import PAPER_TASKS, SOLVED, TASKS
from tamp_tether.cable.ends import TRIM_SLIDER, TRIM_SOURCE, TRIM_TOOL
from tamp_tether.gadgets.registry import load_gadget
from tamp_tether.geometry import trim_segment
from tamp_tether.solver import assistant_samples
from tamp_tether.task.actions import CableHold, Regrasp, Release, SymbolicState
from tamp_tether.world.collision import Attached, Scene


def _held_free_arm(sol):
    """Per master action index inside a hold window: the free arm's joints there."""
    out = {}
    for h in sol.holds:
        q = h.hold.segments[-1].path[-1]
        for a in range(h.window.first, h.window.last + 1):
            out[a] = q
    return out


@pytest.mark.parametrize("task", list(SOLVED))
def test_cable_is_clear_at_every_sample(solutions, task):
    sol = solutions[task]
    assert sol.status == "success", sol.cable.summary()
    w, plan = sol.world, sol.assistant
    gadget = load_gadget(sol.scenario.gadget.type, dict(sol.scenario.gadget.params), "")
    samples = assistant_samples(w, sol.task)
    slider_idx = w.kin.arms[plan.grasp.arm].q_index
    free_idx = w.kin.arms[plan.free_arm].q_index
    held = _held_free_arm(sol)
    b = sol.scenario.cable.slider.offset
    T_box = np.eye(4)  # the slider box centre is the TCP; it turns with the hand
    worst = np.inf
    assert len({s.sample for s in plan.steps}) == len(samples)
    for step in plan.steps:
        s = samples[step.sample]
        q = s.q.copy()
        q[slider_idx] = step.q_arm
        touching = frozenset()
        if s.action in held:
            q[free_idx] = held[s.action]
            touching = frozenset({plan.free_arm})
        # the slider really is in the hand, upright
        T_tcp = w.kin.tcp_pose(q, plan.grasp.arm)
        assert np.linalg.norm(T_tcp[:3, 3] - (step.slider + [0, 0, b / 2])) < 1e-3
        assert abs(T_tcp[2, 0]) > 0.999
        # the cable runs tool attach -> slider -> gadget source
        attach = w.attach_frame(s.q, s.T_world_tool)[:3, 3]
        hands = {a: w.kin.tcp_pose(q, a) for a in w.arms_of("assistant")}
        assert np.allclose(step.cable[0], attach, atol=1e-6)
        assert np.allclose(step.cable[1], step.slider, atol=1e-6)
        assert np.allclose(step.cable[-1], gadget.source(hands), atol=1e-6)
        seg1 = trim_segment(step.cable[0], step.cable[1], TRIM_TOOL, TRIM_SLIDER)
        seg2 = trim_segment(step.cable[2], step.cable[-1], TRIM_SLIDER, TRIM_SOURCE)
        scene = Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=s.near_table,
                      slider=Attached(plan.grasp.arm, T_box), cable=(seg1, seg2),
                      cable_touching=touching)
        assert not w.collision.in_collision(q, scene), (step.sample, w.collision.contacts(q, scene))
        for p0, p1 in (seg1, seg2):
            worst = min(worst, w.collision.segment_clearance(q, scene, p0, p1).distance)
    assert worst > 0.0


@pytest.mark.parametrize("task", list(SOLVED))
def test_every_release_is_under_a_tension_hold(solutions, task):
    sol = solutions[task]
    releases = [i for i, a in enumerate(sol.actions) if isinstance(a, (Release, Regrasp))]
    assert releases, "the task has no release: the test would prove nothing"
    state = SymbolicState(tool_at=sol.scenario.task.start)
    for i, a in enumerate(sol.actions):
        if i in releases:
            assert state.cable_held, f"action {i} ({a.describe()}) without a cable hold"
        a.check(state)
        state = a.effect(state)
    # and the holding hand really is on the slider -> source segment
    samples = assistant_samples(sol.world, sol.task)
    assert len(sol.holds) == len([a for a in sol.actions if isinstance(a, CableHold)]) > 0
    for h in sol.holds:
        last = max(s.index for s in samples if s.action < h.window.first)
        step = next(st for st in sol.assistant.steps if st.sample == last and not st.transition)
        top, src = step.cable[2], step.cable[-1]
        d = src - top
        t = np.clip((h.point - top) @ d / (d @ d), 0.0, 1.0)
        assert np.linalg.norm(top + t * d - h.point) < 1e-3


def test_the_paper_workcell_crosses_the_table_by_a_handover_in_the_air(paper_handover):
    """The Table I workcell has no table spot both master hands reach, and the goal on
    the left is out of the right hand's reach: the four arms hand the tool over in
    the air, and the plan the job writes passes the independent re-check."""
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.methods import TMS_AMS, master_problem
    from tamp_tether.scenario.loader import load_scenario
    from tamp_tether.task.actions import Handover
    from tamp_tether.task.placements import task_poses
    from tamp_tether.task.tms import build_graph
    from tamp_tether.world.world import build_world

    sc = load_scenario(PAPER_TASKS["i"].parent / "handover.yaml")
    world = build_world(sc)
    problem = master_problem(TMS_AMS, world, scenario_gadget(sc))
    graph = build_graph(world, problem.grasps, task_poses(sc), problem.via,
                        np.random.default_rng(0), problem.options)
    grasps = range(len(problem.grasps))
    goal = sc.task.goals[-1]
    assert not any(graph.reach((goal, g, "master.rarm")) for g in grasps)
    assert any(graph.reach((sc.task.start, g, "master.rarm")) for g in grasps)
    for p in problem.via:
        if p.kind == "table":  # no spot where one hand puts it down and the other picks
            assert sum(any(graph.reach((p.name, g, arm)) for g in grasps)
                       for arm in ("master.rarm", "master.larm")) <= 1, p.name

    ok, reason, actions = paper_handover  # run_job on the scenario, in the background
    assert ok, reason  # planned, cable clear, and the re-check found nothing
    handovers = [a for a in actions if isinstance(a, Handover)]
    assert handovers
    assert all(graph.poses[a.at].kind == "air" for a in handovers)
    assert handovers[-1].to_arm == "master.larm"


def test_a_graph_run_out_by_replans_says_what_the_assistant_could_not_do(monkeypatch):
    """When the master's replans around the assistant's failures leave its graph no
    way to a goal, the failure names both: the graph's and the assistant's last."""
    import tamp_tether.solver as solve_mod
    from tamp_tether.cable.ams import AssistantFailed
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.scenario.loader import load_scenario

    real_plan_task = solve_mod.plan_task
    calls = []

    def plan_task(graph, options=None):
        calls.append(1)
        if len(calls) > 1:
            raise PlanningFailed("goal 1 (goal2): no sequence of transfers, regrasps and "
                                 "handovers from start to goal2")
        return real_plan_task(graph, options)

    def stuck(ams, samples, task, *args, **kwargs):
        raise AssistantFailed("assistant: stuck on purpose", 5, samples[5].action, "forced")

    monkeypatch.setattr(solve_mod, "plan_task", plan_task)
    monkeypatch.setattr(solve_mod, "_assistant", stuck)
    with pytest.raises(PlanningFailed) as err:
        solve_mod.solve(load_scenario(TASKS["iii"]))
    msg = str(err.value)
    assert "no sequence" in msg and "after 1 replans" in msg and "stuck on purpose" in msg


def test_a_given_up_master_plan_is_freed_though_its_failure_is_kept(monkeypatch):
    """The solver keeps each failure of the assistant (its reason, to route the master
    round it and to report it), not the frames it was raised through: what the given-up
    plan's Alg. 1 run held (its samples, its runs) is freed before the next replan."""
    import weakref

    import tamp_tether.solver as solve_mod
    from tamp_tether import memory
    from tamp_tether.cable.ams import AssistantFailed
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.scenario.loader import load_scenario

    class Bulk:  # stands for the run's data: a local of the frame the failure leaves
        pass

    held, alive = [], []

    def stuck(ams, samples, task, *args, **kwargs):
        bulk = Bulk()
        held.append(weakref.ref(bulk))
        k = next(i for i, a in enumerate(task.actions) if a.kind == "transfer")
        s = next(j for j, x in enumerate(samples) if x.action == k)
        raise AssistantFailed("assistant: stuck on purpose", s + 1, k, "forced")

    release = memory.release

    def counted():  # after each failed replan
        release()
        alive.append(sum(r() is not None for r in held))

    monkeypatch.setattr(solve_mod, "_assistant", stuck)
    monkeypatch.setattr(solve_mod, "MAX_AMS_FEEDBACK", 2)
    monkeypatch.setattr(memory, "release", counted)
    with pytest.raises(PlanningFailed, match="stuck on purpose"):
        solve_mod.solve(load_scenario(TASKS["iii"]))
    assert len(alive) == 3 and alive == [0, 0, 0]


@pytest.mark.parametrize("free", [False, True], ids=["costed", "trouble_free"])
def test_the_master_replans_round_the_assistants_failures_by_cost_never_twice_the_same(
        monkeypatch, free):
    """Each failure of the assistant makes its edge dearer (nothing is blocked), and a
    master plan the assistant already failed on is not handed to it again (with the
    trouble costing nothing, the master's plan stays the same: one assistant run, and
    each time the plan comes back its edge's trouble doubles)."""
    import tamp_tether.solver as solve_mod
    from tamp_tether.cable.ams import AssistantFailed
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.scenario.loader import load_scenario

    plans, graphs = [], []
    real_plan_task = solve_mod.plan_task

    def plan_task(graph, options=None):
        graphs.append(graph)
        return real_plan_task(graph, options)

    def stuck(ams, samples, task, *args, **kwargs):
        plans.append(task.edges)
        k = next(i for i, a in enumerate(task.actions) if a.kind == "transfer")
        s = next(j for j, x in enumerate(samples) if x.action == k)
        raise AssistantFailed("assistant: stuck on purpose", s + 1, k, "forced")

    monkeypatch.setattr(solve_mod, "plan_task", plan_task)
    monkeypatch.setattr(solve_mod, "_assistant", stuck)
    monkeypatch.setattr(solve_mod, "MAX_AMS_FEEDBACK", 4)
    if free:
        import tamp_tether.task.regrasp as regrasp_mod
        monkeypatch.setattr(regrasp_mod, "TROUBLE_COST", 0.0)
        monkeypatch.setattr(regrasp_mod, "POSE_TROUBLE_COST", 0.0)
    with pytest.raises(PlanningFailed, match="stuck on purpose"):
        solve_mod.solve(load_scenario(TASKS["iii"]))
    graph = graphs[-1]
    assert len(graphs) == 5 and len(set(plans)) == len(plans)
    assert len(plans) == 1 if free else len(plans) > 1
    if free:  # failed once, then back four times: 1 -> 2 -> 4 -> 8 -> 16
        assert sum(graph.trouble.values()) == 16
    else:
        assert sum(graph.trouble.values()) >= 5
    assert not graph.blocked_nodes
