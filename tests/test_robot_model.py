import math
import sys

import numpy as np
import pinocchio as pin

from conftest import ROOT

URDF = ROOT / "robots" / "nextage" / "robot.urdf"
D = math.pi / 180


def _home(model):
    q = pin.neutral(model)
    for name, v in {"LARM_JOINT0": 15 * D, "LARM_JOINT2": -143 * D, "RARM_JOINT0": -15 * D,
                    "RARM_JOINT2": -143 * D}.items():
        q[model.idx_qs[model.getJointId(name)]] = v
    return q


def test_urdf_has_15_revolute_joints():
    model = pin.buildModelFromUrdf(str(URDF))
    assert model.nq == 15 and model.nv == 15
    names = set(model.names[1:])
    assert {"CHEST_JOINT0", "HEAD_JOINT0", "HEAD_JOINT1"} <= names
    assert {f"{s}ARM_JOINT{i}" for s in "LR" for i in range(6)} <= names


def test_home_fk_matches_published_wrist_position():
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    pin.forwardKinematics(model, data, _home(model))
    left = data.oMi[model.getJointId("LARM_JOINT5")].translation
    right = data.oMi[model.getJointId("RARM_JOINT5")].translation
    np.testing.assert_allclose(left, [0.224, 0.288, 0.294], atol=2e-3)
    np.testing.assert_allclose(right, [0.224, -0.288, 0.294], atol=2e-3)  # mirror image


def test_limits_are_the_published_ones_and_velocities_realistic():
    model = pin.buildModelFromUrdf(str(URDF))
    j = model.idx_qs[model.getJointId("LARM_JOINT3")]
    assert math.isclose(model.lowerPositionLimit[j], -105 * D, abs_tol=1e-5)
    assert math.isclose(model.upperPositionLimit[j], 165 * D, abs_tol=1e-5)
    r = model.idx_qs[model.getJointId("RARM_JOINT3")]
    assert math.isclose(model.lowerPositionLimit[r], -165 * D, abs_tol=1e-5)
    assert np.all(model.velocityLimit >= 1.0) and np.all(model.velocityLimit <= 3.0)


def test_committed_urdfs_are_what_the_generator_writes():
    sys.path.insert(0, str(URDF.parent))
    try:
        import make_urdf
    finally:
        sys.path.pop(0)
    for fname, ee in make_urdf.TARGETS.items():
        assert (URDF.parent / fname).read_text() == make_urdf.make_urdf(ee), (
            f"{fname} is stale: run python robots/nextage/make_urdf.py")


def test_tcp_frames_sit_150mm_along_the_approach_axis(world):
    kin = world.kin
    q = kin.home
    for arm in ("master.rarm", "master.larm"):
        a = kin.arms[arm]
        T_tcp = kin.tcp_pose(q, arm)
        T_j5 = kin.frame_pose(q, a.hand_link)
        # approach axis = TCP z = flange -x
        np.testing.assert_allclose(T_tcp[:3, 2], -T_j5[:3, 0], atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(T_tcp[:3, 3] - T_j5[:3, 3]), 0.15, atol=1e-9)


def test_suction_variant_loads():
    model = pin.buildModelFromUrdf(str(URDF.parent / "robot_suction.urdf"))
    assert model.nq == 15 and model.existFrame("rarm_tcp") and model.existFrame("larm_tcp")

