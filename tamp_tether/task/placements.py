"""Stable resting poses of the tool on the table, and handover poses in the air.

A stable face is a facet of the tool's convex hull such that the centre of
mass projects inside it by at least ``margin`` and the tool would have to tip by
at least ``min_tip_angle`` to fall over that edge. Placements are stable faces
instantiated at a grid of table spots and yaw angles (scenario
``planner.regrasp``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4, axis_angle, hull_2d, rpy_matrix
from tamp_tether.scenario.schema import RegraspSpec, Scenario
from tamp_tether.world.world import Tool, World


@dataclass(frozen=True)
class StableFace:
    """Attributes:
    normal: Outward facet normal in the tool frame (points down when resting).
    R_rest: Rotation of the tool resting on this face with yaw 0 (R_rest @ normal = -z).
    height: Height of the tool origin above the support plane [m].
    margin: Distance from the projected centre of mass to the nearest facet edge [m].
    """

    normal: NDArray[np.float64]
    R_rest: NDArray[np.float64]
    height: float
    margin: float


@dataclass(frozen=True)
class ToolPose:
    """A named tool pose a node of the regrasp graph can use.

    Attributes:
        name: ``start``, ``goal3``, ``place/12``, ``handover/4``...
        T_world_tool: The pose.
        kind: ``table`` (resting on the table) or ``air`` (held for a handover).
    """

    name: str
    T_world_tool: Mat4
    kind: str


def _rotation_to_down(n: np.ndarray) -> np.ndarray:
    """Smallest rotation taking unit vector n to -z."""
    target = np.array([0.0, 0.0, -1.0])
    v = np.cross(n, target)
    c = float(np.dot(n, target))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else rpy_matrix((math.pi, 0.0, 0.0))
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k * (1.0 / (1.0 + c))


def stable_faces(tool: Tool, spec: RegraspSpec) -> list[StableFace]:
    """The tool's stable resting faces, most stable first."""
    pts = coal.StdVec_Vec3s()
    for p in tool.hull_points:
        pts.append(np.asarray(p, float))
    hull = coal.Convex.convexHull(pts, True, None)
    verts = np.array([hull.points(i) for i in range(hull.num_points)])
    normals: list[np.ndarray] = []
    for i in range(hull.num_normals_and_offsets):
        n = np.asarray(hull.normal(i), float)
        if not any(np.dot(n, m) > 1 - 1e-9 for m in normals):
            normals.append(n)
    faces = []
    for n in normals:
        d = float(np.max(verts @ n))
        on = verts[np.abs(verts @ n - d) < 1e-7]
        if len(on) < 3:
            continue
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        poly = hull_2d(np.c_[on @ u, on @ v])
        c = np.array([tool.com @ u, tool.com @ v])
        h = d - float(tool.com @ n)  # com height above the support plane
        dists = []
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            e = b - a
            # inward distance (counter-clockwise polygon: inside is on the left)
            dists.append(float((e[0] * (c[1] - a[1]) - e[1] * (c[0] - a[0])) / np.linalg.norm(e)))
        margin = min(dists)
        if margin < spec.stability_margin or math.atan2(margin, h) < spec.min_tip_angle:
            continue
        faces.append(StableFace(n, _rotation_to_down(n), d, margin))
    faces.sort(key=lambda f: -f.margin / max(f.height, 1e-9))
    return faces


def task_poses(sc: Scenario) -> list[ToolPose]:
    """The scenario's named poses (start and goals) as table poses of the graph."""
    return [ToolPose(n, sc.tool_pose(n), "table") for n in sc.task.poses]


def table_placements(world: World, spec: RegraspSpec) -> list[ToolPose]:
    """Intermediate placements: stable faces x table spots x yaws (deterministic order)."""
    out = []
    top = world.table.top
    for fi, face in enumerate(stable_faces(world.tool, spec)):
        for x in spec.spots_x:
            for y in spec.spots_y:
                for yaw in spec.yaws:
                    T = np.eye(4)
                    T[:3, :3] = rpy_matrix((0.0, 0.0, yaw)) @ face.R_rest
                    T[:3, 3] = (x, y, top + face.height)
                    out.append(ToolPose(f"place/{fi}/{len(out)}", T, "table"))
    return out


#: Tool roll-pitch-yaw at the handover positions when the cable leaves a hand (the
#: tool's orientation does not steer the cable then): four rolls, two pitches, two yaws.
HAND_CABLE_ORIENTATIONS = tuple((r * math.pi / 2, p * math.pi / 2, y * math.pi / 2)
                                for y in (1, -1) for p in (0, 1) for r in range(4))


def handover_positions(world: World, spec: RegraspSpec) -> list[NDArray[np.float64]]:
    """Where handovers happen [m, world]: ``spec.handover_positions`` when given, else
    ``spec.handover_offsets`` from the midpoint of the master arms' shoulders (their
    first joints at home) in the master base's axes, so they follow the robot."""
    if spec.handover_positions is not None:
        return [np.asarray(p, float) for p in spec.handover_positions]
    kin = world.kin
    arms = world.arms_of("master")
    mid = np.mean([kin.frame_pose(world.home, kin.arms[a].joints[0])[:3, 3] for a in arms],
                  axis=0)
    R = world.scenario.robots.master.base.matrix()[:3, :3]
    return [mid + R @ np.asarray(o, float) for o in spec.handover_offsets]


def handover_poses(world: World, spec: RegraspSpec) -> list[ToolPose]:
    """Tool poses in the air in front of the master for handovers: every position of
    :func:`handover_positions` with every orientation. With the cable on the tool the
    orientations turn its exit axis from the vertical towards the assistant by each
    of ``handover_exit_leans`` and the tool about that axis by each of
    ``handover_spins`` (the tool centre at the position); else (or when given) the
    ``handover_orientations``."""
    rots: list[NDArray[np.float64]] = []
    if spec.handover_orientations is not None or not world.cable_end.on_tool:
        rots = [rpy_matrix(rpy) for rpy in (spec.handover_orientations
                                             or HAND_CABLE_ORIENTATIONS)]
    else:
        toward = world.toward_assistant()
        axis = np.cross(np.array([0.0, 0.0, 1.0]), toward)  # tilting about it leans z on
        R_tool_attach = world.cable_end.T[:3, :3]
        for lean in spec.handover_exit_leans:
            for spin in spec.handover_spins:
                R_world_attach = axis_angle(axis, lean) @ axis_angle((0, 0, 1), spin)
                rots.append(R_world_attach @ R_tool_attach.T)
    out = []
    for p in handover_positions(world, spec):
        for R in rots:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            out.append(ToolPose(f"handover/{len(out)}", T, "air"))
    return out
