"""The plan file (JSON, ``tamp-tether-plan/1``; ``docs/plan-format.md`` and
``tamp-tether schema --plan``): actions with their times and joint waypoints,
one timed trajectory per robot, the tool pose and the cable per sample, the
gadget's events, metrics.

Written to a temporary file in the target folder and renamed, so a reader never
sees half a plan.
"""

from __future__ import annotations

import functools
import json
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from tamp_tether import __version__
from tamp_tether.cable.slider import chain
from tamp_tether.export.atomic import write_atomically
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.solver import Solution, assistant_samples
from tamp_tether.timing.schedule import TimedPlan

FORMAT = "tamp-tether-plan/1"
#: Distributions whose versions a plan records.
PACKAGES = ("tamp-tether", "tamp-tether-balancer", "pin", "coal", "placo", "ompl", "toppra",
            "ruckig", "numpy")


def package_versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _r(x: float) -> float:
    return round(float(x), 6)


def _finite(x: float) -> float | None:
    """``x``, or None (JSON null) for an infinite one (no sample to measure)."""
    return float(x) if np.isfinite(x) else None


def trajectories(timed: TimedPlan, kin) -> dict[str, Any]:
    """One trajectory per robot, shaped like ROS ``trajectory_msgs/JointTrajectory``:
    joint names as the robot's controller knows them (no ``<robot>/`` prefix),
    points with ``time_from_start`` [s], positions [rad], velocities [rad/s] and
    accelerations [rad/s^2]."""
    out = {}
    for robot in dict.fromkeys(name.split("/")[0] for name in timed.joint_names):
        idx = [i for i, n in enumerate(timed.joint_names) if n.startswith(robot + "/")]
        out[robot] = {
            "joint_names": [timed.joint_names[i].split("/", 1)[1] for i in idx],
            "points": [{
                "time_from_start": _r(t),
                "positions": [_r(v) for v in timed.q[k, idx]],
                "velocities": [_r(v) for v in timed.qd[k, idx]],
                "accelerations": [_r(v) for v in timed.qdd[k, idx]],
            } for k, t in enumerate(timed.t)],
        }
    return out


def _samples(sol: Solution, timed: TimedPlan | None) -> list[dict[str, Any]]:
    """Per master sample: time, tool pose, who holds it, the slider, the cable polyline;
    where the slider moves while the master waits there (a transition), first the
    master's arrival (the slider where it was) and each step of the slider's move,
    each at its own time, then the sample itself once the slider is there."""
    w = sol.world
    gadget = scenario_gadget(sol.scenario)
    by_sample = sol.assistant.by_sample() if sol.assistant is not None else {}
    step_index = ({id(st): j for j, st in enumerate(sol.assistant.steps)}
                  if sol.assistant is not None else {})

    def at(times: str, k: int) -> float | None:  # a time of ``timed`` (TimedPlan.<times>)
        return None if timed is None else _r(getattr(timed, times)[k])

    out = []
    for s in assistant_samples(w, sol.task):
        entry = functools.partial(_sample_entry, s, np.round(s.T_world_tool, 6).tolist())
        steps = by_sample.get(s.index)
        if not steps:  # master alone: the straight cable to the source
            hands = w.kin.tcp_poses(s.q, w.arms_of("assistant"))
            cable = np.array([w.attach_frame(s.q, s.T_world_tool)[:3, 3],
                              gadget.source(hands)])
            out.append(entry(at("sample_times", s.index), False, None, cable))
            continue
        trans = [st for st in steps if st.transition]
        states = []  # (time, slider point, cable, transition)
        if trans and trans[0].cable_before is not None:
            first = step_index[id(trans[0])]  # the slider where it was: the step before
            kept = sol.assistant.steps[first - 1].slider if first else trans[0].slider
            states.append((at("arrival_times", s.index),
                           kept, trans[0].cable_before, True))
        for st in trans:
            states.append((at("step_times", step_index[id(st)]),
                           st.slider, st.cable, True))
        own = steps[-1]
        states.append((at("sample_times", s.index), own.slider,
                       own.cable, False))
        out.extend(entry(t, moving, slider, cable) for t, slider, cable, moving in states)
    return out


