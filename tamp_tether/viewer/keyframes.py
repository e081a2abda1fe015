"""A keyframe strip of a plan file (one PNG, one picture per action), for reports.

Each picture shows the workcell at the end of one action: the robots' collision
boxes, the table, the tool, the slider and the cable, drawn with matplotlib.
"""

from __future__ import annotations

import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from tamp_tether.export.atomic import write_atomically
from tamp_tether.export.planread import index_at, joint_table
from tamp_tether.scenario.schema import Scenario
from tamp_tether.world.world import build_world

_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def _box_faces(half, T):
    c = np.array([(x, y, z) for x in (-half[0], half[0]) for y in (-half[1], half[1])
                  for z in (-half[2], half[2])])
    w = (T[:3, :3] @ c.T).T + T[:3, 3]
    return [w[list(f)] for f in _FACES]


def _faces(geom, T):
    if isinstance(geom, coal.Box):
        return _box_faces(np.asarray(geom.halfSide), T)
    if isinstance(geom, (coal.Cylinder, coal.Capsule)):
        r = geom.radius
        return _box_faces((r, r, geom.halfLength + (r if isinstance(geom, coal.Capsule) else 0)),
                          T)
    return []


def write_keyframes(scenario: Scenario, plan: dict, path: str | Path, cols: int = 3) -> Path:
    """Write the strip atomically; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    world = build_world(scenario)
    kin = world.kin
    model, gmodel = kin.model, world.collision.geom_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    t_all, Q, _, _ = joint_table(plan, kin.joint_names)  # the plan's q(t)
    samples = plan["samples"]
    s_times = np.array([s["time"] for s in samples])
    actions = plan["actions"]
    rows = math.ceil(len(actions) / cols)
    fig = plt.figure(figsize=(4.5 * cols, 4.5 * rows), dpi=100)
    for n, act in enumerate(actions):
        t = act["end_time"]
        q = Q[int(np.clip(np.searchsorted(t_all, t), 0, len(t_all) - 1))]
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        smp = samples[index_at(s_times, t)]
        ax = fig.add_subplot(rows, cols, n + 1, projection="3d")
        polys, colors = [], []
        for i, go in enumerate(gmodel.geometryObjects):
            root = go.name.split("/")[0]
            if root in ("tool", "slider", "cable", "probe"):
                continue
            f = _faces(go.geometry, gdata.oMg[i].homogeneous)
            polys += f
            colors += [{"master": "#8899aa", "assistant": "#aa9988",
                        "obstacle": "#b04a3a"}.get(root, "#c8b68e")] * len(f)
        ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors="none",
                                             alpha=0.45))
        T_tool = np.asarray(smp["T_world_tool"], float)
        tool = [f for s in world.tool.solids for f in _faces(s.geometry, T_tool @ s.T_parent_shape)]
        ax.add_collection3d(Poly3DCollection(tool, facecolors="#222222", edgecolors="none"))
        cable = np.asarray(smp["cable"], float)
        ax.plot(cable[:, 0], cable[:, 1], cable[:, 2], color="#22aa44", linewidth=2)
        ax.set_xlim(-0.1, 1.1)  # the table and the arms over it
        ax.set_ylim(-0.6, 0.6)
        ax.set_zlim(0.7, 1.9)
        ax.view_init(elev=45, azim=-70)
        ax.set_axis_off()
        ax.set_title(f"{act['index']}: {act['description']}\n{t:.1f} s", fontsize=9)
    fig.tight_layout()

    def save(tmp: str) -> None:
        fig.savefig(tmp, format="png")

    try:
        return write_atomically(path, save)
    finally:
        plt.close(fig)
