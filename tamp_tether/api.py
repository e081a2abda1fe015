"""The Python API: load a scenario, build its world once, solve, validate, replay.

Everything here is what ``tamp-tether solve`` does, as functions and one plan
object (``docs/api.md``)::

    import tamp_tether as tt

    world = tt.build_world(tt.load_scenario("balancer/task_iii.yaml"))
    plan = tt.solve(world, seed=1)
    print(plan.status, [a["description"] for a in plan.actions])
    plan.write("task_iii.plan.json")
    tt.write_replay(plan, "task_iii.html")

A :class:`Plan` is the plan file's content (``docs/plan-format.md``) with the
scenario it was planned for; ``Plan.read`` reads a file back, checked against
the plan file's schema.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import PlanFileError, ScenarioError
from tamp_tether.export.plan_reader import parse_plan, read_plan, require_plan
from tamp_tether.export.planfile import write_json
from tamp_tether.export.planread import joint_table
from tamp_tether.scenario.loader import load_scenario as _load_scenario
from tamp_tether.scenario.schema import Scenario
from tamp_tether.validator import Report, validate_plan
from tamp_tether.world.world import World
from tamp_tether.world.world import build_world as _build_world


def load_scenario(source: str | Path | Mapping[str, Any],
                  base_dir: str | Path | None = None) -> Scenario:
    """A scenario from a YAML file, the name of a shipped one
    (``balancer/task_i.yaml``) or a mapping written in code (the file's content;
    its relative paths, ``extends`` first, are relative to ``base_dir``, default
    the current folder).

    Raises:
        ScenarioError: naming the file, the key and what was expected.
    """
    return _load_scenario(source, base_dir)


def build_world(scenario: Scenario) -> World:
    """The scenario's world (robots, collision model, tool, table), built once and
    reused by any number of :func:`solve` calls."""
    return _build_world(scenario)


@dataclass(frozen=True)
class Plan:
    """A plan: the plan file's content and the scenario it belongs to.

    Attributes:
        data: The plan file's content (``docs/plan-format.md``), as JSON reads it.
        scenario: The scenario it was planned for (None: read from a file alone;
            :func:`validate` and :func:`write_replay` then need one).
        report: The independent re-check :func:`solve` ran (None for a plan read
            from a file, or one that found no motion).
    """

    data: dict[str, Any]
    scenario: Scenario | None = None
    report: Report | None = field(default=None, compare=False)

    @property
    def status(self) -> str:
        """``success``, ``cable_collision``, ``invalid``, ``no_plan`` or ``timeout``."""
        return str(self.data["status"])

    @property
    def ok(self) -> bool:
        return self.status == "success"

    @property
    def reason(self) -> str:
        """Why it is not a success ("" for one): the planner's failure, the cable's
        verdict, or the re-check's first violation."""
        if "reason" in self.data:
            return str(self.data["reason"])
        if self.status == "cable_collision":
            return str(self.data["cable"]["summary"])
        if self.status == "invalid":
            return "; ".join(self.data.get("violations", [])[:1])
        return ""

    @property
    def method(self) -> str:
        return str(self.data["method"])

    @property
    def seed(self) -> int:
        return int(self.data["seed"])

    @property
    def actions(self) -> list[dict[str, Any]]:
        """The actions in order (kind, description, arms, segments with waypoints and
        times); empty when no plan was found."""
        return list(self.data.get("actions") or [])

    @property
    def samples(self) -> list[dict[str, Any]]:
        """The master's samples (time, tool pose, cable polyline)."""
        return list(self.data.get("samples") or [])

    @property
    def metrics(self) -> dict[str, Any]:
        """Durations, waits by cause, handovers, holds, clearance, replans."""
        return dict(self.data.get("metrics") or {})

    @property
    def trajectories(self) -> dict[str, Any]:
        """Per robot, ``joint_names`` and ``points`` (``time_from_start``, positions,
        velocities, accelerations), as ROS's JointTrajectory has them."""
        return dict(self.data.get("trajectories") or {})

    def joint_table(self) -> tuple[NDArray[np.float64], list[str], NDArray[np.float64]]:
        """(t, joint names ``<robot>/<joint>``, positions [len(t) x joints]) of every
        robot on one clock.

        Raises:
            PlanFileError: a plan without timed trajectories.
        """
        names = list(self.data.get("joint_names") or [])
        try:
            t, q, _, _ = joint_table(self.data, names)
        except ScenarioError as exc:  # no trajectories, unknown joints
            raise PlanFileError("plan", "trajectories", "timed trajectories",
                                str(exc)) from None
        return t, names, q

    def to_json(self) -> str:
        """The plan file's text (compact JSON, as :meth:`write` writes it)."""
        return json.dumps(self.data, separators=(",", ":"), allow_nan=False)

    def write(self, path: str | Path) -> Path:
        """Write the plan file atomically (a temporary file, then a rename)."""
        return write_json(self.data, path)

    @classmethod
    def read(cls, path: str | Path, scenario: Scenario | None = None) -> Plan:
        """The plan in the file ``path``, checked against the plan file's schema.

        Raises:
            PlanFileError: not a readable, well-formed plan file (names the first bad key),
                or one made for another scenario than ``scenario``.
        """
        data = read_plan(path)
        if scenario is not None:
            _belongs(data, scenario)
        return cls(data, scenario)


