"""Replay a plan file in an independent collision engine (PyBullet) at fine time steps.

Run: .venv/bin/python benchmarks/replay_pybullet.py SCENARIO PLAN [--step 0.005]
(PyBullet is not one of tamp-tether's dependencies: ``pip install pybullet`` first.)

Nothing of tamp-tether's kinematics or collision model is used: the robots are
the URDF files loaded by PyBullet at the scenario's base poses, moved along the
plan file's joint trajectories (linear between their points), the table and the
obstacles are PyBullet boxes, spheres and cylinders; the link pairs never checked
are read from the robot's SRDF (URDF cylinders are loaded as PyBullet's default
tessellated hulls: on the wrist cylinder they measure about 0.6 mm closer than coal's
exact cylinder, PyBullet's implicit one 0.6 mm farther). At every step it measures,
per class of robot pair, the smallest distance below ``--within``: the two robots'
links, one robot's own links, a robot's link and the table or an obstacle. It prints each class's
smallest distance with its pair and time, and the verdict against the margins the
plan says it kept (``metrics.clearance_margins``): no contact, and every class at
least its margin less 1 mm (the safety issue's target).

What the hands carry moves with them by PyBullet's forward kinematics of the URDF's
TCP links: the tool with the hand holding it (the plan's grasp of that hand, from its
``actions``; where no hand holds it, at the plan sample's pose), the slider box with
the slider hand (``assistant.T_slider_tcp``), and so the cable, a capsule of the
scenario's radius from where it leaves the tool (or a master hand) to the slider's
bottom, and from the slider's top to the gadget's source (the gadget plug-in's
``source`` at PyBullet's hand poses). Classes beyond the robots':
- ``tool``: the tool against the robots' links (the hands holding it, and one closing
  on it or opening from it, left out), the obstacles, and the table while it is held
  in the air (not while it rests, is lifted off or lowered onto it); contact only;
- ``slider``: the slider against the robots' links (its hand left out), the tool, the
  table and the obstacles; contact only;
- ``cable``: the cable beyond its first 6 cm from the tool (its exit zone, as the
  plan's cable class), short of the slider by 5 mm at both slider ends and of the
  source by 1 cm, against the robots' links, the tool, the table and the obstacles;
  the free hand is left out of the second segment while the plan has it on the
  cable (its holds, and the approach onto and depart off the cable). Margin: the
  plan's ``cable`` margin. A capsule's length is rounded down to the millimetre
  about its middle (its shapes are made once per length): its ends move in by at
  most 0.5 mm, inside the left-out ends.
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

from tamp_tether.cable.ends import MARGIN_EXIT, TRIM_SLIDER, TRIM_SOURCE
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
    """Load one robot: (body id, joint name -> index, link index -> link name of the
    links with a shape, disabled link-name pairs from its SRDF, link name -> index of
    every link, the robot model)."""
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
    shaped = {k: v for k, v in links.items() if v in with_shape}
    return body, joints, shaped, disabled, {v: k for k, v in links.items()}, model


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
    """A rotation matrix as PyBullet's quaternion (x, y, z, w), from the largest of its
    four components (exact at half turns too, where the other signs are in R's
    off-diagonal sums, not its differences)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > max(R[0, 0], R[1, 1], R[2, 2]):
        w = math.sqrt(1.0 + t) / 2
        x, y, z = (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), \
            (R[1, 0] - R[0, 1]) / (4 * w)
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        x = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) / 2
        w, y, z = (R[2, 1] - R[1, 2]) / (4 * x), (R[0, 1] + R[1, 0]) / (4 * x), \
            (R[0, 2] + R[2, 0]) / (4 * x)
    elif R[1, 1] >= R[2, 2]:
        y = math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2]) / 2
        w, x, z = (R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), \
            (R[1, 2] + R[2, 1]) / (4 * y)
    else:
        z = math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2]) / 2
        w, x, y = (R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), \
            (R[1, 2] + R[2, 1]) / (4 * z)
    return (float(x), float(y), float(z), float(w))


def _interpolator(tr):
    names = tr["joint_names"]
    t = np.array([p["time_from_start"] for p in tr["points"]], dtype=float)
    q = np.array([p["positions"] for p in tr["points"]], dtype=float)

    def at(time_s: float) -> np.ndarray:
        return np.array([np.interp(time_s, t, q[:, j]) for j in range(q.shape[1])])

    return names, at, float(t[-1])


