"""Replay a plan file in an independent collision engine (PyBullet) at fine time steps.

Run: .venv/bin/python benchmarks/replay_pybullet.py SCENARIO PLAN [--step 0.005]
(PyBullet is not one of tamp-tether's dependencies: ``pip install pybullet`` first.)

Nothing of tamp-tether's kinematics or collision model is used: the robots are
the URDF files loaded by PyBullet at the scenario's base poses, moved along the
plan file's joint trajectories (linear between their points), the table and the
obstacles are PyBullet boxes, spheres and cylinders; the link pairs never checked
are read from the robot's SRDF. At every step it measures, per class of robot
pair, the smallest distance below ``--within``: the two robots' links, one robot's
own links, a robot's link and the table or an obstacle. It prints each class's
smallest distance with its pair and time, and the verdict against the margins the
plan says it kept (``metrics.clearance_margins``): no contact, and every class at
least its margin less 1 mm (the safety issue's target).

The tool is replayed too, at the pose of the plan's sample at each step, against the
robots' links (the hands holding it left out; no margin, contact only). Not
replayed yet: the tool against the table (it rests there), the slider and the
cable (a capsule of changing length).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from tamp_tether.scenario import load_scenario
from tamp_tether.world.robot_model import load_robot_model

CLASSES = ("robot_robot", "robot_self", "robot_environment")
#: the target: each class at least its margin less this much [m]
SLACK = 0.001


@contextlib.contextmanager
def _quiet():
    """Standard output of the C library silenced."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def _robot(pb, spec):
    """Load one robot: (body id, joint name -> index, link index -> link name,
    disabled link-name pairs from its SRDF)."""
    model = load_robot_model(spec.model, spec.end_effector)
    pos = spec.base.xyz
    orn = pb.getQuaternionFromEuler(spec.base.rpy)
    with _quiet():  # Bullet prints a warning per link without inertia
        body = pb.loadURDF(str(model.urdf_path), pos, orn, useFixedBase=True)
    root = ET.parse(model.urdf_path).getroot()
    kids = {j.find("child").get("link") for j in root.findall("joint")}
    joints = {}
    links = {-1: next(lk.get("name") for lk in root.findall("link")
                      if lk.get("name") not in kids)}  # the base link: no joint's child
    for j in range(pb.getNumJoints(body)):
        info = pb.getJointInfo(body, j)
        joints[info[1].decode()] = j
        links[j] = info[12].decode()
    disabled = set()
    if model.srdf_path is not None:
        for d in ET.parse(model.srdf_path).getroot().findall("disable_collisions"):
            disabled.add(frozenset((d.get("link1"), d.get("link2"))))
    with_shape = {lk.get("name") for lk in root.findall("link") if lk.find("collision") is not None}
    return body, joints, {k: v for k, v in links.items() if v in with_shape}, disabled


def _environment(pb, sc):
    """The table and the obstacles: [(body id, name)]."""
    out = []
    t = sc.workcell.table
    half = [s / 2 for s in t.size]
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half)
    out.append((pb.createMultiBody(0, shape, basePosition=[t.center[0], t.center[1],
                                                             t.top - half[2]]), "table"))
    for i, o in enumerate(sc.workcell.obstacles):
        shape = _shape(pb, o)
        if shape is None:
            print(f"note: obstacle {o.name or i} ({o.shape}) not replayed", file=sys.stderr)
            continue
        body = pb.createMultiBody(0, shape, basePosition=o.pose.xyz,
                                  baseOrientation=pb.getQuaternionFromEuler(o.pose.rpy))
        out.append((body, f"obstacle/{o.name or i}"))
    return out


def _shape(pb, o):
    """A PyBullet collision shape of a scenario shape (None: a kind not replayed)."""
    if o.shape == "box":
        return pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[s / 2 for s in o.size])
    if o.shape == "sphere":
        return pb.createCollisionShape(pb.GEOM_SPHERE, radius=o.radius)
    if o.shape in ("cylinder", "capsule"):
        kind = pb.GEOM_CYLINDER if o.shape == "cylinder" else pb.GEOM_CAPSULE
        return pb.createCollisionShape(kind, radius=o.radius, height=o.length)
    return None


def _pose(pb, xyz, rpy) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(pb.getQuaternionFromEuler(rpy))).reshape(3, 3)
    T[:3, 3] = xyz
    return T


def _quat(pb, R: np.ndarray):
    """A rotation matrix as PyBullet's quaternion (x, y, z, w)."""
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return (x, y, z, w)


def _interpolator(tr):
    names = tr["joint_names"]
    t = np.array([p["time_from_start"] for p in tr["points"]], dtype=float)
    q = np.array([p["positions"] for p in tr["points"]], dtype=float)

    def at(time_s: float) -> np.ndarray:
        return np.array([np.interp(time_s, t, q[:, j]) for j in range(q.shape[1])])

    return names, at, float(t[-1])