def solve(world: World | Scenario, method: str | None = None, seed: int | None = None,
          time_limit: float | None = None, jobs: int = 1) -> Plan:
    """Plan the world's scenario, time it and re-check it: what ``tamp-tether solve``
    does, without writing a file. Same world (or scenario), method and seed: the same
    plan (``Plan.data`` differs only in its ``run`` object: times, host, date).

    Args:
        world: A world from :func:`build_world` (reused), or a scenario (its world is
            built for this call).
        method: ``tms+ams`` (default: the scenario's ``planner.method``), ``tms``,
            ``cms`` or ``csh``.
        seed: Default: the scenario's ``planner.seed``.
        time_limit: The wall-clock safety cap [s] (default: ``planner.time_limit``);
            when it ends the run, the plan's status is ``timeout``.
        jobs: Processes that share Alg. 1's slider grasps and the validator's checks
            (each in a child forked from this process); the plan is the same for any
            number.

    Returns:
        The plan; a failure to plan is a plan with status ``no_plan`` and its reason.

    Raises:
        ScenarioError, GadgetError: bad input.
    """
    from tamp_tether.job import run_job
    from tamp_tether.solver import SolveOptions

    w = world if isinstance(world, World) else None
    scenario = world.scenario if isinstance(world, World) else world
    job = run_job(scenario, None, SolveOptions(method=method, seed=seed, jobs=jobs), time_limit,
                  w)
    return Plan(job.data, scenario, job.report)


def validate(world: World | Scenario, plan: Plan | Mapping[str, Any],
             clearance: bool = False, certify: bool = False, jobs: int = 1) -> Report:
    """The independent re-check of a plan against a scenario: joint limits, grasps,
    collisions of robots, tool and cable at every 10 ms, the cable's constraints and
    the gadget's state. The re-check builds its own collision world from the scenario.

    ``plan``: a :class:`Plan`, or a plan file's content as a mapping (checked against
    the plan file's schema first). ``clearance``: also measure the smallest distance
    per class of pairs (``Report.clearances``; about doubles the time). ``certify``:
    bound the smallest distance per class over every instant between the samples
    (``Report.certified``, :mod:`tamp_tether.certify`; about twice the time).
    ``jobs``: processes that share the checks (children forked from this process, each
    with a run of consecutive instants; one with ``certify``); the report is the same
    for any number.

    Raises:
        PlanFileError: a plan that breaks the plan file's schema, or one made for
            another scenario (or another content of this one).
        NoPlanInFile: a plan without a motion (``no_plan``, ``timeout``).
    """
    scenario = world.scenario if isinstance(world, World) else world
    if isinstance(plan, Plan):
        data = plan.data
    else:
        try:  # NaN passes here: the reader's own check names its key
            text = json.dumps(dict(plan))
        except (TypeError, ValueError) as exc:
            raise PlanFileError("plan", "(top level)", "a plan file's content (JSON values)",
                                str(exc)) from None
        data = parse_plan(text)
    _belongs(data, scenario)
    return validate_plan(scenario, require_plan(data), "plan", clearance, certify, jobs)


def _belongs(data: dict[str, Any], scenario: Scenario) -> None:
    """Refuse a plan made for another scenario, or another content of this one (as
    the CLI does).

    Raises:
        PlanFileError: naming ``scenario.content_hash``.
    """
    recorded = (data.get("scenario") or {}).get("content_hash")
    if recorded != scenario.content_hash:
        raise PlanFileError("plan", "scenario.content_hash",
                            f"{scenario.content_hash[:16]}… (the content of {scenario.source})",
                            f"{str(recorded)[:16]}… (a plan for "
                            f"{(data.get('scenario') or {}).get('name')!r})")


def write_replay(plan: Plan, path: str | Path, scenario: Scenario | None = None,
                 fps: float = 10.0) -> Path:
    """Write the plan's replay page (one self-contained HTML file) atomically.

    ``scenario``: needed when the plan was read from a file without one.

    Raises:
        ValueError: no scenario is known for the plan.
        PlanFileError: a plan made for another scenario.
        NoPlanInFile: a plan without a motion (``no_plan``, ``timeout``).
    """
    from tamp_tether.viewer.replay import write_replay as _write_replay

    sc = scenario or plan.scenario
    if sc is None:
        raise ValueError("write_replay: the plan was read without its scenario; pass one")
    _belongs(plan.data, sc)
    return _write_replay(sc, require_plan(plan.data), path, fps)