def _trim(p0, p1, a: float, b: float):
    """The segment p0 -> p1 without its first ``a`` and last ``b`` [m] (None: nothing left)."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    if length <= a + b + 1e-3:
        return None
    u = d / length
    return p0 + a * u, p1 - b * u


def _times(plan: dict, free_arm: str | None):
    """From the plan's actions: the master's segments (start, end, holders, arm, kind)
    in time order,
    the grasp events (start, arm, grasp) and the intervals with the free hand on the
    cable (each hold, and the approach onto and the depart off the cable)."""
    segs, grasps, touching, start = [], [], [], None
    for a in plan["actions"]:
        if a["kind"] == "pick":
            grasps.append((a["start_time"], a["arm"], a["grasp"]))
        elif a["kind"] in ("regrasp", "handover"):
            grasps.append((a["start_time"], a["to_arm"], a["grasp"]))
        for sg in a["segments"]:
            if sg["arm"].startswith("master."):
                segs.append((sg["start_time"], sg["end_time"], tuple(sorted(sg["holding"])),
                             sg["arm"], sg["kind"]))
            elif sg["arm"] == free_arm and sg["kind"] in ("approach", "depart"):
                touching.append((sg["start_time"], sg["end_time"]))
        if a["kind"] == "cable_hold":
            start = a["end_time"]
        elif a["kind"] == "cable_release" and start is not None:
            touching.append((start, a["start_time"]))
            start = None
    if start is not None:
        touching.append((start, math.inf))
    return sorted(segs), sorted(grasps), touching


class _Capsules:
    """Capsule bodies of the cable's radius, one per slot and length in millimetres."""

    def __init__(self, pb, radius: float) -> None:
        self.pb, self.radius, self.bodies = pb, radius, {}

    def place(self, slot: int, p0, p1) -> int:
        pb = self.pb
        d = p1 - p0
        length = float(np.linalg.norm(d))
        mm = math.floor(length * 1000.0)
        key = (slot, mm)
        if key not in self.bodies:
            shape = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=self.radius,
                                            height=mm / 1000.0)
            self.bodies[key] = pb.createMultiBody(0, shape, basePosition=[0, 0, 100 + slot])
        z = d / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        body = self.bodies[key]
        pb.resetBasePositionAndOrientation(body, ((p0 + p1) / 2).tolist(), _quat(pb, R))
        return body


