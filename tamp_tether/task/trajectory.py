"""Walk a grounded action sequence sample by sample.

A sample is one waypoint of one segment (densified so that no joint moves more
than ``max_step`` between samples), with the full configuration, the tool pose
and who holds it. The cable judge, the assistant planner and the viewer all
consume these samples.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4, inv
from tamp_tether.motion.paths import densify
from tamp_tether.task.actions import Action, Handover, Pick, Regrasp
from tamp_tether.task.grasps import Grasp
from tamp_tether.world.world import World


@dataclass(frozen=True)
class Sample:
    """Attributes:
    index: Running sample number over the plan.
    action: Index of the action; segment: index of the segment in it.
    q: Full configuration.
    T_world_tool: Tool pose.
    holders: Arms holding the tool (empty: it rests on the table).
    kind: Kind of the segment (``free``, ``approach``, ``lift``, ``carry``...).
    """

    index: int
    action: int
    segment: int
    q: NDArray[np.float64]
    T_world_tool: Mat4
    holders: frozenset[str]
    kind: str = ""

    @property
    def near_table(self) -> bool:
        """The tool is on the table or being put down / picked up there."""
        return not self.holders or self.kind in ("approach", "depart", "lift", "lower")


def walk(world: World, actions: Sequence[Action], q0: NDArray[np.float64], T_tool0: Mat4,
         grasps: Sequence[Grasp], max_step: float = 0.05,
         still_step: float | None = None) -> Iterator[Sample]:
    """Samples of a plan starting at configuration q0 with the tool resting at T_tool0:
    no joint moves more than ``max_step`` [rad] between two, or ``still_step`` (None:
    ``max_step``) in a segment whose moving arm does not hold the tool (it stays where
    it is: on the table, or in the other hand)."""
    q = np.array(q0, dtype=float, copy=True)
    T_tool = np.array(T_tool0, dtype=float, copy=True)
    grasp_of: dict[str, int] = {}
    n = 0
    for ai, act in enumerate(actions):
        if isinstance(act, Pick):
            grasp_of[act.arm] = act.grasp
        elif isinstance(act, (Regrasp, Handover)):
            grasp_of[act.to_arm] = act.grasp
        for si, seg in enumerate(act.segments):
            idx = world.kin.arms[seg.arm].q_index
            step = max_step if still_step is None or seg.arm in seg.holding else still_step
            for qa in densify(seg.path, step):
                q = q.copy()
                q[idx] = qa
                if seg.holding:
                    arm = sorted(seg.holding)[0]
                    T_tool = world.kin.tcp_pose(q, arm) @ inv(grasps[grasp_of[arm]].T_tool_tcp)
                yield Sample(n, ai, si, q, T_tool, seg.holding, seg.kind)
                n += 1


def joint_way(path: NDArray[np.float64], vmax: NDArray[np.float64]) -> NDArray[np.float64]:
    """The way along a joint path (rows), roughly its time [s] at the velocity limits
    ``vmax``: per step the largest joint change relative to that joint's limit,
    summed; one value per row, 0 at the first."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return np.zeros(len(path))
    pace = np.max(np.abs(np.diff(path, axis=0)) / vmax, axis=1)
    return np.concatenate([[0.0], np.cumsum(pace)])


def master_progress(samples: Sequence[Sample], vmax: NDArray[np.float64],
                    leave_out: Sequence[NDArray[np.int64]] = ()) -> NDArray[np.float64]:
    """The master's way along the samples, roughly its time [s]: per step between two
    samples the largest joint change relative to that joint's velocity limit, summed
    (the joints of ``leave_out``, e.g. the assistant's arms, not counted); one value
    per sample, 0 at the first."""
    if len(samples) < 2:
        return np.zeros(len(samples))
    Q = np.array([s.q for s in samples])
    counted = np.ones(Q.shape[1], bool)
    for idx in leave_out:
        counted[idx] = False
    return joint_way(Q[:, counted], vmax[counted])


def shares(progress: NDArray[np.float64], first: int, last: int) -> NDArray[np.float64]:
    """The master's share of its way from sample ``first`` to ``last`` at each of them
    (0 .. 1; evenly spaced where it stands still all the way)."""
    p = progress[first:last + 1] - progress[first]
    return p / p[-1] if p[-1] > 1e-12 else np.linspace(0.0, 1.0, last - first + 1)

