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
         grasps: Sequence[Grasp], max_step: float = 0.05) -> Iterator[Sample]:
    """Samples of a plan starting at configuration q0 with the tool resting at T_tool0."""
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
            for qa in densify(seg.path, max_step):
                q = q.copy()
                q[idx] = qa
                if seg.holding:
                    arm = sorted(seg.holding)[0]
                    T_tool = world.kin.tcp_pose(q, arm) @ inv(grasps[grasp_of[arm]].T_tool_tcp)
                yield Sample(n, ai, si, q, T_tool, seg.holding, seg.kind)
                n += 1
