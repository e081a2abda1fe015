"""What stopping the robots costs at each slider step: the input of the stop-and-wind schedule.

The gadget's commands (:mod:`tamp_tether.cable.winding`) run while both robots
stand still. Where they stand still anyway (a segment's ends, a sample where
the slider moves alone) a command costs only its motor time; anywhere else the
robots must brake and speed up again. That extra time is estimated here from
the moves as the timing stage will make them (the master's segment with the
slider arm's poses, split where the slider moves alone; a slider transition
on its own), each timed rest-to-rest by
:func:`tamp_tether.timing.parametrize.time_move`: a time-optimal stop from path
speed v costs about v over the path's deceleration limit, which is
``max_j |qd_j| / amax_j`` at that waypoint (braking and speeding up take that
twice, the distance covered meanwhile is passed at full speed in that once).

It is an estimate used to choose where to stop; the plan's times come from the
timing stage (:mod:`tamp_tether.timing.schedule`) with the commands in place.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.slider import AssistantPlan, chain
from tamp_tether.task.actions import Action
from tamp_tether.task.trajectory import Sample
from tamp_tether.timing.parametrize import TimedMove, time_move
from tamp_tether.world.kinematics import Kinematics


def stop_costs(kin: Kinematics, actions: Sequence[Action], samples: Sequence[Sample],
               plan: AssistantPlan, dt: float = 0.02) -> list[float]:
    """Per step of ``plan.steps``: the seconds a stop of both robots there costs
    beyond the stop's own time (0 where they stand still anyway)."""
    vmax = np.asarray(kin.velocity_limits, dtype=float)
    amax = np.asarray(kin.acceleration_limits, dtype=float)
    lower, upper = np.asarray(kin.lower, dtype=float), np.asarray(kin.upper, dtype=float)
    slider_idx = chain(kin, plan.grasp).q_index
    where = {id(st): k for k, st in enumerate(plan.steps)}
    steps_at = plan.by_sample()
    costs = [0.0] * len(plan.steps)

    def fill(idx: NDArray[np.int64], rows: list[NDArray[np.float64]], at: list[int]) -> None:
        """Time one rest-to-rest move through ``rows``; ``at``: the step of each row
        (-1: none)."""
        if len(rows) < 2:
            return
        m = time_move(np.array(rows)[:, idx], vmax[idx], amax[idx], dt, lower[idx], upper[idx])
        for k, c in zip(at, _brake_times(m, amax[idx]), strict=True):
            if k >= 0:
                costs[k] = max(costs[k], c)

    run: list[NDArray[np.float64]] = []
    run_at: list[int] = []
    key = None
    idx = slider_idx
    q_slider = steps_at[samples[0].index][-1].q_arm if samples else None
    for s in samples:
        steps = steps_at.get(s.index, [])
        if (s.action, s.segment) != key:  # a new segment: the robots start from rest
            fill(idx, run, run_at)
            run, run_at, key = [], [], (s.action, s.segment)
            arm = actions[s.action].segments[s.segment].arm
            idx = np.union1d(kin.arms[arm].q_index, slider_idx)
        trans = [st for st in steps if st.transition]
        if trans:
            # the master arrives with the slider where it was and stops; the slider
            # moves alone through its transition steps to this sample's own step
            row = s.q.copy()
            row[slider_idx] = q_slider
            fill(idx, [*run, row], [*run_at, -1])
            slide = [*trans, steps[-1]]
            rows = np.tile(s.q, (len(slide) + 1, 1))
            rows[:, slider_idx] = np.array([q_slider, *(st.q_arm for st in slide)])
            fill(slider_idx, list(rows), [-1, *(where[id(st)] for st in slide)])
            run, run_at = [], []
        if steps:
            q_slider = steps[-1].q_arm
            row = s.q.copy()
            row[slider_idx] = q_slider
            run.append(row)
            run_at.append(where[id(steps[-1])])
    fill(idx, run, run_at)
    return costs


def _brake_times(m: TimedMove, amax: NDArray[np.float64]) -> list[float]:
    """At each waypoint of the timed move: its joints' speeds over their
    acceleration limits, the largest [s]."""
    out = []
    for t in m.waypoint_times:
        i = min(int(np.searchsorted(m.t, t)), len(m.t) - 1)
        out.append(float(np.max(np.abs(m.qd[i]) / amax)))
    return out
