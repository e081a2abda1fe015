"""Both robots on one clock: the four-arm plan as one timed joint trajectory.

The plan is executed as a sequence of rest-to-rest moves, in the order of the
plan's actions:

- a master segment moves the master's arm through its samples while the
  assistant's slider arm follows the slider poses Alg. 1 chose for the same
  samples: one move over both arms' joints, so the slower arm sets the pace;
- where Alg. 1 moved the slider between two samples (a transition), the master
  stops at that sample and the slider arm moves alone, then the master goes on;
- the free hand's moves to and from the cable (CableHold, CableRelease) run
  while the master and the slider stand still, except the moves the hold
  planner tied to the master's samples (``HoldMotion.lead`` / ``approach``
  before a grab, ``depart`` / ``trail`` after a let-go): those run with the
  master's segments, one path row per sample.
- a gadget's motor command (``Solution.commands``: the pulley winds or pays
  out) runs at its slider step while both robots stand still; with the
  ``concurrent_winding`` policy there are no such commands: the motor runs with
  the moves (:mod:`tamp_tether.timing.motor`), and the moves it cannot keep up
  with are timed again, slowed down.

Every move is timed by :func:`tamp_tether.timing.parametrize.time_move` under
the joint velocity and acceleration limits of the URDF. The master-only
duration (the same master segments timed alone) is reported next to the
four-arm duration, so the cost of waiting for the assistant is visible.

The plan starts with the slider in the assistant's hand at its first pose
(the assistant's free arm at its home); how the slider got there is not part
of the plan.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether import deadline
from tamp_tether.cable.slider import chain
from tamp_tether.gadgets.api import CableShape
from tamp_tether.gadgets.registry import scenario_gadget
from tamp_tether.solver import Solution, assistant_samples
from tamp_tether.timing.motor import MotorRun, Spans, wind_while_moving
from tamp_tether.timing.parametrize import TimedMove, time_move

#: The cable's acceleration allowed in a move slowed for the motor [m/s^2]: high, the
#: motor's own acceleration is not modelled (as with stop-and-wind).
CABLE_ACCELERATION = 10.0


@dataclass(frozen=True)
class TimedPlan:
    """Attributes:
    joint_names: All joints of both robots, in the order of ``q``.
    t: (N,) times [s]; q, qd, qdd: (N, nq) positions, velocities, accelerations.
    action_times: (start, end) [s] of every action of ``Solution.actions``.
    segment_times: (start, end) [s] of every segment, per action.
    sample_times: When each of the master's samples
        (:func:`tamp_tether.solver.assistant_samples`, the samples Alg. 1 planned
        for) holds: the master there and the slider at that
        sample's own pose, so that the sample's cable is the cable at that time [s].
        Where the slider moves while the master waits (a transition), that is when
        the slider arrives, after the master.
    duration: Execution time of the four-arm plan [s].
    master_only: Execution time of the master's segments timed alone [s].
    moves: Number of rest-to-rest moves.
    command_times: (start, end) [s] of each gadget command (``Solution.commands``):
        the robots wait while it runs.
    waits: Where the four-arm plan takes longer than the master alone, by cause [s]
        (:data:`WAIT_CAUSES`); they add up to ``duration - master_only``.
    arrival_times: When the master reaches each sample [s] (before ``sample_times``
        where a transition follows, else equal).
    step_times: When the slider reaches each step of ``Solution.assistant.steps``
        (its transitions and the samples' own poses) [s].
    stops: Every time the master stands still for the assistant or the gadget, in
        time order (:class:`Wait`).
    spans: The moves, in time order (:class:`tamp_tether.timing.motor.Spans`).
    motor: With ``concurrent_winding``: the motor's runs while the robots move
        (:class:`tamp_tether.timing.motor.MotorRun`), in time order.
    motor_gap: With ``concurrent_winding``: the largest difference between the cable
        paid out and the cable's length at a slider step [m].
    """

    joint_names: tuple[str, ...]
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]
    action_times: tuple[tuple[float, float], ...]
    segment_times: tuple[tuple[tuple[float, float], ...], ...]
    sample_times: NDArray[np.float64]
    duration: float
    master_only: float
    moves: int
    command_times: tuple[tuple[float, float], ...] = ()
    waits: dict[str, float] | None = None
    arrival_times: NDArray[np.float64] | None = None
    step_times: NDArray[np.float64] | None = None
    stops: tuple[Wait, ...] = ()
    spans: Spans | None = None
    motor: tuple[MotorRun, ...] = ()
    motor_gap: float | None = None


@dataclass(frozen=True)
class Wait:
    """The master standing still for the assistant or the gadget.

    Attributes:
        cause: One of :data:`WAIT_CAUSES` but the last.
        start, end: When [s].
        sample: The master sample it waits at (None for the free hand's moves, which
            happen between the master's actions).
        why: Why it waits there rather than move meanwhile.
    """

    cause: str
    start: float
    end: float
    sample: int | None
    why: str


#: Why the master waits while the free hand moves on its own (by cause).
_FREE_WHY = {
    "free_hand_moves": "{what}: the free hand's move between its home and the cable could "
                       "not be tied to the master's samples (a dense re-check with them "
                       "failed, or too few of them)",
    "cable_grabs": "{what}: the free hand closes on the cable or opens from it while the "
                   "others stand still",
}

#: The causes of the master's waits, as ``TimedPlan.waits`` and the plan's metrics name
#: them: the slider arm moving alone between two samples (a transition); the free
#: hand's free moves to and from the cable and its closing on or opening from it,
#: while the others stand still; the gadget's motor; and the master's own moves taking
#: longer with the assistant (the slower arm, the slider's or a tied free hand's, sets
#: the pace, and the master stops where a transition or a motor command is due).
#: With ``concurrent_winding``, ``motor`` is the time the moves were slowed down so
#: that the motor keeps up.
WAIT_CAUSES = ("slider_transitions", "free_hand_moves", "cable_grabs", "motor",
               "master_slowed_by_the_assistant")


class _Clock:
    """Appends timed moves of some joints to one trajectory over all joints."""

    def __init__(self, q0: NDArray[np.float64], vmax, amax, lower, upper, dt: float,
                 slowed: dict[int, float] | None = None, cable=None, motor_speed: float = 0.0,
                 tool_of: dict[int, NDArray[np.float64]] | None = None,
                 memo: dict | None = None) -> None:
        self.q = np.array(q0, dtype=float, copy=True)
        #: the moves timed so far, by their exact inputs (shared with the master-alone
        #: timing: a master-only plan's moves are its segments)
        self.memo = memo
        #: move index -> k: the move is slowed down so that the cable's length changes
        #: at most at ``motor_speed / k`` (``cable(q, T_world_tool)``: the length)
        self.slowed = slowed or {}
        self.cable, self.motor_speed = cable, motor_speed
        #: the tool's pose at each master sample, and where it is now (for the cable's
        #: length)
        self.tool_of = tool_of or {}
        self.tool = self.tool_of.get(0)
        #: every move's (start, end, whether it moves the cable)
        self.spans: list[tuple[float, float, bool]] = []
        self.vmax, self.amax, self.dt = vmax, amax, dt
        self.lower, self.upper = lower, upper
        self.t_now = 0.0
        self.ts = [np.zeros(1)]
        self.qs = [self.q[None, :].copy()]
        self.qds = [np.zeros((1, len(q0)))]
        self.qdds = [np.zeros((1, len(q0)))]
        self.moves = 0
        #: time spent per cause (``master``, or one of :data:`WAIT_CAUSES`) [s]
        self.spent: dict[str, float] = defaultdict(float)
        self.stops: list[Wait] = []

    def note(self, cause: str, start: float, sample: int | None, why: str) -> None:
        """Record that the master stood still from ``start`` until now."""
        if self.t_now > start:
            self.stops.append(Wait(cause, start, self.t_now, sample, why))

    def wait(self, duration: float, cause: str) -> tuple[float, float]:
        """Stand still for ``duration`` seconds (``cause``: why); returns (start, end)."""
        t0 = self.t_now
        self.spent[cause] += max(duration, 0.0)
        if duration > 0:
            self.ts.append(np.array([t0 + duration]))
            self.qs.append(self.q[None, :].copy())
            self.qds.append(np.zeros((1, len(self.q))))
            self.qdds.append(np.zeros((1, len(self.q))))
            self.t_now += duration
        return t0, self.t_now

    def move(self, configs: list[NDArray[np.float64]], cause: str,
             tools: list[NDArray[np.float64]] | None = None) -> NDArray[np.float64]:
        """Move through full configurations (the first is where we are; ``cause``:
        ``master`` for the master's moves, else why the master waits; ``tools``: the
        tool's pose at each, default where it is); returns the time at which each of
        them is reached."""
        Q = np.array(configs)
        moving = np.flatnonzero(np.max(np.abs(Q - Q[0]), axis=0) > 1e-9)
        if tools is not None:
            self.tool = tools[-1]
        if len(moving) == 0:
            return np.full(len(configs), self.t_now)
        path, vmax, amax = Q[:, moving], self.vmax[moving], self.amax[moving]
        lower, upper = self.lower[moving], self.upper[moving]
        k = self.slowed.get(self.moves)
        if k is not None and self.cable is not None:
            # the cable's length as one more coordinate of the path, limited to the
            # motor's speed: the move goes slower only where the cable changes fast
            at = tools if tools is not None else [self.tool] * len(configs)
            lengths = [self.cable(q, T) for q, T in zip(configs, at, strict=True)]
            path = np.column_stack([path, lengths])
            vmax = np.append(vmax, self.motor_speed / k)
            amax = np.append(amax, CABLE_ACCELERATION)
            lower, upper = np.append(lower, -np.inf), np.append(upper, np.inf)
        m: TimedMove = time_move(path, vmax, amax, self.dt, lower, upper, self.memo)
        if m.q.shape[1] > len(moving):
            m = TimedMove(m.t, m.q[:, :len(moving)], m.qd[:, :len(moving)],
                          m.qdd[:, :len(moving)], m.method, m.waypoint_times)
        # the last waypoint is reached when the move ends (t_now after it), exactly:
        # its own time may differ in the last bits, and a sample timed by the next
        # move would come 4e-15 s before the one timed by this move
        reached = self.t_now + np.minimum(m.waypoint_times, m.duration)
        reached[-1] = self.t_now + m.duration
        k = len(m.t) - 1
        q = np.repeat(self.q[None, :], k, axis=0)
        q[:, moving] = m.q[1:]
        qd = np.zeros_like(q)
        qd[:, moving] = m.qd[1:]
        qdd = np.zeros_like(q)
        qdd[:, moving] = m.qdd[1:]
        self.ts.append(self.t_now + m.t[1:])
        self.qs.append(q)
        self.qds.append(qd)
        self.qdds.append(qdd)
        self.spans.append((self.t_now, self.t_now + m.duration,
                           cause in ("master", "slider_transitions")))
        self.t_now += m.duration
        self.spent[cause] += m.duration
        self.q = q[-1].copy()
        self.q[moving] = Q[-1, moving]  # end exactly on the planned configuration
        self.moves += 1
        return reached


def time_plan(sol: Solution, dt: float = 0.02) -> TimedPlan:
    """Time a four-arm (or master-only) plan; samples every ``dt`` seconds within
    each move (and at each move's end). With a gadget of the ``concurrent_winding``
    policy, also the motor's profile (``TimedPlan.motor``)."""
    timed = _time_plan(sol, dt, {})
    plan = sol.assistant
    gadget = scenario_gadget(sol.scenario)
    limits = gadget.motor_limits() if "concurrent_winding" in gadget.policies else None
    if plan is None or limits is None or not plan.steps:
        return timed
    cable = _cable_length(sol, gadget)
    return wind_while_moving(timed, lambda slowed: _time_plan(sol, dt, slowed, cable,
                                                              limits.speed),
                             [CableShape(st.cable).length for st in plan.steps],
                             [st.sample for st in plan.steps], gadget, limits,
                             sol.gadget_state)


def _cable_length(sol: Solution, gadget):
    """The cable's length [m] at a configuration of both robots, the tool at a pose
    (the slider upright in its hand, as the validator sees it)."""
    w, plan = sol.world, sol.assistant
    kin, arm, b = w.kin, plan.grasp.arm, plan.grasp.b
    up = np.array([0.0, 0.0, b])
    assistant = w.arms_of("assistant")

    def length(q, T_world_tool) -> float:
        t = w.attach_frame(q, T_world_tool)[:3, 3]
        h = gadget.source(kin.tcp_poses(q, assistant))
        s = kin.tcp_pose(q, arm)[:3, 3] - up / 2
        return gadget.predict(t, (s, s + up), h).length

    return length


def _time_plan(sol: Solution, dt: float, slowed: dict[int, float], cable=None,
               motor_speed: float = 0.0) -> TimedPlan:
    """The plan timed; the moves in ``slowed`` (move index -> k) slowed down where
    the cable's length (``cable(q, T_world_tool)``) changes faster than
    ``motor_speed / k``."""
    w = sol.world
    kin = w.kin
    vmax = np.asarray(kin.velocity_limits, dtype=float)
    amax = np.asarray(kin.acceleration_limits, dtype=float)
    task = sol.task
    plan = sol.assistant
    q0 = np.array(task.q_start, dtype=float, copy=True)
    slider_idx = None
    steps_at: dict[int, list] = {}
    if plan is not None:
        slider_idx = chain(kin, plan.grasp).q_index
        steps_at = plan.by_sample()  # transitions first, then the sample's own
        q0[slider_idx] = steps_at[0][-1].q_arm
    samples = assistant_samples(w, task)
    memo: dict = {}  # moves by their exact inputs, for this timing only
    clock = _Clock(q0, vmax, amax, np.asarray(kin.lower, float), np.asarray(kin.upper, float),
                   dt, slowed, cable, motor_speed, {s.index: s.T_world_tool for s in samples},
                   memo)
    free_at, tied = _tied_moves(sol, kin)
    waits = _Waits(sol)
    master_only = _master_alone(samples, task.actions, kin, vmax, amax, dt, memo)
    by_action: dict[int, list] = defaultdict(list)
    for s in samples:
        by_action[s.action].append(s)
    master_index = {id(a): i for i, a in enumerate(task.actions)}
    sample_times = np.zeros(len(samples))
    arrival_times = np.zeros(len(samples))
    reached_step: dict[int, float] = {}  # id(assistant step) -> when the slider is there
    times = []
    seg_times = []
    late: list[tuple[int, int, int, int]] = []  # (action, segment, samples): known later
    for ai, a in enumerate(sol.actions):
        deadline.check(f"the timing of action {ai}")
        t0 = clock.t_now
        ti = master_index.get(id(a))
        st: list[tuple[float, float]] = []
        if ti is None:  # the assistant's free hand (tension hold): the others wait
            for seg in a.segments:
                ts = clock.t_now
                where, on = tied.get(id(seg), ("", ()))
                if where == "lead":  # moved with the master's samples before this
                    st.append((float(arrival_times[on[0]]), float(arrival_times[on[-1]])))
                    continue
                if where == "trail":  # will move with the master's next samples
                    late.append((ai, len(st), on[0], on[-1]))
                    st.append((ts, ts))
                    continue
                idx = kin.arms[seg.arm].q_index
                configs = []
                for row in seg.path:
                    c = clock.q.copy()
                    c[idx] = row
                    configs.append(c)
                cause = "free_hand_moves" if seg.kind == "free" else "cable_grabs"
                clock.move([clock.q.copy(), *configs], cause)
                clock.note(cause, ts, None, _FREE_WHY[cause].format(what=a.describe()))
                st.append((ts, clock.t_now))
        else:
            st = _master_action(clock, a, by_action[ti], steps_at, slider_idx, kin,
                                (sample_times, arrival_times, reached_step), free_at, waits)
        times.append((t0, clock.t_now))
        seg_times.append(st)
    for ai, k, first, last in late:  # a let-go's moves, done with the master's next samples
        t_end = float(arrival_times[last])
        seg_times[ai][k] = (max(seg_times[ai][k][0], float(arrival_times[first])), t_end)
        times[ai] = (times[ai][0], max(times[ai][1], t_end))
    for ai, a in enumerate(sol.actions):
        on = [tied.get(id(seg)) for seg in a.segments]
        if on and on[0] is not None:  # a grab whose move to the cable began earlier
            times[ai] = (seg_times[ai][0][0], times[ai][1])
    seg_times = [tuple(st) for st in seg_times]
    spent = {c: clock.spent.get(c, 0.0) for c in WAIT_CAUSES}
    step_times = None
    if plan is not None:
        step_times = np.array([reached_step.get(id(st), np.nan) for st in plan.steps])
        own = ~np.array([st.transition for st in plan.steps], bool)
        at = np.array([st.sample for st in plan.steps])
        step_times[own] = sample_times[at[own]]
    spent["master_slowed_by_the_assistant"] = clock.spent.get("master", 0.0) - master_only
    return TimedPlan(tuple(kin.joint_names), np.concatenate(clock.ts), np.vstack(clock.qs),
                     np.vstack(clock.qds), np.vstack(clock.qdds), tuple(times), tuple(seg_times),
                     sample_times,
                     clock.t_now, master_only, clock.moves, waits.times(), spent,
                     arrival_times, step_times, tuple(clock.stops), _spans(clock.spans))


def _spans(spans: list[tuple[float, float, bool]]) -> Spans:
    a = np.array(spans, dtype=float).reshape(-1, 3)
    return Spans(a[:, 0], a[:, 1], a[:, 2] > 0.5)


def _master_alone(samples, actions, kin, vmax, amax, dt: float, memo: dict | None = None
                  ) -> float:
    """The master's segments timed alone, through the same samples as in the plan
    (so both durations follow the same checked path)."""
    by_segment: dict[tuple[int, int], list] = defaultdict(list)
    for s in samples:
        by_segment[(s.action, s.segment)].append(s)
    total = 0.0
    for (ai, si), seg_samples in by_segment.items():
        idx = kin.arms[actions[ai].segments[si].arm].q_index
        path = np.array([s.q[idx] for s in seg_samples])
        total += time_move(path, vmax[idx], amax[idx], dt, np.asarray(kin.lower)[idx],
                           np.asarray(kin.upper)[idx], memo).duration
    return total


def _tied_moves(sol: Solution, kin) -> tuple[dict[int, tuple[NDArray[np.int64],
                                                              NDArray[np.float64]]],
                                               dict[int, tuple[str, tuple[int, ...]]]]:
    """Per master sample: (free arm's joint indices, its joints there) for the free
    moves tied to the master's samples; per tied segment (by id): ``lead`` or
    ``trail`` and its samples. A trail's first row is where the let-go's depart
    ends, after the master reached that sample: it is not a sample's config."""
    free_at: dict[int, tuple] = {}
    tied: dict[int, tuple[str, tuple[int, ...]]] = {}
    for h in sol.holds:
        rel = h.release.segments if h.release else (None, None)
        for where, seg, on in (("lead", h.hold.segments[0], h.lead),
                               ("lead", h.hold.segments[-1], h.approach),
                               ("trail", rel[0], h.depart),
                               ("trail", rel[-1], h.trail)):
            if seg is None or not on:
                continue
            idx = kin.arms[seg.arm].q_index
            first = 1 if where == "trail" else 0
            for i, row in zip(on[first:], seg.path[first:], strict=True):
                free_at[i] = (idx, row)
            tied[id(seg)] = (where, tuple(on))
    return free_at, tied


class _Waits:
    """The gadget's commands by slider step; records when each ran."""

    def __init__(self, sol: Solution) -> None:
        steps = sol.assistant.steps if sol.assistant is not None else ()
        self.at = {id(steps[c.step]): k for k, c in enumerate(sol.commands)}
        self.commands = sol.commands
        self.done: dict[int, tuple[float, float]] = {}

    def after(self, clock: _Clock, step) -> bool:
        """Run the command due at ``step`` (True if there was one)."""
        k = self.at.get(id(step))
        if k is None:
            return False
        c = self.commands[k]
        t0 = clock.t_now
        self.done[k] = clock.wait(c.command.duration, "motor")
        early = (" (before the gadget needs it: a stop here saves time later)"
                 if c.early else "")
        clock.note("motor", t0, c.sample, f"the gadget's motor: {c.command.kind} "
                   f"{c.command.length * 100:.1f} cm of cable at {c.command.speed:g} m/s{early}, "
                   "the robots stand still meanwhile")
        return True

    def __contains__(self, step) -> bool:
        return id(step) in self.at

    def times(self) -> tuple[tuple[float, float], ...]:
        return tuple(self.done[k] for k in range(len(self.commands)))


def _master_action(clock: _Clock, action, samples, steps_at, slider_idx, kin, when,
                   free_at, waits: _Waits) -> list[tuple[float, float]]:
    """The master's samples of one action, segment by segment, with the slider;
    fills in ``when`` = (sample times, arrival times, slider step times by id: see
    :class:`TimedPlan`); returns each segment's (start, end)."""
    sample_times, arrival_times, reached_step = when
    by_segment: dict[int, list] = defaultdict(list)
    for s in samples:
        by_segment[s.segment].append(s)
    seg_times = []
    for si, seg_samples in by_segment.items():
        t_seg = clock.t_now
        midx = kin.arms[action.segments[si].arm].q_index
        configs = [clock.q.copy()]
        pending: list[int] = []  # samples in ``configs`` (after its first entry)
        for s in seg_samples:
            c = configs[-1].copy()
            c[midx] = s.q[midx]
            if s.index in free_at:
                fidx, row = free_at[s.index]
                c[fidx] = row
            steps = steps_at.get(s.index, [])
            trans = [st for st in steps if st.transition]
            if trans:
                # the master arrives with the slider where it was, stops, the slider moves
                configs.append(c)
                pending.append(s.index)
                _flush(clock, configs, pending, (sample_times, arrival_times))
                slider = [clock.q.copy()]
                moving: list = []  # the steps in ``slider`` (after its first entry)
                why = (s.index, "the slider moves on its own: "
                       + (trans[0].wait_why or "Alg. 1's transition to its next pose"))
                for st in [*trans, steps[-1]]:
                    cs = slider[-1].copy()
                    cs[slider_idx] = st.q_arm
                    slider.append(cs)
                    moving.append(st)
                    if st in waits:  # the gadget's motor runs at this step
                        _slide(clock, slider, moving, reached_step, why)
                        waits.after(clock, st)
                        slider = [clock.q.copy()]
                _slide(clock, slider, moving, reached_step, why)
                # the sample holds (its cable is the cable) once the slider is there
                sample_times[s.index] = reached_step[id(steps[-1])]
                configs = [clock.q.copy()]
                continue
            if slider_idx is not None and steps:
                c[slider_idx] = steps[-1].q_arm
            configs.append(c)
            pending.append(s.index)
            if steps and steps[-1] in waits:  # the gadget's motor runs: stop here
                _flush(clock, configs, pending, (sample_times, arrival_times))
                waits.after(clock, steps[-1])
                configs = [clock.q.copy()]
        _flush(clock, configs, pending, (sample_times, arrival_times))
        seg_times.append((t_seg, clock.t_now))
    return seg_times


def _flush(clock: _Clock, configs, pending: list[int], times) -> None:
    """Time the move through ``configs``; note when its samples are reached (in each
    array of ``times``)."""
    tools = None
    if clock.cable is not None:
        tools = [clock.tool, *(clock.tool_of[k] for k in pending)]
    reached = clock.move(configs, "master", tools)
    for j, k in enumerate(pending):
        for arr in times:
            arr[k] = reached[j + 1]
    pending.clear()


def _slide(clock: _Clock, configs, steps: list, reached_step: dict[int, float],
           why: tuple[int, str]) -> None:
    """Time the slider's move (the master waiting at sample ``why[0]`` because of
    ``why[1]``) through ``configs``; note when it reaches each of ``steps`` (by id)."""
    t0 = clock.t_now
    reached = clock.move(configs, "slider_transitions")
    clock.note("slider_transitions", t0, *why)
    for j, st in enumerate(steps):
        reached_step[id(st)] = float(reached[j + 1])
    steps.clear()

