"""Write the NEXTAGE-class URDFs of this folder from the facts in its README.

Run ``python robots/nextage/make_urdf.py`` after changing a number here; the
test suite checks that the committed ``robot.urdf`` and ``robot_suction.urdf``
are what this script writes. The left arm is described once; the right arm is
its mirror image (y negated, J0 roll sign flipped, J3 limits mirrored).

Units: m, rad, kg. Velocity limits [rad/s] are realistic values for this
class of robot, not the 0.5 rad/s placeholders of the public URDF; the
``acceleration`` attribute of ``<limit>`` [rad/s^2] is ours (URDF parsers
ignore it; tamp-tether reads it).
"""

from __future__ import annotations

import math
from pathlib import Path

DEG = math.pi / 180.0
HERE = Path(__file__).resolve().parent

# name, parent link, child link, xyz, rpy, axis, (lower, upper) [rad], vel, acc, mass
# Arm rows are for the left arm.
TORSO = [
    ("CHEST_JOINT0", "WAIST", "CHEST", (0, 0, 0), (0, 0, 0), (0, 0, 1),
     (-163 * DEG, 163 * DEG), 1.0, 2.0, 3.0),
    ("HEAD_JOINT0", "CHEST", "HEAD0", (0, 0, 0.5695), (0, 0, 0), (0, 0, 1),
     (-70 * DEG, 70 * DEG), 1.5, 3.0, 0.318),
    ("HEAD_JOINT1", "HEAD0", "HEAD1", (0, 0, 0), (0, 0, 0), (0, 1, 0),
     (-20 * DEG, 70 * DEG), 1.5, 3.0, 0.081),
]
LARM = [
    ("JOINT0", "CHEST", "J0", (0, 0.145, 0.370296), (-0.261799, 0, 0), (0, 0, 1),
     (-88 * DEG, 88 * DEG), 1.5, 3.0, 1.326),
    ("JOINT1", "J0", "J1", (0, 0, 0), (0, 0, 0), (0, 1, 0),
     (-140 * DEG, 60 * DEG), 1.5, 3.0, 1.149),
    ("JOINT2", "J1", "J2", (0, 0.095, -0.25), (0, 0, 0), (0, 1, 0),
     (-158 * DEG, 0.0), 1.5, 3.0, 0.578),
    ("JOINT3", "J2", "J3", (-0.03, 0, 0), (0, 0, 0), (0, 0, 1),
     (-105 * DEG, 165 * DEG), 2.5, 5.0, 0.457),
    ("JOINT4", "J3", "J4", (0, 0, -0.235), (0, 0, 0), (0, 1, 0),
     (-100 * DEG, 100 * DEG), 2.5, 5.0, 0.418),
    ("JOINT5", "J4", "J5", (-0.047, 0, -0.09), (0, 0, 0), (1, 0, 0),
     (-163 * DEG, 163 * DEG), 3.0, 6.0, 1.052),
]

# Collision boxes (xmin, xmax, ymin, ymax, zmin, zmax) in each link frame, from the
# README's bounding boxes. The wrist box is shortened to the wrist housing: the end
# effector below replaces the original hand.
#
# The torso is a few tight pieces inside its published bounding boxes, not the boxes
# themselves: those boxes take in the shoulder housings and the stand, so the upper arms
# and elbows lay inside them at the robot's own home pose and their pairs could only be
# left unchecked (the elbow could pass 37 mm into the chest unseen). The pieces leave
# the arms hanging at home 20 mm or more clear; the shoulder housings are the J0 links'
# boxes. WAIST: the stand (the full footprint, up to 0.10 m under the waist joint, below
# the table top of the paper's cell) and the hip column above it. Boxes only: coal's
# distances between curved shapes depend, in the last digits, on the query before
# (GJK's warm start), and the planner's answers must not. CHEST: the body between the
# shoulders.
# HEAD1: the head above the neck joint.
WAIST_STAND = (-0.477, 0.111, -0.294, 0.294, -0.97, -0.10)
WAIST_HIP = (-0.10, 0.04, -0.065, 0.065, -0.10, 0.23)
BOXES = {
    "CHEST": (-0.187, 0.085, -0.10, 0.10, 0.23, 0.554),
    "HEAD1": (-0.155, 0.084, -0.109, 0.109, 0.0, 0.188),
}
ARM_BOXES = {
    "J0": (-0.045, 0.042, -0.039, 0.054, -0.061, 0.095),
    "J1": (-0.081, 0.036, 0.04, 0.19, -0.285, 0.036),
    "J2": (-0.069, 0.035, -0.041, 0.084, -0.153, 0.035),
    "J3": (-0.036, 0.036, -0.036, 0.063, -0.258, -0.14),
    "J4": (-0.041, 0.033, -0.026, 0.071, -0.116, 0.024),
    "J5": (-0.02, 0.038, -0.045, 0.045, -0.045, 0.045),
}

