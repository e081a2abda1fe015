"""What the master may use so that the cable has room: grasps and tool poses.

For the four-arm method the master's planner only sees grasps and intermediate
tool poses that leave the assistant a chance; the paper's TMS baseline sees
them all.

Grasps. The slider candidates of Algorithm 1 (:mod:`tamp_tether.cable.candidates`)
lie on cones about the cable exit (the tool's attach frame z axis). A grasp whose
hand, or the wrist and forearm behind it, covers them forces the cable through
the master's own arm for as long as it holds the tool, and no slider pose can
help. For the four-arm method the master therefore only uses grasps that keep a
share of the candidate directions free, measured once per grasp in the tool
frame (each direction out to its largest candidate distance).

The arm behind the hand is approximated by a capsule along the approach axis,
from the back of the palm to :data:`FOREARM_REACH` behind the TCP.

Poses. A tool resting or held with its cable exit pointing sideways or down
sends the cable into the table or around the tool; intermediate placements and
handover poses are kept only when the exit axis keeps the limits the master's
carries keep (``CarryLimits``: near the vertical, or leaning towards the
assistant, where the slider is).

A cable fixed to a master hand (a suction cup's tube) is neither covered by a
grasp nor pointed by a tool pose: with it, every grasp and pose is kept, and the
carries keep that hand's exit axis upright instead.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace

import coal
import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.candidates import slider_candidates
from tamp_tether.geometry import Mat4, segment_pose
from tamp_tether.task.grasps import Grasp, hand_solids
from tamp_tether.task.ground import CarryLimits, exit_off_limits
from tamp_tether.task.placements import ToolPose
from tamp_tether.world.world import World

#: The forearm capsule: from the back of the palm to this far behind the TCP [m].
FOREARM_REACH = 0.40
FOREARM_RADIUS = 0.05


@dataclass(frozen=True)
class GraspRoom:
    """Attributes:
    grasp: The grasp (index into the original list).
    free: Per distinct candidate direction (:meth:`Candidates.distinct_points`), True
        when the hand and forearm stay ``margin`` clear of the cable segment attach ->
        candidate.
    """

    grasp: Grasp
    free: tuple[bool, ...]

    @property
    def share(self) -> float:
        return sum(self.free) / len(self.free)


def _capsule(p0: NDArray[np.float64], p1: NDArray[np.float64], radius: float):
    T, half = segment_pose(p0, p1)
    return coal.Capsule(radius, 2.0 * half), coal.Transform3s(T[:3, :3], T[:3, 3])


def grasp_room(world: World, arm: str, grasps: list[Grasp], margin: float = 0.02,
               trim: float = 0.02) -> list[GraspRoom]:
    """The free candidate directions of every grasp of ``arm`` (tool frame)."""
    sc = world.scenario
    T_att = world.cable_end.T
    assert world.cable_end.on_tool, "grasp room is about a cable leaving the tool"
    local, reach = slider_candidates(sc.cable).distinct_points()
    dirs = (T_att[:3, :3] @ local.T).T
    t = T_att[:3, 3]
    cables = [_capsule(t + trim * d, t + w * d, sc.cable.radius)
              for d, w in zip(dirs, reach, strict=True)]
    hand = hand_solids(world, arm)
    back = max(float(-(T[:3, 3] @ np.array([0, 0, 1.0]))) for _, T in hand) if hand else 0.1
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    out = []
    for g in grasps:
        T_tool_tcp: Mat4 = g.T_tool_tcp
        bodies = []
        for geom, T_tcp_g in hand:
            T = T_tool_tcp @ T_tcp_g
            bodies.append((geom, coal.Transform3s(T[:3, :3], T[:3, 3])))
        o, z = T_tool_tcp[:3, 3], T_tool_tcp[:3, 2]
        bodies.append(_capsule(o - (back + FOREARM_RADIUS) * z, o - FOREARM_REACH * z,
                               FOREARM_RADIUS))
        free = []
        for cg, ct in cables:
            d = np.inf
            for bg, bt in bodies:
                res.clear()
                d = min(d, coal.distance(cg, ct, bg, bt, req, res))
            free.append(bool(d > margin))
        out.append(GraspRoom(g, tuple(free)))
    return out


def roomy_grasps(world: World, arm: str, grasps: list[Grasp], min_share: float = 0.5,
                 ) -> list[Grasp]:
    """The grasps that keep the straight-up direction (theta = 0) and at least
    ``min_share`` of the candidate directions free, re-indexed from 0 in order.
    All grasps when none qualifies (the planner then reports the cable trouble), or
    when the cable leaves a hand, not the tool."""
    if not world.cable_end.on_tool:
        return list(grasps)
    # the room depends on the cell and the grasps' poses in the tool alone
    key = ("roomy_grasps", arm, min_share,
           hashlib.sha256(b"".join(g.T_tool_tcp.tobytes() for g in grasps)).hexdigest())

    def kept() -> tuple[int, ...]:
        rooms = grasp_room(world, arm, grasps)
        return tuple(k for k, r in enumerate(rooms) if r.free[0] and r.share >= min_share)

    keep = world.cell_value(key, kept)
    if not keep:
        return list(grasps)
    return [replace(grasps[k], index=i) for i, k in enumerate(keep)]


def exit_tilt(world: World, q: NDArray[np.float64], T_world_tool: Mat4) -> float:
    """Angle [rad] between the cable's exit axis (on the tool or on its hand) and the
    vertical, with the robots at ``q`` and the tool at ``T_world_tool``."""
    z = world.attach_frame(q, T_world_tool)[:3, 2]
    return math.acos(max(-1.0, min(1.0, float(z[2]))))


def home_exit_problem(world: World, max_tilt: float) -> str:
    """Why the moves of the hand a cable leaves cannot start from home ("" if they
    can): every move of that hand keeps the exit within ``max_tilt`` of the vertical."""
    end = world.cable_end
    if end.on_tool:
        return ""
    tilt = exit_tilt(world, world.home, np.eye(4))
    if tilt <= max_tilt + 1e-9:
        return ""
    return (f"the cable leaves {end.arm} {math.degrees(tilt):.1f} deg from the vertical at "
            f"the home pose, and every move of that hand keeps it within "
            f"{math.degrees(max_tilt):.0f} deg: give robots.master.home a pose with the "
            "exit upright")


def upright_poses(world: World, poses: list[ToolPose], limits: CarryLimits) -> list[ToolPose]:
    """The poses whose cable exit axis keeps the carry limits (within
    ``limits.max_exit_tilt`` of the vertical or of a lean towards the assistant); all
    of them when the cable leaves a hand, not the tool."""
    if not world.cable_end.on_tool:
        return list(poses)
    q = world.home  # the tool's exit does not depend on the robots
    toward = world.toward_assistant()
    return [p for p in poses
            if exit_off_limits(world.attach_frame(q, p.T_world_tool)[:3, 2], toward,
                               limits.assist_lean) <= limits.max_exit_tilt + 1e-9]