def _sample_entry(s, pose: list, t: float | None, moving: bool, slider, cable
                  ) -> dict[str, Any]:
    """One record of the plan's ``samples`` (``slider`` None: no slider, no key)."""
    return {"index": s.index, "action": s.action, "time": t, "T_world_tool": pose,
            "holders": sorted(s.holders), "transition": moving,
            **({} if slider is None else {"slider": np.round(slider, 6).tolist()}),
            "cable": np.round(cable, 6).tolist()}


def _events(sol: Solution, timed: TimedPlan | None) -> list[dict[str, Any]]:
    """The gadget's events: the tension holds (grab and let go of the cable), then
    its motor's commands (wind / unwind) in time order."""
    out = []
    index = {id(a): i for i, a in enumerate(sol.actions)}
    for h in sol.holds:
        for kind, act in (("cable_hold", h.hold), ("cable_release", h.release)):
            if act is None:
                continue
            i = index[id(act)]
            t = None if timed is None else _r(timed.action_times[i][1 if kind == "cable_hold"
                                                                   else 0])
            out.append({"kind": kind, "action": i, "time": t, "arm": act.arm,
                        "point": np.round(h.point, 6).tolist()})
    out.sort(key=lambda e: e["action"])
    for k, c in enumerate(sol.commands):  # the motor's commands, the robots waiting
        t0 = timed.command_times[k][0] if timed is not None else None
        out.append({"kind": c.command.kind, "time": None if t0 is None else _r(t0),
                    "duration": _r(c.command.duration), "length": _r(c.command.length),
                    "speed": c.command.speed, "master_sample": c.sample, "state": c.state,
                    "cable_length": _r(c.length), "early": c.early})
    for r in timed.motor if timed is not None else ():  # the motor running with the moves
        out.append({"kind": r.kind, "time": _r(r.start), "duration": _r(r.duration),
                    "length": _r(r.length), "speed": _r(r.speed), "master_sample": r.sample,
                    "state": r.state, "cable_length": _r(r.cable_length)})
    return out