# End effectors, in the J5 frame; the approach axis is the J5 -x axis.
TCP_OFFSET = 0.15  # [m] flange -> tool centre point along the approach axis
JAW_MAX = 0.085  # [m] full opening of the parallel gripper
GRIPPER_BOXES = {
    "palm": (-0.105, -0.02, -0.045, 0.045, -0.035, 0.035),
    "finger_a": (-0.165, -0.105, JAW_MAX / 2, JAW_MAX / 2 + 0.01, -0.011, 0.011),
    "finger_b": (-0.165, -0.105, -JAW_MAX / 2 - 0.01, -JAW_MAX / 2, -0.011, 0.011),
}
# Suction: a stem and a cup, cylinders along the approach axis (x from, x to, radius).
SUCTION_CYLINDERS = {
    "stem": (-0.02, -0.13, 0.018),
    "cup": (-0.13, -TCP_OFFSET, 0.022),
}
# The wrist (J5): a cylinder about the J5 axis (x from, x to, radius: the published
# box's inscribed radius) instead of the box. The real wrist is round; with the box, its
# corners met the forearm (J3) box at a straight wrist (J4 = 0) rolled 45 deg: plans
# passed 0.01 mm from that contact at ordinary wrist rolls, and a top-down suction cup
# could only turn within about +-10 deg of every 90 deg.
WRIST_CYLINDER = (-0.02, 0.038, 0.045)
# TCP axes: z = approach (J5 -x), y = jaw closing axis (J5 y), x = J5 z.
TCP_RPY = (0.0, -math.pi / 2, 0.0)


def _mirror_box(b: tuple[float, ...]) -> tuple[float, ...]:
    return (b[0], b[1], -b[3], -b[2], b[4], b[5])


def _f(v: float) -> str:
    s = f"{v:.9f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _box_xml(b: tuple[float, ...]) -> str:
    c = ((b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2)
    s = (b[1] - b[0], b[3] - b[2], b[5] - b[4])
    return (f'    <collision><origin xyz="{_vec(c)}" rpy="0 0 0"/>'
            f'<geometry><box size="{_vec(s)}"/></geometry></collision>\n')


def _cyl_xml(x0: float, x1: float, r: float) -> str:
    c = ((x0 + x1) / 2, 0.0, 0.0)
    return (f'    <collision><origin xyz="{_vec(c)}" rpy="0 {_f(math.pi / 2)} 0"/>'
            f'<geometry><cylinder radius="{_f(r)}" length="{_f(abs(x1 - x0))}"/>'
            '</geometry></collision>\n')


def _link(name: str, mass: float, collisions: str) -> str:
    inertia = 1e-3 * max(mass, 0.05)
    return (f'  <link name="{name}">\n'
            f'    <inertial><mass value="{_f(mass)}"/><origin xyz="0 0 0"/>'
            f'<inertia ixx="{_f(inertia)}" iyy="{_f(inertia)}" izz="{_f(inertia)}"'
            ' ixy="0" ixz="0" iyz="0"/></inertial>\n'
            f"{collisions}  </link>\n")


def _joint(name, parent, child, xyz, rpy, axis, lim, vel, acc) -> str:
    return (f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parent}"/><child link="{child}"/>\n'
            f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/><axis xyz="{_vec(axis)}"/>\n'
            f'    <limit lower="{_f(lim[0])}" upper="{_f(lim[1])}" velocity="{_f(vel)}"'
            f' acceleration="{_f(acc)}" effort="100"/>\n'
            "  </joint>\n")


