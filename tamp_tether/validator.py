"""Re-check a plan file with the world model only (``tamp-tether validate``).

Nothing of the planner is used: the validator reads the scenario (to build the
world and the gadget) and the plan file, re-samples the timed trajectories in
steps of at most 10 ms, and from the robots' joints alone works out where the
tool is (the hand that the plan says holds it, with its grasp; where it was
left while it rests), where the slider is (the slider hand's TCP), and where
the cable runs (tool attach point → slider → gadget source). It reports:

- joint position, velocity and acceleration limits (1 % allowance on the
  latter two; velocities also from the positions' finite differences);
- collisions of the robots with each other and with the table and obstacles,
  of the tool, of the slider and of both cable segments with everything;
- the cable constraints: bend at the tool and at the slider within the limit,
  tool-slider distance at most omega + tolerance, the slider upright in its hand;
- grasp continuity: the tool only moves with a hand that holds it, a hand that
  takes it takes it where it is (no jump between hands or off the table; in a
  handover that is where the giving hand held it one step before, so both hold
  it at that instant), and it is never let go anywhere but on the table;
- the tension invariant of a gadget with the ``tension_hold`` policy: the tool
  is never let go without a cable hold, and the holding hand is on the slider →
  source segment;
- the gadget's own constraints (``check_shape``) on every cable, and for a
  gadget with state (a pulley's cable paid out) its ``check_state``: the state
  replayed from the plan's motor commands (wind / unwind, linear while they run)
  against the cable at every step (e.g. paid out ≈ geometric length).

With ``clearance`` it also measures, at the same steps, the smallest distance per
class of checked pairs (robot–robot, a robot's own links, robot–environment, the
tool or slider, the cable; :data:`tamp_tether.world.collision.CLEARANCE_CLASSES`)
with the pair and the time, exactly for the pairs closer than
:data:`CLEARANCE_WITHIN` (the others are only known to be further). The cable's
clearance leaves out its first ``MARGIN_EXIT`` (6 cm) from the tool, where it
leaves the tool (as the planner's cable margin does); contact is checked along all
of it. With ``certify``
it bounds the smallest distance per class over every instant between the steps too
(:mod:`tamp_tether.certify`).
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline, forks
from tamp_tether.cable.ends import (
    MARGIN_EXIT,
    TRIM_SLIDER,
    TRIM_SOURCE,
    TRIM_TOOL,
    WINDING_SLACK,
    past_exit,
)
from tamp_tether.certify import Certified, Certifier, Movers, Probe
from tamp_tether.export.plan_reader import read_plan
from tamp_tether.export.planread import joint_table
from tamp_tether.gadgets.api import GadgetCommand
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.geometry import (
    angle_between,
    inv,
    point_segment_distance,
    pose_error,
    trim_segment,
)
from tamp_tether.scenario.schema import Scenario
from tamp_tether.world.collision import CLEARANCE_CLASSES, Attached, Scene
from tamp_tether.world.world import World, build_world

#: Largest re-sampling step [s].
STEP = 0.01
LIMIT = 1.01
#: A hand that takes the tool must be this close to where the tool is [m, rad].
GRASP_POS, GRASP_ROT = 2e-3, 1e-2
#: The planner bounds |s - t| at its samples; between them it may grow this much [m].
DIST_SLACK = 0.01
#: The hand holding the cable must be this close to the slider -> source segment [m].
HOLD_DIST = 0.01
#: Pairs closer than this are measured for the clearance report [m] (the robots'
#: clearance margin the safety issue asks for).
CLEARANCE_WITHIN = 0.01
#: Fewest instants a child process of the validator checks (fewer: fewer processes).
MIN_CHUNK = 200
#: The gadget's state is checked against the cable allowing this much change of the
#: cable's length since the planner's last step (≤ 2 cm of slider, 0.02 rad of master) [m].
STATE_SLACK = WINDING_SLACK


@dataclass(frozen=True)
class Violation:
    """Attributes: t: time [s]; what: the check that failed; detail: bodies, values."""

    t: float
    what: str
    detail: str = ""

    def __str__(self) -> str:
        return f"t = {self.t:8.3f} s  {self.what}" + (f": {self.detail}" if self.detail else "")


@dataclass(frozen=True)
class _Instant:
    """What the validator knows at one instant before its checks: the joints, where the
    tool is, who holds it and what may touch what."""

    t: float
    q: NDArray[np.float64]
    T_tool: NDArray[np.float64]
    holders: frozenset[str]
    touch_tool: frozenset[str]
    near_table: bool
    touching: frozenset[str]
    holding_cable: bool


@dataclass(frozen=True)
class ClassClearance:
    """The smallest distance [m] of one class of pairs over the plan, its pair and the
    time [s] (distance None: no pair of the class came closer than ``within``)."""

    distance: float | None
    body_a: str = ""
    body_b: str = ""
    t: float = 0.0

    def describe(self, within: float) -> str:
        if self.distance is None:
            return f"≥ {within * 1000:.0f} mm"
        return (f"{self.distance * 1000:.2f} mm, {self.body_a} – {self.body_b} at "
                f"t = {self.t:.3f} s")


@dataclass(frozen=True)
class Report:
    """Attributes: violations in time order; samples re-checked; the plan's duration
    [s]; with ``validate_plan(..., clearance=True)`` the smallest distance per class
    (:data:`CLEARANCE_CLASSES`, each measured below ``clearance_within`` [m]); with
    ``certify=True`` the smallest distance per class certified between the samples
    (:mod:`tamp_tether.certify`)."""

    violations: tuple[Violation, ...]
    samples: int
    duration: float
    clearances: dict[str, ClassClearance] | None = None
    clearance_within: float = CLEARANCE_WITHIN
    certified: Certified | None = None
    #: the scenario's planning margins [m] by class (a class missing: none)
    margins: dict[str, float] = field(default_factory=dict)

    def below_margin(self) -> list[str]:
        """Warnings: each class whose sampled clearance is under the planner's margin
        (the plan is still valid above contact)."""
        out = []
        for cls, m in self.margins.items():
            c = (self.clearances or {}).get(cls)
            if c is not None and c.distance is not None and 0.0 < c.distance < m:
                out.append(f"{cls}: {c.distance * 1000:.2f} mm, below the planner's "
                           f"{m * 1000:.0f} mm margin ({c.body_a} – {c.body_b} at "
                           f"t = {c.t:.3f} s)")
        return out

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self, limit: int = 50) -> list[str]:
        """One line per violation run (the same check and detail in consecutive samples)."""
        runs: list[tuple[Violation, float, int]] = []
        for v in self.violations:
            if runs and runs[-1][0].what == v.what and runs[-1][0].detail == v.detail:
                first, _, n = runs[-1]
                runs[-1] = (first, v.t, n + 1)
            else:
                runs.append((v, v.t, 1))
        out = []
        for first, last, n in runs[:limit]:
            span = f"t = {first.t:.3f}" + (f"–{last:.3f}" if n > 1 else "") + " s"
            out.append(f"{span}  {first.what}" + (f": {first.detail}" if first.detail else "")
                       + (f" ({n} samples)" if n > 1 else ""))
        if len(runs) > limit:
            out.append(f"... and {len(runs) - limit} more")
        return out


def load_plan(path: str | Path) -> dict:
    """The plan in the file ``path``, checked: format version, JSON Schema, finite
    numbers, one value per joint (``tamp_tether.export.plan_reader``).

    Raises:
        PlanFileError: not a readable, well-formed plan file (names the first bad key).
    """
    return read_plan(path)


class _Timeline:
    """The plan's trajectories as q(t) over the world's joints (linear in between)."""

    def __init__(self, plan: dict, world: World, file: str) -> None:
        self.t, self.q, self.qd, self.qdd = joint_table(plan, world.kin.joint_names, file)

    def at(self, t: float) -> NDArray[np.float64]:
        k = int(np.clip(np.searchsorted(self.t, t), 1, len(self.t) - 1))
        t0, t1 = self.t[k - 1], self.t[k]
        a = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
        return (1 - a) * self.q[k - 1] + a * self.q[k]

    def times(self) -> NDArray[np.float64]:
        out = [self.t[:1]]
        for t0, t1 in itertools.pairwise(self.t):
            n = max(1, math.ceil((t1 - t0) / STEP - 1e-9))
            out.append(t0 + (t1 - t0) * np.arange(1, n + 1) / n)
        return np.concatenate(out)


def validate_plan(scenario: Scenario, plan: dict, file: str = "plan",
                  clearance: bool = False, certify: bool = False, jobs: int = 1) -> Report:
    """Every violation of the plan, in time order (with ``clearance``, also the smallest
    distance per class of pairs at the samples, see the module's docstring; with
    ``certify``, the smallest distance per class certified between the samples,
    :mod:`tamp_tether.certify`). ``jobs``: processes that share the checks of the
    instants (each a child forked with a run of consecutive instants; not with
    ``certify``); the report is the same for any number."""
    world = build_world(scenario)
    kin = world.kin
    coll = world.collision.exact()  # contact is distance 0: no planning margins here
    gadget = scenario_gadget(scenario)
    tl = _Timeline(plan, world, file)
    out: list[Violation] = []
    out += _limits(tl, kin)
    grasps = {g["index"]: np.asarray(g["T_tool_tcp"], float) for g in plan["grasps"]}
    tcp_tool = {i: inv(T) for i, T in grasps.items()}

    def tool_in(q, arm: str, g: int):
        """The tool's pose with ``arm``'s hand at q holding it with grasp ``g``."""
        return kin.tcp_pose(q, arm) @ tcp_tool[g]

    assistant = plan.get("assistant")
    b = scenario.cable.slider.offset
    slider_arm = assistant["slider_arm"] if assistant else None
    free_arm = assistant["free_arm"] if assistant else None
    segs = _timeline(plan, free_arm)
    grabbing = [(s["start_time"], s["end_time"]) for a in plan["actions"]
                for s in a["segments"] if s["arm"] == free_arm
                and s["kind"] in ("approach", "depart")]
    T_tcp_box = None
    if assistant:
        T_tcp_box = inv(np.asarray(assistant["T_slider_tcp"], float))
        T_tcp_box[:3, 3] += T_tcp_box[:3, :3] @ np.array([0.0, 0.0, b / 2])
    holds = _hold_intervals(plan)
    motor = _Motor(gadget, plan.get("gadget") or {})
    # a plan that manages the gadget's state (a master-only plan does not: its cable
    # is only judged, straight from the source to the tool)
    stateful = gadget.winds_on_command and motor.state0 is not None
    # the tension invariant, unless the slider's hand holds the cable all along (CMS)
    tension = "tension_hold" in gadget.policies and world.cable_end.on_tool and not (
        assistant and assistant.get("slider_holds_cable"))
    T_rest = scenario.tool_pose(scenario.task.start)
    grasp_of: dict[str, int] = {}
    prev_holders: frozenset[str] = frozenset()
    T_prev = T_rest
    si = 0
    was_held = False
    on_table = True  # the tool lies on the table (from the start until a lift)
    closest: dict[str, ClassClearance] = {}

    def see(q, T_tool, touch_tool, near_table, touching):
        """The cable (and what breaks its constraints) and the scene at q."""
        shape, why = _cable(world, gadget, q, T_tool, slider_arm, b)
        pts = shape.points
        if slider_arm:
            cable = (trim_segment(pts[0], pts[1], TRIM_TOOL, TRIM_SLIDER),
                     trim_segment(pts[2], pts[-1], TRIM_SLIDER, TRIM_SOURCE))
        else:
            cable = (trim_segment(pts[0], pts[-1], TRIM_TOOL, TRIM_SOURCE),)
        scene = Scene(tool=T_tool, tool_holders=touch_tool, tool_resting=near_table,
                      slider=Attached(slider_arm, T_tcp_box) if slider_arm else None,
                      cable=cable, cable_touching=touching)
        return shape, why, scene

    def scene_at(q, ctx: tuple):
        """The scene and the cable at q in the context ``ctx`` (for the certifier)."""
        held, T_rest, near, touch_tool, touching = ctx
        if held:
            arm, g = held[0]
            T_tool = tool_in(q, arm, g)
        else:
            T_tool = np.array(T_rest).reshape(4, 4)
        shape, _, scene = see(q, T_tool, touch_tool, near, touching)
        return _past_exit(scene), shape.points

    tool_radius: dict[int, float] = {}

    def movers(ctx_a: tuple, ctx_b: tuple) -> Movers:
        """Who carries the tool, the slider and the source between samples of contexts
        ctx_a and ctx_b."""
        held = []
        for arm, g in dict([*ctx_a[0], *ctx_b[0]]).items():
            if g not in tool_radius:
                tool_radius[g] = coll.tool_radius(tcp_tool[g])
            held.append((arm, tool_radius[g]))
        return Movers(tuple(sorted(held)), slider_arm, gadget.holding_arm())

    cert = None
    if certify:
        slider_r = 0.0
        if T_tcp_box is not None:
            slider_r = float(np.linalg.norm(T_tcp_box[:3, 3])
                             + np.linalg.norm(scenario.cable.slider.size) / 2)
        # the cable's clearance is measured beyond its exit zone, as at the samples
        cert = Certifier(world, CLEARANCE_WITHIN, slider_r,
                         max(MARGIN_EXIT, TRIM_SLIDER, TRIM_SOURCE), scene_at)
    # First, in time order (it follows the plan's segments): who holds the tool, where
    # it is, what touches what, and the grasp checks. Then the checks of each instant on
    # its own (the cable, collisions, clearance, the hold), in chunks of consecutive
    # instants, up to `jobs` of them at a time in child processes.
    states: list[_Instant | None] = []  # None: the certified moves break off there
    for t in tl.times():
        deadline.check(f"the validator at t = {t:.3f} s")
        while si + 1 < len(segs) and t > segs[si][1]["end_time"] + 1e-9:
            if segs[si][1]["kind"] == "lower":
                on_table = True
            si += 1
            if segs[si][1]["kind"] == "lift":
                on_table = False
        act, seg = segs[si]
        _note_grasp(act, grasp_of)
        q = tl.at(t)
        holders = frozenset(seg["holding"])
        # where the tool is: with the (first) holding hand, else where it was left
        if holders:
            arm = sorted(holders)[0]
            if arm not in grasp_of:
                out.append(Violation(t, "tool held without a grasp", arm))
                states.append(None)
                continue
            T_tool = tool_in(q, arm, grasp_of[arm])
            for other in holders - {arm}:
                if other in grasp_of:
                    T_o = tool_in(q, other, grasp_of[other])
                    _jump(out, t, T_tool, T_o, f"{other} and {arm} hold it at different places")
            if holders != prev_holders:
                _jump(out, t, T_tool, T_prev, f"{arm} takes the tool where it is not")
        else:
            T_tool = T_prev
            if was_held and not on_table and seg["kind"] not in ("lift", "lower"):
                out.append(Violation(t, "tool let go in the air",
                                     f"action {act['index']} ({act['description']})"))
            if was_held and tension and not _inside(holds, t):
                out.append(Violation(t, "tool let go without a cable hold",
                                     f"action {act['index']} ({act['description']})"))
        was_held = was_held or bool(holders)
        prev_holders, T_prev = holders, T_tool
        near_table = on_table or seg["kind"] in ("lift", "lower")
        # a hand closing on or opening from the tool touches it
        touch_tool = holders
        if seg["kind"] in ("approach", "depart") and seg["arm"].startswith("master."):
            touch_tool = holders | {seg["arm"]}
        holding_cable = free_arm is not None and _inside(holds, t)
        touching = frozenset()
        if holding_cable or _inside(grabbing, t):
            touching = frozenset({free_arm})
        states.append(_Instant(float(t), q, T_tool, holders, touch_tool, near_table, touching,
                               holding_cable))

    probes: list[list[Probe]] = [[]]  # the runs of samples the certifier goes through

    def check(chunk: list[_Instant | None]) -> tuple[list[Violation], dict[str, ClassClearance]]:
        """The checks of each instant of ``chunk`` on its own: its violations in time
        order, and the smallest distance per class (the first at a tie)."""
        found: list[Violation] = []
        nearest: dict[str, ClassClearance] = {}
        for st in chunk:
            if st is None:
                probes.append([])
                continue
            t, q = st.t, st.q
            deadline.check(f"the validator at t = {t:.3f} s")
            shape, why, scene = see(q, st.T_tool, st.touch_tool, st.near_table, st.touching)
            cable_pts = shape.points
            if stateful:
                why_state = gadget.check_state(motor.state_at(t), shape, STATE_SLACK)
                if why_state:
                    why.append(f"gadget: {why_state}")
            for w in why:
                found.append(Violation(t, w))
            if coll.in_collision(q, scene):
                for c in coll.contacts(q, scene):
                    found.append(Violation(t, "collision", str(c)))
            past = None  # the scene with its cable beyond the exit zone, once asked for
            if clearance:
                close = coll.close_pairs(q, scene, CLEARANCE_WITHIN)
                if scene.cable and any(cls == "cable" for cls, _ in close):
                    past = _past_exit(scene)
                    close = [x for x in close if x[0] != "cable"] + [
                        x for x in coll.close_pairs(q, past, CLEARANCE_WITHIN)
                        if x[0] == "cable"]
                for cls, c in close:
                    best = nearest.get(cls)
                    if best is None or c.distance < best.distance:  # (the first, at a tie)
                        nearest[cls] = ClassClearance(c.distance, c.body_a, c.body_b, t)
            if cert is not None:
                ctx = (tuple((a, grasp_of[a]) for a in sorted(st.holders)),
                       None if st.holders else tuple(st.T_tool.ravel().tolist()),
                       st.near_table, st.touch_tool, st.touching)
                probes[-1].append(cert.probe(t, q, ctx,
                                             _past_exit(scene) if past is None else past,
                                             cable_pts, lazy=True))
            if st.holding_cable:
                d = point_segment_distance(kin.tcp_pose(q, free_arm)[:3, 3], cable_pts[2],
                                           cable_pts[-1])
                if d > HOLD_DIST:
                    found.append(Violation(t, "cable hold: the hand is off the cable",
                                           f"{d:.3f} m"))
        return found, nearest

    # the certifier's probes stay in this process: it runs them in time order after
    n = 1 if cert is not None else max(1, min(jobs, len(states) // MIN_CHUNK))
    bounds = np.linspace(0, len(states), n + 1).round().astype(int)
    chunks = [states[a:b] for a, b in itertools.pairwise(bounds)]
    for found, nearest in forks.in_order(check, chunks, n):
        out += found
        for cls, c in nearest.items():
            best = closest.get(cls)
            if best is None or c.distance < best.distance:  # the earlier chunk at a tie
                closest[cls] = c
    if cert is not None:
        for run in probes:
            cert.run(run, movers)
    out.sort(key=lambda v: v.t)
    clearances = None
    if clearance:
        clearances = {c: closest.get(c, ClassClearance(None)) for c in CLEARANCE_CLASSES}
    margins = dict(world.collision.margins)
    if assistant and scenario.planner.clearance.cable > 0:  # the slider's poses keep it
        margins["cable"] = scenario.planner.clearance.cable
    return Report(tuple(out), len(tl.times()), float(tl.t[-1]), clearances,
                  certified=None if cert is None else cert.out, margins=margins)


def _past_exit(scene: Scene) -> Scene:
    """``scene`` with its first cable segment starting ``MARGIN_EXIT`` from the tool's
    attach point instead of ``TRIM_TOOL`` (a segment all inside that: its end alone);
    a scene without a cable as it is."""
    if not scene.cable:
        return scene
    p0, p1 = scene.cable[0]
    start = past_exit(p0, p1)
    return replace(scene, cable=((p1.copy() if start is None else start, p1),
                                 *scene.cable[1:]))


def _limits(tl: _Timeline, kin) -> list[Violation]:
    out = []
    lo, hi = np.asarray(kin.lower), np.asarray(kin.upper)
    v, a = np.asarray(kin.velocity_limits), np.asarray(kin.acceleration_limits)
    names = kin.joint_names
    dq = np.diff(tl.q, axis=0) / np.maximum(np.diff(tl.t), 1e-9)[:, None]
    for k, t in enumerate(tl.t):
        for j in np.flatnonzero((tl.q[k] < lo - 1e-6) | (tl.q[k] > hi + 1e-6)):
            out.append(Violation(t, "joint position limit", names[j]))
        for j in np.flatnonzero(np.abs(tl.qd[k]) > LIMIT * v):
            out.append(Violation(t, "joint velocity limit", names[j]))
        for j in np.flatnonzero(np.abs(tl.qdd[k]) > LIMIT * a):
            out.append(Violation(t, "joint acceleration limit", names[j]))
        if k < len(dq):
            for j in np.flatnonzero(np.abs(dq[k]) > LIMIT * v):
                out.append(Violation(t, "joint velocity limit (positions)", names[j]))
    return out


class _Motor:
    """The gadget's state over time, replayed from the plan's motor commands (one
    after the other; with ``concurrent_winding`` a few hundred runs while the robots
    move)."""

    def __init__(self, gadget, block: dict) -> None:
        self.gadget = gadget
        self.state0 = block.get("initial_state")
        self.cmds = sorted((e for e in block.get("events", []) if e["kind"] in ("wind", "unwind")
                            and e.get("time") is not None), key=lambda e: e["time"])
        self.starts = [float(e["time"]) for e in self.cmds]
        self.before = []  # the state when each command starts
        state = self.state0
        for e in self.cmds:
            self.before.append(state)
            if state is not None:
                state = gadget.apply(state, self._command(e))
        self.last = state

    @staticmethod
    def _command(e: dict) -> GadgetCommand:
        return GadgetCommand(e["kind"], float(e["length"]), float(e["speed"]))

    def state_at(self, t: float):
        k = bisect.bisect_right(self.starts, t) - 1  # the last command started by t
        if k < 0:
            return self.state0
        e = self.cmds[k]
        if t >= e["time"] + e["duration"]:
            return self.before[k + 1] if k + 1 < len(self.cmds) else self.last
        return self.gadget.apply(self.before[k], self._command(e),
                                 (t - e["time"]) / e["duration"])


def _timeline(plan: dict, free_arm: str | None) -> list[tuple[dict, dict]]:
    """The segments one after the other, each with its action: all of them but the
    free hand's moves that run while the master moves (those say nothing about
    who holds the tool)."""
    segs = [(a, s) for a in plan["actions"] for s in a["segments"]]
    master = [(s["start_time"], s["end_time"]) for _, s in segs if s["arm"] != free_arm]

    def alongside(s: dict) -> bool:
        return any(min(e, s["end_time"]) - max(b, s["start_time"]) > 1e-9 for b, e in master)

    out = [(a, s) for a, s in segs if s["arm"] != free_arm or not alongside(s)]
    return sorted(out, key=lambda x: x[1]["start_time"])


def _note_grasp(act: dict, grasp_of: dict[str, int]) -> None:
    if act["kind"] == "pick":
        grasp_of[act["arm"]] = act["grasp"]
    elif act["kind"] in ("regrasp", "handover"):
        grasp_of[act["to_arm"]] = act["grasp"]


def _jump(out, t, T_a, T_b, what) -> None:
    dp, dr = pose_error(T_a, T_b)
    if dp > GRASP_POS or dr > GRASP_ROT:
        out.append(Violation(t, "tool jumps", f"{what} ({dp * 1000:.1f} mm, {dr:.3f} rad)"))


def _hold_intervals(plan: dict) -> list[tuple[float, float]]:
    """[end of a cable_hold, start of the next cable_release] (or the plan's end)."""
    out, start = [], None
    for a in plan["actions"]:
        if a["kind"] == "cable_hold":
            start = a["end_time"]
        elif a["kind"] == "cable_release" and start is not None:
            out.append((start, a["start_time"]))
            start = None
    if start is not None:
        out.append((start, math.inf))
    return out


def _inside(intervals, t: float) -> bool:
    return any(a - 1e-9 <= t <= b + 1e-9 for a, b in intervals)


def _cable(world: World, gadget, q, T_tool, slider_arm, b):
    """The cable polyline from the joints (and what breaks the cable constraints)."""
    kin, sc = world.kin, world.scenario
    T_att = world.attach_frame(q, T_tool)
    t = T_att[:3, 3]
    hands = kin.tcp_poses(q, world.arms_of("assistant"))
    h = gadget.source(hands)
    why = []
    if slider_arm is None:
        shape = gadget.predict(t, None, h)
    else:
        T_tcp = kin.tcp_pose(q, slider_arm)
        if abs(T_tcp[2, 0]) < 0.99:
            why.append("slider not upright in its hand")
        s = T_tcp[:3, 3] - np.array([0.0, 0.0, b / 2])
        shape = gadget.predict(t, (s, s + np.array([0.0, 0.0, b])), h)
        mu = s - t
        if angle_between(mu, T_att[:3, 2]) > sc.cable.max_bend + 1e-6:
            why.append("bend at the tool")
        if angle_between(mu, h - (s + [0.0, 0.0, b])) > sc.cable.max_bend + 1e-6:
            why.append("bend at the slider")
        if np.linalg.norm(mu) > sc.cable.omega + sc.cable.omega_tolerance + DIST_SLACK:
            why.append("tool-slider distance")
    refused = gadget.check_shape(shape)
    if refused:
        why.append(f"gadget: {refused}")
    return shape, why
