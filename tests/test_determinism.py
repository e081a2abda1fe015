"""Same scenario, method and seed: the same plan, whatever ran before in the process
and whatever the load of the machine (only the plan file's ``run`` object differs)."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import TASKS
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.motion.rrt import MotionOptions, plan_free_move, query_seed
from tamp_tether.timing.schedule import time_plan
from tamp_tether.world.collision import Scene

# a free move of the master's right arm whose straight line collides: RRT-Connect runs
ARM = "master.rarm"
QA = np.array([-0.654, -1.882, -0.7, 0.341, -0.681, 2.14])
QB = np.array([0.588, 0.464, -1.772, 1.573, 1.091, 2.728])
OTHER = np.array([-0.2, -1.0, -1.5, 0.0, 0.5, 0.0])


def _query(world, goal, seed=0):
    q = world.home
    q[world.kin.arms[ARM].q_index] = QA
    return plan_free_move(world, q, ARM, goal, Scene(), MotionOptions(seed=seed))


def test_a_free_move_does_not_depend_on_the_queries_before_it(world, caplog):
    with caplog.at_level(logging.DEBUG, logger="tamp_tether.motion.rrt"):
        first = _query(world, QB)
    assert any("RRT-Connect" in r.message for r in caplog.records), "the search must run"
    _query(world, OTHER)  # other OMPL generators are made and used in between
    _query(world, QB, seed=7)
    again = _query(world, QB)
    assert first.shape == again.shape and np.array_equal(first, again)


def test_the_query_seed_depends_on_the_seed_and_the_query():
    s = query_seed(0, ARM, QA, QB)
    assert s == query_seed(0, ARM, QA.copy(), QB.copy())
    assert len({s, query_seed(1, ARM, QA, QB), query_seed(0, "master.larm", QA, QB),
                query_seed(0, ARM, QA, OTHER)}) == 4
    assert all(0 < query_seed(k, ARM, QA, QB) < 2**31 for k in range(50))


def _without_run(plan: dict) -> str:
    plan = dict(plan)
    plan.pop("run", None)
    return json.dumps(plan, separators=(",", ":"))


@pytest.mark.slow
@pytest.mark.tasks("v")
def test_task_v_gives_the_same_bytes_in_a_busy_fresh_process(solutions, tmp_path):
    """The session's in-process plan of task v (solved after two other scenarios in the
    suite's background worker) against `tamp-tether solve` in a new process on a
    loaded machine: every core but the solve's kept busy by a spinning process (and
    the suite's own work)."""
    sol = solutions["v"]
    here = json.loads(json.dumps(plan_to_dict(sol, time_plan(sol))))
    n_busy = max(1, (os.cpu_count() or 2) - 1)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(n_busy)]
    out = tmp_path / "v.plan.json"
    try:
        done = subprocess.run([sys.executable, "-m", "tamp_tether.cli", "solve",
                               str(TASKS["v"]), "--out", str(out)],
                              capture_output=True, text=True, timeout=900)
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert done.returncode == 0, done.stderr
    there = json.loads(out.read_text())
    assert there["status"] == here["status"] == "success"
    assert "planning_time" in there["run"] and "metrics" in there
    assert _without_run(there) == _without_run(here)