def _fixed(name, parent, child, xyz, rpy) -> str:
    return (f'  <joint name="{name}" type="fixed">\n'
            f'    <parent link="{parent}"/><child link="{child}"/>\n'
            f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
            "  </joint>\n")


def _arm(side: str, end_effector: str) -> str:
    left = side == "L"
    p = f"{side}ARM"
    out = []
    for name, parent, child, xyz, rpy, axis, lim, vel, acc, mass in LARM:
        if not left:
            xyz = (xyz[0], -xyz[1], xyz[2])
            rpy = (-rpy[0], rpy[1], rpy[2])
            if name == "JOINT3":
                lim = (-lim[1], -lim[0])
        par = parent if parent == "CHEST" else f"{p}_{parent}"
        box = ARM_BOXES[child] if left else _mirror_box(ARM_BOXES[child])
        geo = _cyl_xml(*WRIST_CYLINDER) if child == "J5" else _box_xml(box)
        out.append(_link(f"{p}_{child}", mass, geo))
        out.append(_joint(f"{p}_{name}", par, f"{p}_{child}", xyz, rpy, axis, lim, vel, acc))
    lo = side.lower()
    if end_effector == "gripper":
        geo = "".join(_box_xml(b) for b in GRIPPER_BOXES.values())
        mass = 0.9
    else:
        geo = "".join(_cyl_xml(*c) for c in SUCTION_CYLINDERS.values())
        mass = 0.3
    out.append(_link(f"{lo}arm_hand", mass, geo))
    out.append(_fixed(f"{p}_HAND_FIXED", f"{p}_J5", f"{lo}arm_hand", (0, 0, 0), (0, 0, 0)))
    out.append(f'  <link name="{lo}arm_tcp"/>\n')
    out.append(_fixed(f"{p}_TCP_FIXED", f"{lo}arm_hand", f"{lo}arm_tcp",
                      (-TCP_OFFSET, 0, 0), TCP_RPY))
    return "".join(out)


def make_urdf(end_effector: str) -> str:
    """Return the URDF text for the robot with ``gripper`` or ``suction`` hands."""
    masses = {"WAIST": 30.0, "CHEST": 3.0, "HEAD0": 0.318, "HEAD1": 0.081}
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by robots/nextage/make_urdf.py; edit that script, not this file. -->\n",
        f'<robot name="nextage_{end_effector}">\n',
        _link("WAIST", masses["WAIST"], _box_xml(WAIST_STAND) + _box_xml(WAIST_HIP)),
    ]
    for name, parent, child, xyz, rpy, axis, lim, vel, acc, mass in TORSO:
        geo = _box_xml(BOXES[child]) if child in BOXES else ""
        parts.append(_link(child, mass, geo))
        parts.append(_joint(name, parent, child, xyz, rpy, axis, lim, vel, acc))
    parts.append(_arm("R", end_effector))
    parts.append(_arm("L", end_effector))
    parts.append("</robot>\n")
    return "".join(parts)


TARGETS = {"robot.urdf": "gripper", "robot_suction.urdf": "suction"}
#: The SRDF written beside each URDF.
SRDF_OF = {"robot.urdf": "robot.srdf", "robot_suction.urdf": "robot_suction.srdf"}
#: Random configurations the allowed-collision matrix is sampled over, and their seed.
ACM_SAMPLES = 10_000
ACM_SEED = 0


