"""Work shared among processes (``solve --jobs``): the same results for any number."""

import logging
import os
import time

import numpy as np
import pytest

from tamp_tether import forks
from tamp_tether.cable.ams import AMSPlanner, AssistantBudgetSpent
from tamp_tether.cable.checks import CableChecks, Check
from tamp_tether.cable.slider import AMSOptions
from tamp_tether.errors import PlanningFailed, PlanningTimeout
from tamp_tether.gadgets import load_gadget
from tamp_tether.task.trajectory import Sample


def _slow_square(x):
    time.sleep(0.05 * (4 - x))  # the later items finish first
    return x * x, os.getpid()


def test_results_come_in_order_from_children_of_this_process():
    out = list(forks.in_order(_slow_square, range(5), 3))
    assert [r for r, _ in out] == [0, 1, 4, 9, 16]
    pids = {p for _, p in out}
    assert os.getpid() not in pids and len(pids) == 5
    here = list(forks.in_order(_slow_square, range(3), 1))
    assert [r for r, _ in here] == [0, 1, 4] and {p for _, p in here} == {os.getpid()}


def _fails(x):
    if x == 1:
        raise PlanningFailed("no IK at sample 7")
    if x == 2:
        raise PlanningTimeout(3.0, "Alg. 1 at master sample 9")
    if x == 3:
        raise KeyError("a bug")
    return x


@pytest.mark.parametrize(("item", "kind", "text"), [
    (1, PlanningFailed, "no IK at sample 7"),
    (2, PlanningTimeout, "time limit of 3 s reached in Alg. 1 at master sample 9"),
    (3, forks.ChildFailed, "KeyError: 'a bug'"),
])
def test_a_child_s_failure_is_raised_here(item, kind, text):
    results = forks.in_order(_fails, [0, item], 2)
    assert next(results) == 0
    with pytest.raises(kind) as err:
        next(results)
    assert text in str(err.value)
    if kind is forks.ChildFailed:
        assert "Traceback" in str(err.value)  # the child's, for the bug report


def _mark_later(path):
    time.sleep(0.3)
    with open(path, "w") as f:
        f.write("ran to the end")
    return path


def test_a_reader_that_stops_kills_the_children_still_running(tmp_path):
    paths = [tmp_path / f"{k}" for k in range(3)]
    results = forks.in_order(lambda p: p if p == paths[0] else _mark_later(p), paths, 3)
    assert next(results) == paths[0]
    results.close()
    time.sleep(0.5)
    assert not paths[1].exists() and not paths[2].exists()


def _logs(x):
    with forks.captured_logs(lambda: x) as records:
        logging.getLogger("tamp_tether.test").warning("item %d", x)
    return records


def test_a_child_s_log_records_are_written_where_they_are_replayed(caplog):
    caplog.set_level(logging.INFO)
    kept = list(forks.in_order(_logs, [1, 2, 3], 2))
    assert not [r for r in caplog.records if r.name == "tamp_tether.test"]
    for records in kept:
        forks.replay(records, upto=2)
    assert [r.getMessage() for r in caplog.records if r.name == "tamp_tether.test"] == [
        "item 1", "item 2"]


class _StuckGrasps(CableChecks):
    """Slider grasps stuck from a sample on: the first two in Alg. 1's order at
    samples 3 and 5, so a plan needs the third."""

    stuck: dict[int, int] | None = None

    def check(self, s_pt, sample, g, q_warm, q_arm=None, **kw):
        if sample.index >= (self.stuck or {}).get(g.index, 10**9):
            return Check(False, "forced")
        return super().check(s_pt, sample, g, q_warm, q_arm=q_arm, **kw)


def _alg1(world, scenario, jobs, max_samples=40_000):
    gadget = load_gadget(scenario.gadget.type, dict(scenario.gadget.params), scenario.source)
    ams = AMSPlanner(_StuckGrasps(world, gadget, np.random.default_rng(3),
                                  AMSOptions(max_samples=max_samples)), jobs)
    T = scenario.tool_pose("start")
    samples = [Sample(k, 0, 0, world.home, T, frozenset(), "free") for k in range(8)]
    order = ams.grasp_order(samples)
    ams.checks.stuck = {order[0].index: 3, order[1].index: 5}
    return ams, samples


@pytest.mark.slow
def test_alg1_plans_the_same_with_one_or_two_jobs(world, scenario):
    """The third slider grasp plans; with two jobs the first two run in children (the
    third in one too) and what is kept is what one job keeps: the plan, the samples
    counted, each grasp's memo, the random streams (the first pose's IK restarts)."""
    runs = []
    for jobs in (1, 2):
        ams, samples = _alg1(world, scenario, jobs)
        plan = ams.plan(samples, world.home)
        runs.append((ams, plan))
    (a1, p1), (a2, p2) = runs
    assert p1.grasp.index == p2.grasp.index and p1.grasps_tried == p2.grasps_tried == 3
    assert len(p1.steps) == len(p2.steps) == 8
    for s1, s2 in zip(p1.steps, p2.steps, strict=True):
        assert np.array_equal(s1.q_arm, s2.q_arm) and np.array_equal(s1.slider, s2.slider)
    assert a1.evaluated == a2.evaluated == 4 + 6 + 8  # a run counts the sample it is stuck at
    assert {g: m.failed_at for g, m in a1.memo.items()} == \
        {g: m.failed_at for g, m in a2.memo.items()}
    assert sorted(m.failed_at for m in a1.memo.values() if m.failed_at is not None) == [3, 5]
    # the checks' own stream is left as it was: the later stages draw the same numbers
    assert a1.checks.rng.random() == a2.checks.rng.random()


@pytest.mark.slow
def test_the_work_budget_stops_alg1_at_the_same_sample_with_two_jobs(world, scenario):
    """A budget of 7 is spent in the second grasp's run (4 samples in the first, the
    fourth its dead end): with two jobs that run went on in its child, and the stop
    is put where one job puts it."""
    messages = []
    for jobs in (1, 2):
        ams, samples = _alg1(world, scenario, jobs, max_samples=7)
        with pytest.raises(AssistantBudgetSpent) as err:
            ams.plan(samples, world.home)
        assert ams.evaluated == 7
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert "at master sample 3 (action 0)" in messages[0]