def plan_to_dict(sol: Solution, timed: TimedPlan | None = None) -> dict[str, Any]:
    kin = sol.world.kin
    actions = []
    for i, a in enumerate(sol.actions):
        fields = {k: v for k, v in vars(a).items() if k != "segments"}
        times = {} if timed is None else {"start_time": _r(timed.action_times[i][0]),
                                          "end_time": _r(timed.action_times[i][1])}
        actions.append({
            "index": i,
            "kind": a.kind,
            "description": a.describe(),
            **fields,
            **times,
            "segments": [{
                **({} if timed is None else {"start_time": _r(timed.segment_times[i][j][0]),
                                             "end_time": _r(timed.segment_times[i][j][1])}),
                "kind": s.kind,
                "arm": s.arm,
                "joints": list(kin.arms[s.arm].joints),
                "holding": sorted(s.holding),
                "waypoints": [[round(float(v), 6) for v in row] for row in s.path],
            } for j, s in enumerate(a.segments)],
        })
    v = sol.cable
    return {
        "format": FORMAT,
        "tamp_tether_version": __version__,
        "package_versions": package_versions(),
        "scenario": {"name": sol.scenario.name, "file": str(Path(sol.scenario.source).resolve()),
                     "content_hash": sol.scenario.content_hash},
        "method": sol.method,
        "seed": sol.seed,
        "status": sol.status,
        "joint_names": list(kin.joint_names),
        "q_start": [round(float(x), 6) for x in sol.task.q_start],
        "goal_first_action": list(sol.task.goal_starts),
        "grasps": [{"index": g.index, "T_tool_tcp": g.T_tool_tcp.round(9).tolist()}
                   for g in sol.task.grasps],
        "actions": actions,
        "cable": {
            "status": v.status,
            "summary": v.summary(),
            "min_clearance": _finite(v.min_clearance),
            "samples": v.samples,
            "hits": [{"sample": h.sample, "action": h.action, "bodies": list(h.bodies)}
                     for h in v.hits],
            "releases_under_tension": list(v.releases_under_tension),
            "uncommanded_gadget_commands": v.uncommanded,
        },
        "assistant": None if sol.assistant is None else {
            "slider_arm": sol.assistant.grasp.arm,
            "slider_grasp": sol.assistant.grasp.index,
            "T_slider_tcp": sol.assistant.grasp.T_slider_tcp.round(9).tolist(),
            "free_arm": sol.assistant.free_arm,
            "slider_holds_cable": sol.slider_holds_cable,
            "joints": list(chain(kin, sol.assistant.grasp).joints),
            "samples": [{
                "master_sample": s.sample,
                "transition": s.transition,
                "q": [round(float(v), 6) for v in s.q_arm],
                "slider": [round(float(v), 6) for v in s.slider],
                "cable": np.round(s.cable, 6).tolist(),
                "candidate": s.candidate,
                "clearance": round(s.clearance, 6),
            } for s in sol.assistant.steps],
            "holds": [{"first_action": h.window.first, "last_action": h.window.last,
                       "point": np.round(h.point, 6).tolist()} for h in sol.holds],
            "reused": sol.assistant.reused,
            "slider_grasps_tried": sol.assistant.grasps_tried,
        },
        "trajectories": None if timed is None else trajectories(timed, kin),
        "samples": _samples(sol, timed),
        "gadget": {"type": sol.scenario.gadget.type,
                   "params": {k: v for k, v in sol.scenario.gadget.params.items()},
                   "initial_state": sol.gadget_state,
                   "events": _events(sol, timed)},
        "metrics": {
            "execution_duration": None if timed is None else _r(timed.duration),
            "master_only_duration": None if timed is None else _r(timed.master_only),
            "waits": None if timed is None or timed.waits is None else {
                k: _r(v) for k, v in timed.waits.items()},
            "master_waits": None if timed is None else [
                {"cause": w.cause, "start_time": _r(w.start), "duration": _r(w.end - w.start),
                 "sample": w.sample, "why": w.why} for w in timed.stops],
            "handovers": sol.n_handovers,
            "holds": sol.n_holds,
            "min_cable_clearance": _finite(v.min_clearance),
            "master_replans_for_the_assistant": sol.feedback,
            "regrasps": sol.n_regrasps,
            "nodes_evaluated": sol.task.nodes_evaluated,
            "assistant_samples_evaluated": sol.assistant_samples,
            "motion_repairs": sol.task.repairs,
            "clearance_margins": _margins(sol.world.collision,
                                          sol.scenario.planner.clearance.cable
                                          if sol.assistant is not None else 0.0),
        },
    }


def _margins(coll, cable: float) -> dict:
    """The clearance margins the planner kept [m] by pair class (0: none, the plan
    says so; ``cable``: the slider's poses', 0 for a plan without a slider), and the
    pairs whose margin the robots' home capped."""
    return {**{c: _r(coll.margins.get(c, 0.0)) for c in coll.MARGIN_CLASSES},
            "cable": _r(cable),
            "capped_at_home": [[a, b, _r(m)] for a, b, m in coll.home_capped]}


def no_plan_dict(scenario, method: str, seed: int, reason: str, status: str = "no_plan"
                 ) -> dict[str, Any]:
    """The file of a run that found no plan (``no_plan``) or was stopped by its
    wall-clock cap (``timeout``): what was asked, and why it failed."""
    return {
        "format": FORMAT,
        "tamp_tether_version": __version__,
        "package_versions": package_versions(),
        "scenario": {"name": scenario.name, "file": str(Path(scenario.source).resolve()),
                     "content_hash": scenario.content_hash},
        "method": method,
        "seed": seed,
        "status": status,
        "reason": reason,
    }


def write_plan(sol: Solution, path: str | Path, timed: TimedPlan | None = None) -> Path:
    """Write the plan file atomically (compact JSON); returns its path."""
    return write_json(plan_to_dict(sol, timed), path)


def write_json(data: dict[str, Any], path: str | Path) -> Path:
    """Write ``data`` to ``path`` atomically (compact JSON); returns the path."""

    def dump(tmp: str) -> None:
        # json.dumps, not json.dump: only the one-shot call takes the C encoder
        # (json.dump streams through the pure-Python one, ~10x slower on a plan)
        text = json.dumps(data, separators=(",", ":"), allow_nan=False)
        with open(tmp, "w") as f:
            f.write(text)

    return write_atomically(path, dump)