def replay(scenario_path: str, plan_path: str, step: float, within: float) -> int:
    import pybullet as pb

    from tamp_tether.gadgets.registry import scenario_gadget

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
               for c in (*CLASSES, "cable")}
    assistant = plan.get("assistant")
    slider_arm = assistant["slider_arm"] if assistant else None
    free_arm = assistant["free_arm"] if assistant else None

    def link_of(arm: str, what: str) -> tuple[int, int]:
        """(body, link index) of arm's (``master.rarm`` …) TCP or hand link."""
        role, side = arm.split(".")
        body, _, _, _, index, model = robots[role]
        info = model.arms[side]
        return body, index[info.tcp if what == "tcp" else info.hand_link]

    def tcp(arm: str) -> np.ndarray:
        body, link = link_of(arm, "tcp")
        st = pb.getLinkState(body, link, computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        T[:3, 3] = st[4]
        return T

    # candidate pairs: (class, body a, link a, body b, link b, description)
    pairs = []
    roles = list(robots)
    links = []  # every robot link with a shape: (role, body, link index, name)
    for i, ra in enumerate(roles):
        ba, _, la, dis, _, _ = robots[ra]
        links += [(ra, ba, ia, na) for ia, na in la.items()]
        names = sorted(la.items())
        for x, (ia, na) in enumerate(names):
            for ib, nb in names[x + 1:]:
                if frozenset((na, nb)) not in dis:
                    pairs.append(("robot_self", ba, ia, ba, ib, f"{ra}/{na} – {ra}/{nb}"))
            for body, en in env:
                pairs.append(("robot_environment", ba, ia, body, -1, f"{ra}/{na} – {en}"))
        for rb in roles[i + 1:]:
            bb, _, lb, _, _, _ = robots[rb]
            for ia, na in la.items():
                for ib, nb in lb.items():
                    pairs.append(("robot_robot", ba, ia, bb, ib, f"{ra}/{na} – {rb}/{nb}"))
    obstacles = [(body, en) for body, en in env if en != "table"]
    # the tool: one body per shape, carried by the holding hand or at the sample's pose
    tool = []
    for o in sc.tool.shapes:
        shape = _shape(pb, o)
        if shape is None:
            print(f"note: tool shape {o.name or o.shape} not replayed", file=sys.stderr)
            continue
        tool.append((pb.createMultiBody(0, shape), _pose(pb, o.pose.xyz, o.pose.rpy)))
    T_tcp_tool = {g["index"]: np.linalg.inv(np.asarray(g["T_tool_tcp"], float))
                  for g in plan["grasps"]}
    segs, grasp_events, touching = _times(plan, free_arm)
    seg_t = np.array([sg[0] for sg in segs])
    samples = plan["samples"]
    s_times = np.array([smp["time"] for smp in samples], dtype=float)
    tool_pairs = [(tb, body, ia, f"tool – {role}/{na}")
                  for tb, _ in tool for role, body, ia, na in links]
    tool_pairs += [(tb, body, -1, f"tool – {en}") for tb, _ in tool for body, en in obstacles]
    table_pairs = [(tb, body, -1, "tool – table") for tb, _ in tool for body, en in env
                   if en == "table"]
    # the slider and the cable
    slider = None
    slider_pairs, cable_targets = [], []
    gadget, cable_end, caps = None, None, None
    if assistant:
        b = sc.cable.slider.offset
        T_tcp_slider = np.linalg.inv(np.asarray(assistant["T_slider_tcp"], float))
        T_slider_box = np.eye(4)
        T_slider_box[2, 3] = b / 2
        shape = pb.createCollisionShape(pb.GEOM_BOX,
                                        halfExtents=[e / 2 for e in sc.cable.slider.size])
        slider = pb.createMultiBody(0, shape)
        s_body, s_hand = link_of(slider_arm, "hand")
        slider_pairs = [(slider, body, ia, f"slider – {role}/{na}")
                        for role, body, ia, na in links if (body, ia) != (s_body, s_hand)]
        slider_pairs += [(slider, tb, -1, "slider – tool") for tb, _ in tool]
        slider_pairs += [(slider, body, -1, f"slider – {en}") for body, en in env]
        f_hand = link_of(free_arm, "hand") if free_arm else None
        cable_targets = [(body, ia, f"{role}/{na}") for role, body, ia, na in links]
        cable_targets += [(tb, -1, "tool") for tb, _ in tool]
        cable_targets += [(body, -1, en) for body, en in env]
        gadget = scenario_gadget(sc)
        hand = sc.cable.hand
        if hand is not None:
            cable_end = (f"master.{hand.arm}", _pose(pb, hand.attach.xyz, hand.attach.rpy))
        else:
            a = sc.tool.cable_attach
            cable_end = (None, _pose(pb, a.xyz, a.rpy))
        caps = _Capsules(pb, sc.cable.radius)
    assistant_arms = [f"assistant.{side}" for side in robots["assistant"][5].arms] \
        if "assistant" in robots else []

    def tool_pose(t: float, smp: dict) -> tuple[np.ndarray, tuple[str, ...], bool]:
        """The tool's pose at t, the master hands touching it (those holding it and one
        closing on or opening from it: its approach or depart) and whether it is in the
        air (held, and not being lifted off or lowered onto the table)."""
        k = int(np.searchsorted(seg_t, t + 1e-9, side="right")) - 1
        holders, touching_tool, kind = (), (), ""
        if k >= 0:
            _, end, holders, arm, kind = segs[k]
            touching_tool = holders
            if kind in ("approach", "depart") and t <= end + 1e-9:
                touching_tool = (*holders, arm)
        if holders:
            arm = holders[0]
            g = [gr for t0, a, gr in grasp_events if a == arm and t0 <= t + 1e-9]
            if g:
                return (tcp(arm) @ T_tcp_tool[g[-1]], touching_tool,
                        kind not in ("lift", "lower"))
        return np.asarray(smp["T_world_tool"], dtype=float), touching_tool, False

    def pose_robots(t: float) -> None:
        for role, (names, at, _) in trajectories.items():
            body, joints, _, _, _, _ = robots[role]
            for name, v in zip(names, at(t), strict=True):
                pb.resetJointState(body, joints[name], float(v))

    def polyline(t: float, T_tool: np.ndarray) -> list[np.ndarray]:
        """The cable's points at t: attach, slider bottom and top, source."""
        T_slider = tcp(slider_arm) @ T_tcp_slider
        bottom = T_slider[:3, 3]
        arm, T_end = cable_end
        att = ((tcp(arm) if arm else T_tool) @ T_end)[:3, 3]
        source = np.asarray(gadget.source({a: tcp(a) for a in assistant_arms}), float)
        return [att, bottom, bottom + b * T_slider[:3, 2], source]

    # the plan's samples against the replay at their times: the tool, the cable's points
    worst = (0.0, 0.0, -1)  # tool [m], cable [m], the sample
    e_turn = 0.0  # the tool's largest turn from the plan's [rad]
    for i, smp in enumerate(samples):
        pose_robots(smp["time"])
        T_tool, _, _ = tool_pose(smp["time"], smp)
        T_plan = np.asarray(smp["T_world_tool"], dtype=float)
        e_tool = float(np.linalg.norm(T_tool[:3, 3] - T_plan[:3, 3]))
        cos = (np.trace(T_tool[:3, :3].T @ T_plan[:3, :3]) - 1.0) / 2.0
        e_turn = max(e_turn, math.acos(min(1.0, max(-1.0, cos))))
        e_cable = 0.0
        if assistant:
            e_cable = max(float(np.linalg.norm(a - np.asarray(c, float)))
                          for a, c in zip(polyline(smp["time"], T_tool), smp["cable"], strict=True))
        if max(e_tool, e_cable) > max(worst[:2]):
            worst = (e_tool, e_cable, i)

    best = {c: (math.inf, "", 0.0) for c in (*CLASSES, "tool", "slider", "cable")}
    contacts = 0
    n = math.floor(duration / step) + 1
    t0 = time.perf_counter()
    for k in range(n):
        t = min(k * step, duration)
        pose_robots(t)
        boxes = {}

        def box(body, link, boxes=boxes):
            key = (body, link)
            if key not in boxes:
                lo, hi = pb.getAABB(body, link)
                boxes[key] = (np.array(lo), np.array(hi))
            return boxes[key]

        smp = samples[max(0, int(np.searchsorted(s_times, t, side="right")) - 1)]
        T_tool, holders, in_air = tool_pose(t, smp)
        for tb, T_shape in tool:
            T = T_tool @ T_shape
            pb.resetBasePositionAndOrientation(tb, T[:3, 3].tolist(), _quat(pb, T[:3, :3]))
        # the hands holding the tool, closing on it or opening from it touch it: their
        # links are left out
        held = {link_of(h, "hand") for h in holders}
        checks = [*pairs, *(("tool", tb, -1, body, ia, what)
                            for tb, body, ia, what in tool_pairs if (body, ia) not in held)]
        if in_air:  # (resting, being lifted or lowered, it touches the table)
            checks += [("tool", tb, -1, body, ia, what) for tb, body, ia, what in table_pairs]
        if slider is not None:
            T = tcp(slider_arm) @ T_tcp_slider @ T_slider_box
            pb.resetBasePositionAndOrientation(slider, T[:3, 3].tolist(), _quat(pb, T[:3, :3]))
            checks += [("slider", sb, -1, body, ia, what)
                       for sb, body, ia, what in slider_pairs]
            att, bottom, top, source = polyline(t, T_tool)
            on_cable = any(a - 1e-9 <= t <= e + 1e-9 for a, e in touching)
            for slot, seg in enumerate((_trim(att, bottom, MARGIN_EXIT, TRIM_SLIDER),
                                        _trim(top, source, TRIM_SLIDER, TRIM_SOURCE))):
                if seg is None:
                    continue
                cb = caps.place(slot, *seg)
                checks += [("cable", cb, -1, body, ia, f"cable/{slot} – {what}")
                           for body, ia, what in cable_targets
                           if not (slot == 1 and on_cable and (body, ia) == f_hand)]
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
    e_tool, e_cable, i = worst
    cable_line = f", the cable's points within {e_cable * 1000:.2f} mm" if assistant else ""
    where = f" (largest at sample record {i}, t = {samples[i]['time']:.3f} s)" if i >= 0 else ""
    print(f"the plan's {len(samples)} samples against the replay at their times: the tool "
          f"within {e_tool * 1000:.2f} mm and {e_turn * 1000:.2f} mrad{cable_line}{where}")
    ok = contacts == 0
    shown = (*CLASSES, "tool", *(("slider", "cable") if assistant else ()))
    for cls in shown:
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