def link_pairs(urdf: str, samples: int = ACM_SAMPLES):
    """The robot's collision-carrying links and, per pair of them, what sampling says.

    Returns ``(links, adjacent, hits, n)``: links in URDF order; the set of adjacent
    pairs (joined by a joint, or through links without collision geometry, as MoveIt's
    setup assistant counts them); per non-adjacent pair the number of the ``n`` random
    configurations (uniform within the joint limits, seed :data:`ACM_SEED`) in which
    any of their shapes collide (``n`` = ``samples``).
    """
    import xml.etree.ElementTree as ET

    import numpy as np
    import pinocchio as pin

    from tamp_tether.world.robot_model import adjacent_links  # what the world skips

    model = pin.buildModelFromXML(urdf)
    gm = pin.buildGeomFromUrdfString(model, urdf, pin.COLLISION)
    link_of = [model.frames[go.parentFrame].name for go in gm.geometryObjects]
    root = ET.fromstring(urdf)
    order = [el.get("name") for el in root.findall("link")]
    links = [name for name in order if name in set(link_of)]
    adjacent = {tuple(sorted(pair, key=order.index))
                for pair in adjacent_links(root, set(links))}
    pairs = [(a, b) for i, a in enumerate(links) for b in links[i + 1:]
             if (a, b) not in adjacent]
    index = {pair: k for k, pair in enumerate(pairs)}
    owner = []
    for ga in range(len(link_of)):
        for gb in range(ga + 1, len(link_of)):
            key = tuple(sorted((link_of[ga], link_of[gb]), key=order.index))
            if key in index:
                gm.addCollisionPair(pin.CollisionPair(ga, gb))
                owner.append(index[key])
    owner = np.array(owner)
    data, gd = model.createData(), gm.createData()
    rng = np.random.default_rng(ACM_SEED)
    hits = np.zeros(len(pairs), dtype=int)
    for _ in range(samples):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.computeCollisions(model, data, gm, gd, q, False)
        hit = np.array([r.isCollision() for r in gd.collisionResults], dtype=bool)
        hits += np.bincount(owner[hit], minlength=len(pairs)) > 0
    return links, adjacent, dict(zip(pairs, hits.tolist(), strict=True)), samples


def make_srdf(urdf: str, name: str) -> str:
    """The SRDF of a URDF: the pairs never checked, each with its reason.

    ``Adjacent``: joined by a joint. ``Always``: in collision in every sampled
    configuration. A pair that never collided in the samples stays checked (MoveIt's
    setup assistant disables those too): random samples say little about the
    configurations a plan goes through, and checking a pair that cannot meet costs a
    broad-phase test."""
    links, adjacent, hits, n = link_pairs(urdf)
    always = sorted((p for p, h in hits.items() if h == n), key=lambda p: (
        links.index(p[0]), links.index(p[1])))
    never = sum(1 for h in hits.values() if h == 0)
    out = ['<?xml version="1.0"?>\n',
           "<!-- Generated by robots/nextage/make_urdf.py from the URDF beside it; edit that "
           "script, not this file. -->\n",
           f"<!-- Allowed-collision matrix sampled over {n} random configurations (seed "
           f"{ACM_SEED}): {len(adjacent)} adjacent pairs and {len(always)} always in "
           f"collision are disabled; {len(hits) - len(always)} non-adjacent pairs stay "
           f"checked, {never} of them never in collision in the samples. -->\n",
           f'<robot name="{name}">\n']
    for reason, pairs in (("Adjacent", sorted(adjacent, key=lambda p: (
            links.index(p[0]), links.index(p[1])))), ("Always", always)):
        out += [f'  <disable_collisions link1="{a}" link2="{b}" reason="{reason}"/>\n'
                for a, b in pairs]
    out.append("</robot>\n")
    return "".join(out)


def main() -> None:
    for fname, ee in TARGETS.items():
        urdf = make_urdf(ee)
        (HERE / fname).write_text(urdf)
        print(f"wrote {HERE / fname}")
        (HERE / SRDF_OF[fname]).write_text(make_srdf(urdf, f"nextage_{ee}"))
        print(f"wrote {HERE / SRDF_OF[fname]}")


if __name__ == "__main__":
    main()
