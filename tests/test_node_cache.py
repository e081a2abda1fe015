"""The regrasp graph's node verdicts on disk: a warm solve makes the cold plan, byte for
byte, without evaluating a node; the key follows the world, not the task."""

from __future__ import annotations

import json

from conftest import ROOT, WORKCELL
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.scenario.loader import load_scenario
from tamp_tether.solver import SolveOptions, solve
from tamp_tether.task.node_cache import world_digest
from tamp_tether.task.regrasp import RegraspGraph
from tamp_tether.timing.schedule import time_plan
from tamp_tether.world.world import build_world

TASK = ROOT / "scenarios" / "balancer" / "task_iii.yaml"


def _plan(evaluated: list[int]) -> str:
    """The tms plan of task iii (its file without ``run``), counting in ``evaluated``
    the nodes the graph evaluated rather than read."""
    sol = solve(load_scenario(TASK), SolveOptions(method="tms"))
    plan = plan_to_dict(sol, time_plan(sol))
    plan.pop("run", None)
    return json.dumps(plan)


def _counting(monkeypatch) -> list[int]:
    calls = [0]
    evaluate = RegraspGraph._evaluate

    def counted(self, node):
        calls[0] += 1
        return evaluate(self, node)

    monkeypatch.setattr(RegraspGraph, "_evaluate", counted)
    return calls


def test_a_warm_solve_makes_the_cold_plan_without_evaluating_a_node(tmp_path, monkeypatch):
    calls = _counting(monkeypatch)
    monkeypatch.setenv("TAMP_TETHER_CACHE", "off")
    uncached = _plan(calls)
    assert calls[0] > 50 and not tmp_path.joinpath("nodes").exists()
    monkeypatch.setenv("TAMP_TETHER_CACHE", str(tmp_path))
    calls[0] = 0
    cold = _plan(calls)
    assert calls[0] > 50
    files = list(tmp_path.joinpath("nodes").glob("*.json"))
    assert len(files) == 1
    calls[0] = 0
    warm = _plan(calls)
    assert calls[0] == 0
    assert warm == cold == uncached
    # a file that is not the cache's is ignored: the nodes are evaluated again
    files[0].write_text('{"format": "tamp-tether-nodes/1", "entries": [1, 2]')
    assert _plan(calls) == cold and calls[0] > 50


def test_the_cache_key_follows_the_world_not_the_task(tmp_path):
    def digest(text: str | None = None, path=WORKCELL) -> str:
        if text is not None:
            path = tmp_path / f"s{len(list(tmp_path.iterdir()))}.yaml"
            path.write_text(f"extends: {WORKCELL}\n{text}")
        return world_digest(build_world(load_scenario(path)))

    base = digest()
    assert digest(path=ROOT / "scenarios" / "balancer" / "task_ii.yaml") == base  # goals only
    box = ("workcell:\n  obstacles:\n    - {name: box0, shape: box, size: [0.04, 0.04, 0.04],"
           " pose: {xyz: [0.8, 0.1, 0.94]}}\n")
    others = {digest(box),
              digest("planner:\n  clearance: {robot_environment: 0.004}\n"),
              digest("tool:\n  shapes:\n    - {name: body, shape: box, size: [0.2, 0.05, 0.04]}\n"),
              digest("robots:\n  assistant:\n    base: {xyz: [1.05, 0.0, 0.97], "
                     "rpy: [0, 0, 180 deg]}\n")}
    assert base not in others and len(others) == 4
