"""One Pinocchio model of every robot in the scenario.

Each robot's URDF is copied under a prefix (``master/``, ``assistant/``) and
fixed to a common ``world`` link at its base pose, so joints and frames are
named ``master/RARM_JOINT0``, ``assistant/larm_tcp``. Configurations are full
``q`` vectors of this model (all joints revolute: nq == nv), passed explicitly;
the Pinocchio ``Data`` is private to this module.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tamp_tether.errors import RobotModelError
from tamp_tether.geometry import Mat4, matrix_rpy
from tamp_tether.world.robot_model import RobotModel

Q = NDArray[np.float64]


@dataclass(frozen=True)
class Arm:
    """One arm of one robot inside the combined model.

    Attributes:
        name: ``<robot>.<side>``, e.g. ``master.rarm``.
        robot: ``master`` or ``assistant``.
        side: ``rarm`` or ``larm``.
        joints: Full joint names in the combined model.
        q_index: Indices of those joints in ``q``.
        tcp_frame: Full name of the tool-centre-point frame.
        hand_link: Full name of the end-effector link (its collision shapes are "the hand").
        end_effector: ``gripper`` or ``suction``.
        lower, upper: Joint position limits [rad].
        velocity: Joint velocity limits [rad/s].
        acceleration: Joint acceleration limits [rad/s^2].
    """

    name: str
    robot: str
    side: str
    joints: tuple[str, ...]
    q_index: NDArray[np.int64]
    tcp_frame: str
    hand_link: str
    end_effector: str
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]


def _prefixed(root: ET.Element, prefix: str) -> list[ET.Element]:
    """Copies of the links and joints of a URDF with every name prefixed."""
    out = []
    for el in root:
        if el.tag not in ("link", "joint"):
            continue
        e = copy.deepcopy(el)
        e.set("name", prefix + e.get("name", ""))
        for tag in ("parent", "child"):
            sub = e.find(tag)
            if sub is not None:
                sub.set("link", prefix + sub.get("link", ""))
        for mimic in e.iter("mimic"):
            mimic.set("joint", prefix + mimic.get("joint", ""))
        out.append(e)
    return out


def compose_urdf(robots: dict[str, tuple[RobotModel, Mat4]]) -> str:
    """One URDF text holding every robot under its role prefix at its base pose."""
    top = ET.Element("robot", name="tamp_tether_workcell")
    ET.SubElement(top, "link", name="world")
    for role, (model, T_world_base) in robots.items():
        prefix = f"{role}/"
        top.extend(_prefixed(model.urdf, prefix))
        j = ET.SubElement(top, "joint", name=f"{prefix}base_fixed", type="fixed")
        ET.SubElement(j, "parent", link="world")
        ET.SubElement(j, "child", link=prefix + model.root_link)
        xyz = " ".join(repr(float(v)) for v in T_world_base[:3, 3])
        rpy = " ".join(repr(float(v)) for v in matrix_rpy(T_world_base[:3, :3]))
        ET.SubElement(j, "origin", xyz=xyz, rpy=rpy)
    return ET.tostring(top, encoding="unicode")


class Kinematics:
    """Forward kinematics of the combined model.

    Args:
        robots: role -> (robot model, T_world_base).
        home_overrides: role -> joint values [rad] replacing the model's home pose.
    """

    def __init__(self, robots: dict[str, tuple[RobotModel, Mat4]],
                 home_overrides: dict[str, dict[str, float]] | None = None) -> None:
        self.urdf = compose_urdf(robots)
        try:  # each model passed its own checks (robot_model); this is their union
            self.model = pin.buildModelFromXML(self.urdf)
        except Exception as exc:
            names = ", ".join(str(m.urdf_path) for m, _ in robots.values())
            raise RobotModelError(f"{names}: Pinocchio cannot build the combined model: "
                                  f"{(str(exc).strip().splitlines() or ['?'])[-1]}") from None
        self._data = self.model.createData()
        self.robots = {role: m for role, (m, _) in robots.items()}
        self.nq = self.model.nq
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self._accel = np.zeros(self.nq)
        for role, m in self.robots.items():
            for jn, a in m.accel_limits.items():
                self._accel[self.q_index(f"{role}/{jn}")] = a
        self.arms: dict[str, Arm] = {}
        for role, m in self.robots.items():
            for side, info in m.arms.items():
                names = tuple(f"{role}/{j}" for j in info.joints)
                idx = np.array([self.q_index(n) for n in names], dtype=np.int64)
                self.arms[f"{role}.{side}"] = Arm(
                    name=f"{role}.{side}", robot=role, side=side, joints=names, q_index=idx,
                    tcp_frame=f"{role}/{info.tcp}", hand_link=f"{role}/{info.hand_link}",
                    end_effector=m.end_effector,
                    lower=self.model.lowerPositionLimit[idx].copy(),
                    upper=self.model.upperPositionLimit[idx].copy(),
                    velocity=self.model.velocityLimit[idx].copy(),
                    acceleration=self._accel[idx].copy(),
                )
        overrides = home_overrides or {}
        #: the robot models' own home poses (robot.yaml), without the scenario's overrides
        self.model_home = np.zeros(self.nq)
        self.home = np.zeros(self.nq)
        for role, m in self.robots.items():
            for q, values in ((self.model_home, m.home),
                              (self.home, {**m.home, **overrides.get(role, {})})):
                for jn, v in values.items():
                    full = f"{role}/{jn}"
                    if not self.model.existJointName(full):
                        raise RobotModelError(f"{m.name}: home names unknown joint {jn!r}")
                    q[self.q_index(full)] = v
        bad = (self.home < self.model.lowerPositionLimit - 1e-9) | (
            self.home > self.model.upperPositionLimit + 1e-9)
        if bad.any():
            names = [self.joint_names[i] for i in np.flatnonzero(bad)]
            raise RobotModelError(f"home pose outside the joint limits: {', '.join(names)}")
        self._frame_ids: dict[str, int] = {}
        self._chains: dict[tuple[str, str], Arm] = {}

    # --- names and indices -------------------------------------------------
    def q_index(self, joint: str) -> int:
        """Index in ``q`` of a full joint name."""
        if not self.model.existJointName(joint):
            raise KeyError(f"unknown joint {joint!r}")
        return int(self.model.idx_qs[self.model.getJointId(joint)])

    def frame_id(self, frame: str) -> int:
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                raise KeyError(f"unknown frame {frame!r}")
            fid = self._frame_ids[frame] = int(self.model.getFrameId(frame))
        return fid

    @property
    def lower(self) -> Q:
        return self.model.lowerPositionLimit

    @property
    def upper(self) -> Q:
        return self.model.upperPositionLimit

    @property
    def velocity_limits(self) -> Q:
        return self.model.velocityLimit

    @property
    def acceleration_limits(self) -> Q:
        return self._accel

    # --- forward kinematics ----------------------------------------------
    def frame_pose(self, q: Q, frame: str) -> Mat4:
        """T_world_frame at configuration q."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self._data, q)
        return pin.updateFramePlacement(self.model, self._data, fid).homogeneous

    def frame_poses(self, q: Q, frames: list[str]) -> list[Mat4]:
        pin.forwardKinematics(self.model, self._data, q)
        return [pin.updateFramePlacement(self.model, self._data, self.frame_id(f)).homogeneous
                for f in frames]

    def tcp_pose(self, q: Q, arm: str) -> Mat4:
        """T_world_tcp of an arm (``master.rarm``)."""
        return self.frame_pose(q, self.arms[arm].tcp_frame)

    def tcp_poses(self, q: Q, arms: Sequence[str]) -> Mapping[str, Mat4]:
        """T_world_tcp of each of ``arms`` at ``q``, each worked out when first read (a
        gadget's ``source`` is given every assistant hand; a fixed anchor reads none,
        a hand-held one only its own)."""
        return _TcpPoses(self, np.array(q, dtype=float, copy=True), tuple(arms))

    def hand_reach(self, arm: str) -> float:
        """A distance [m] the hand link's origin is never farther than from the arm's
        first joint's origin, whatever the joints: the sum of the lengths of the
        joint-to-joint offsets from that joint to the hand (the triangle inequality;
        exact, not sampled). With the torso locked, that origin does not move."""
        a = self.arms[arm]
        first = self.model.getJointId(a.joints[0])
        hand = self.model.frames[self.frame_id(a.hand_link)]
        chain: list[int] = []
        j = hand.parentJoint
        while j != first:  # the joints between the first joint and the hand
            if j == 0:
                raise RobotModelError(f"{a.hand_link} does not hang from {a.joints[0]}")
            chain.append(j)
            j = self.model.parents[j]
        return float(sum(np.linalg.norm(self.model.jointPlacements[k].translation)
                         for k in chain) + np.linalg.norm(hand.placement.translation))


    def torso_yaw(self, arm: str) -> str | None:
        """The full name of the joint that turns ``arm``'s shoulder about the vertical:
        its robot's first torso joint (``torso_joints`` of robot.yaml) when that is a
        revolute joint about an axis vertical in the world (within 1e-6) that the arm
        hangs from; None otherwise."""
        a = self.arms[arm]
        m = self.robots[a.robot]
        if not m.torso_joints:
            return None
        name = f"{a.robot}/{m.torso_joints[0]}"
        jid = self.model.getJointId(name)
        j = self.model.getJointId(a.joints[0])
        while j not in (0, jid):
            j = self.model.parents[j]
        if j != jid:
            return None
        axis = {"JointModelRZ": (0, 0, 1), "JointModelRY": (0, 1, 0),
                "JointModelRX": (1, 0, 0)}.get(self.model.joints[jid].shortname())
        if axis is None:
            return None
        pin.forwardKinematics(self.model, self._data, self.home)
        z = self._data.oMi[jid].rotation @ np.array(axis, float)
        return name if abs(abs(float(z[2])) - 1.0) <= 1e-6 else None

    def with_joint(self, arm: str, joint: str) -> Arm:
        """``arm`` with ``joint`` (full name) added before its own joints: the chain a
        slider grasp that turns the torso moves (:func:`tamp_tether.cable.slider.chain`).
        Name, frames and links stay the arm's."""
        got = self._chains.get((arm, joint))
        if got is not None:
            return got
        a = self.arms[arm]
        k = self.q_index(joint)
        idx = np.concatenate([[k], a.q_index]).astype(np.int64)
        got = self._chains[(arm, joint)] = Arm(
            name=a.name, robot=a.robot, side=a.side, joints=(joint, *a.joints), q_index=idx,
            tcp_frame=a.tcp_frame, hand_link=a.hand_link, end_effector=a.end_effector,
            lower=self.model.lowerPositionLimit[idx].copy(),
            upper=self.model.upperPositionLimit[idx].copy(),
            velocity=self.model.velocityLimit[idx].copy(),
            acceleration=self._accel[idx].copy())
        return got


class _TcpPoses(Mapping):
    """:meth:`Kinematics.tcp_poses`: arm name -> T_world_tcp, computed on first read."""

    def __init__(self, kin: Kinematics, q: NDArray[np.float64], arms: tuple[str, ...]) -> None:
        self._kin, self._q, self._arms = kin, q, arms
        self._got: dict[str, Mat4] = {}

    def __getitem__(self, arm: str) -> Mat4:
        T = self._got.get(arm)
        if T is None:
            if arm not in self._arms:
                raise KeyError(arm)
            T = self._got[arm] = self._kin.tcp_pose(self._q, arm)
        return T

    def __contains__(self, arm: object) -> bool:
        return arm in self._arms  # without computing the pose

    def __iter__(self) -> Iterator[str]:
        return iter(self._arms)

    def __len__(self) -> int:
        return len(self._arms)
