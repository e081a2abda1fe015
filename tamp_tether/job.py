"""One planning job, as ``tamp-tether solve`` and every benchmark run do it:
solve → time → plan file content → validate that content → write it once.

The plan file's ``status`` is the job's verdict:

- ``success``: planned, the cable clear, and the independent re-check passes;
- ``cable_collision`` (the paper's Δ): a plan whose cable touches something or
  that lets go of the tool under tension (the master-only baselines' verdict);
- ``invalid``: the planner claimed success and the re-check rejects the plan (the
  file carries the first violations);
- ``no_plan``: the planner found none (the file carries the reason);
- ``timeout``: the run's wall-clock safety cap ended it (the file carries the
  best diagnosis so far).

Everything in the file but its ``run`` object (planning times, wall time, host,
date) depends only on the scenario, the method and the seed.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from tamp_tether import deadline, memory
from tamp_tether.errors import PlanningFailed, PlanningTimeout
from tamp_tether.export.planfile import no_plan_dict, plan_to_dict, write_json
from tamp_tether.scenario.schema import Scenario
from tamp_tether.solver import Solution, SolveOptions, solve
from tamp_tether.timing.schedule import TimedPlan, time_plan
from tamp_tether.validator import Report, validate_plan
from tamp_tether.world.world import World

#: Violation lines an ``invalid`` plan file carries.
VIOLATION_LINES = 20


#: The stages of a job, in order (``JobResult.phases``).
STAGES = ("solve", "timing", "validate", "write")


@dataclass(frozen=True)
class JobResult:
    """Attributes:
    status: The plan file's status (see the module's docstring).
    path: The plan file written (None: none was asked for).
    reason: Why it is not a success ("" for one).
    planning_time: Sum of the planning phases [s] (0 when no plan was found).
    wall_time: The whole job [s].
    solution, timed, report: The stages' results (None where the job stopped
        before them).
    phases: Wall time [s] of each stage the job went through, in order (``STAGES``;
        a stage that failed counts until it failed, then ``write``).
    data: The plan file's content.
    """

    status: str
    path: Path | None
    reason: str
    planning_time: float
    wall_time: float
    solution: Solution | None = None
    timed: TimedPlan | None = None
    report: Report | None = None
    phases: dict[str, float] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "success"


def run_info(timings: dict[str, float], wall_time: float) -> dict[str, Any]:
    """The plan file's ``run`` object: what the clock and the machine say."""
    return {
        "planning_time": {k: round(t, 4) for k, t in timings.items()},
        "planning_time_total": round(sum(timings.values()), 4),
        "wall_time": round(wall_time, 4),
        "host": platform.node(),
        "python": platform.python_version(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def run_job(scenario: Scenario, out_path: str | Path | None, options: SolveOptions | None = None,
            time_limit: float | None = None, world: World | None = None,
            stage: Callable[[str], None] | None = None) -> JobResult:
    """Plan ``scenario`` and write its plan file (atomically, whatever the outcome).

    Args:
        out_path: The plan file (None: nothing is written; ``JobResult.data`` holds
            the content).
        options: Method, seed and planner options.
        time_limit: The wall-clock safety cap [s] of the whole job (None: the
            scenario's ``planner.time_limit``).
        world: The scenario's world, built once and reused (None: built here).
        stage: Told the name of each stage (``STAGES``) as it starts (a progress display).

    Raises:
        ScenarioError, GadgetError, ...: bad input (nothing is written).
    """
    opt = options or SolveOptions()
    method = opt.method or scenario.planner.method
    seed = scenario.planner.seed if opt.seed is None else opt.seed
    limit = scenario.planner.time_limit if time_limit is None else time_limit
    t0 = time.perf_counter()
    sol = timed = None
    phases: dict[str, float] = {}
    last = t0

    def lap(name: str) -> None:
        nonlocal last
        now = time.perf_counter()
        phases[name], last = now - last, now
        following = STAGES.index(name) + 1
        if stage is not None and following < len(STAGES):
            stage(STAGES[following])

    if stage is not None:
        stage(STAGES[0])

    try:
        with deadline.time_cap(limit):
            sol = solve(scenario, opt, world)
            lap("solve")
            if world is None:  # the job's own world: its planner's query data is done with
                sol.world.collision.drop_query_data()
            memory.release()  # the stages after planning reuse what planning freed
            timed = time_plan(sol)
            lap("timing")
            # the re-check reads what a reader of the file will read
            text = json.dumps(plan_to_dict(sol, timed), separators=(",", ":"), allow_nan=False)
            data = json.loads(text)
            del text  # (11 MB on a 9-goal plan) not held through the re-check
            report = validate_plan(scenario, data, str(out_path or "plan"), jobs=opt.jobs)
            lap("validate")
    except PlanningFailed as exc:
        status = "timeout" if isinstance(exc, PlanningTimeout) else "no_plan"
        lap(next(s for s in STAGES if s not in phases))  # the stage that failed
        wall = time.perf_counter() - t0
        timings = sol.timings if sol is not None else {"total": wall}
        data = {**no_plan_dict(scenario, method, seed, str(exc), status),
                "run": run_info(timings, wall)}
        path = _write(data, out_path, lap)
        return JobResult(status, path, str(exc), sum(timings.values()) if sol else 0.0,
                         wall, sol, timed, phases=phases, data=data)
    status, reason = sol.status, ""
    if status != "success":
        reason = sol.cable.summary()
    elif not report.ok:
        status = "invalid"
        lines = report.summary(limit=VIOLATION_LINES)
        reason = f"the re-check finds {len(report.violations)} violations; first: {lines[0]}"
        data["violations"] = lines
    data["status"] = status
    data["run"] = run_info(sol.timings, time.perf_counter() - t0)
    path = _write(data, out_path, lap)
    return JobResult(status, path, reason, sum(sol.timings.values()),
                     time.perf_counter() - t0, sol, timed, report, phases, data)


def _write(data: dict[str, Any], out_path: str | Path | None, lap) -> Path | None:
    if out_path is None:
        return None
    path = write_json(data, out_path)
    lap("write")
    return path