def replay(scenario_path: str, plan_path: str, step: float, within: float) -> int:
    import pybullet as pb

    sc = load_scenario(scenario_path)
    plan = json.loads(Path(plan_path).read_text())
    pb.connect(pb.DIRECT)
    robots = {}
    for role in ("master", "assistant"):
        spec = getattr(sc.robots, role)
        if spec is not None:
            robots[role] = _robot(pb, spec)
    env = _environment(pb, sc)
    trajectories = {role: _interpolator(plan["trajectories"][role]) for role in robots
                    if role in plan["trajectories"]}
    duration = max(end for _, _, end in trajectories.values())
    margins = {c: float((plan["metrics"].get("clearance_margins") or {}).get(c) or 0.0)
               for c in CLASSES}
    # candidate pairs: (class, body a, link a, body b, link b, description)
    pairs = []
    roles = list(robots)
    for i, ra in enumerate(roles):
        ba, _, la, dis = robots[ra]
        names = sorted(la.items())
        for x, (ia, na) in enumerate(names):
            for ib, nb in names[x + 1:]:
                if frozenset((na, nb)) not in dis:
                    pairs.append(("robot_self", ba, ia, ba, ib, f"{ra}/{na} – {ra}/{nb}"))
            for body, en in env:
                pairs.append(("robot_environment", ba, ia, body, -1, f"{ra}/{na} – {en}"))
        for rb in roles[i + 1:]:
            bb, _, lb, _ = robots[rb]
            for ia, na in la.items():
                for ib, nb in lb.items():
                    pairs.append(("robot_robot", ba, ia, bb, ib, f"{ra}/{na} – {rb}/{nb}"))
    # the tool: one body per shape, placed at every step by the plan's samples
    tool = []
    for o in sc.tool.shapes:
        shape = _shape(pb, o)
        if shape is None:
            print(f"note: tool shape {o.name or o.shape} not replayed", file=sys.stderr)
            continue
        tool.append((pb.createMultiBody(0, shape), _pose(pb, o.pose.xyz, o.pose.rpy)))
    samples = plan["samples"]
    s_times = np.array([smp["time"] for smp in samples], dtype=float)
    tool_pairs = [(role, tb, body, ia, na, f"tool – {role}/{na}")
                  for tb, _ in tool for role, (body, _, la, _) in robots.items()
                  for ia, na in la.items()]
    best = {c: (math.inf, "", 0.0) for c in (*CLASSES, "tool")}
    contacts = 0
    n = math.floor(duration / step) + 1
    t0 = time.perf_counter()
    for k in range(n):
        t = min(k * step, duration)
        for role, (names, at, _) in trajectories.items():
            body, joints, _, _ = robots[role]
            for name, v in zip(names, at(t), strict=True):
                pb.resetJointState(body, joints[name], float(v))
        boxes = {}

        def box(body, link, boxes=boxes):
            key = (body, link)
            if key not in boxes:
                lo, hi = pb.getAABB(body, link)
                boxes[key] = (np.array(lo), np.array(hi))
            return boxes[key]

        smp = samples[max(0, int(np.searchsorted(s_times, t, side="right")) - 1)]
        T_tool = np.asarray(smp["T_world_tool"], dtype=float)
        for tb, T_shape in tool:
            T = T_tool @ T_shape
            pb.resetBasePositionAndOrientation(tb, T[:3, 3].tolist(), _quat(pb, T[:3, :3]))
        # the hands holding the tool touch it: their links are left out
        held = {(role, f"{arm}_hand") for role, arm in
                (h.split(".") for h in smp["holders"])}
        checks = [*pairs, *(("tool", tb, -1, body, ia, what)
                            for role, tb, body, ia, link, what in tool_pairs
                            if (role, link) not in held)]
        for cls, ba, ia, bb, ib, what in checks:
            (lo_a, hi_a), (lo_b, hi_b) = box(ba, ia), box(bb, ib)
            gap = np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a))
            if float(np.linalg.norm(gap)) >= within:
                continue
            pts = pb.getClosestPoints(ba, bb, within, ia, ib)
            if not pts:
                continue
            d = min(p[8] for p in pts)
            if d <= 0.0:
                contacts += 1
            if d < best[cls][0]:
                best[cls] = (d, what, t)
    wall = time.perf_counter() - t0
    print(f"replayed {n} steps of {step * 1000:g} ms over {duration:.1f} s in PyBullet "
          f"({len(pairs)} link pairs, {wall:.1f} s)")
    ok = contacts == 0
    for cls in (*CLASSES, "tool"):
        d, what, t = best[cls]
        need = margins.get(cls, 0.0) - SLACK
        if math.isinf(d):
            line = f"≥ {within * 1000:g} mm"
        else:
            line = f"{d * 1000:.2f} mm, {what} at t = {t:.3f} s"
            ok = ok and (d >= need if cls in margins else d > 0.0)
        kept = f"margin {margins[cls] * 1000:g} mm" if cls in margins else "no margin"
        print(f"  {cls}: {line} ({kept})")
    print(f"contacts: {contacts}; {'PASS' if ok else 'FAIL'}: no contact and every class "
          f"at least its margin less {SLACK * 1000:g} mm")
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("plan")
    ap.add_argument("--step", type=float, default=0.005, help="time step [s]")
    ap.add_argument("--within", type=float, default=0.02,
                    help="distances are measured below this [m]")
    args = ap.parse_args()
    return replay(args.scenario, args.plan, args.step, args.within)


if __name__ == "__main__":
    raise SystemExit(main())
