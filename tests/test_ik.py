import numpy as np

from tamp_tether.geometry import pose_error
from tamp_tether.world import IKOptions, PoseTarget, PositionTarget


def test_round_trip_on_random_reachable_targets(world):
    """FK(IK(x)) == x for targets made by FK of random configurations."""
    rng = np.random.default_rng(42)
    kin = world.kin
    converged = 0
    for k in range(100):
        arm = ("master.rarm", "master.larm")[k % 2]
        a = kin.arms[arm]
        q = world.home
        q[a.q_index] = rng.uniform(a.lower * 0.8, a.upper * 0.8)
        T = kin.tcp_pose(q, arm)
        res = world.ik.solve(world.home, [PoseTarget(a.tcp_frame, T)], [arm],
                             IKOptions(restarts=8), rng)
        if res.converged:
            dp, dr = pose_error(kin.tcp_pose(res.q, arm), T)
            assert dp < 1e-4 and dr < 1e-3
            assert np.all(res.q >= kin.lower - 1e-9) and np.all(res.q <= kin.upper + 1e-9)
            converged += 1
    assert converged >= 95


def test_two_targets_on_two_robots_at_once_and_other_joints_locked(world):
    kin = world.kin
    rng = np.random.default_rng(1)
    q_goal = world.home
    for arm in ("master.rarm", "assistant.larm"):
        a = kin.arms[arm]
        q_goal[a.q_index] = rng.uniform(a.lower * 0.5, a.upper * 0.5)
    T_m = kin.tcp_pose(q_goal, "master.rarm")
    p_a = kin.tcp_pose(q_goal, "assistant.larm")[:3, 3]
    targets = [PoseTarget(kin.arms["master.rarm"].tcp_frame, T_m),
               PositionTarget(kin.arms["assistant.larm"].tcp_frame, p_a)]
    res = world.ik.solve(world.home, targets, ["master.rarm", "assistant.larm"],
                         IKOptions(restarts=8), rng)
    assert res.converged
    assert np.linalg.norm(kin.tcp_pose(res.q, "assistant.larm")[:3, 3] - p_a) < 1e-4
    moved = np.concatenate([kin.arms[a].q_index for a in ("master.rarm", "assistant.larm")])
    still = np.setdiff1d(np.arange(kin.nq), moved)
    np.testing.assert_array_equal(res.q[still], world.home[still])


def test_unreachable_target_is_reported_with_its_residual(world):
    a = world.kin.arms["master.rarm"]
    T = np.eye(4)
    T[:3, 3] = [1.5, -0.2, 0.9]  # 1.5 m in front of the master: out of reach
    res = world.ik.solve(world.home, [PoseTarget(a.tcp_frame, T)], ["master.rarm"])
    assert not res.converged
    assert res.position_error > 0.3


def test_warm_start_converges_in_a_few_steps(world):
    kin = world.kin
    a = kin.arms["master.larm"]
    q = world.home
    q[a.q_index] += 0.2
    T = kin.tcp_pose(q, "master.larm")
    q0 = q.copy()
    q0[a.q_index] += 0.02
    res = world.ik.solve(q0, [PoseTarget(a.tcp_frame, T)], ["master.larm"])
    assert res.converged and res.iterations <= 10


def test_axis_target_puts_the_point_there_and_the_axis_along_it(world):
    """Position + one axis (rotation about it free), as for the slider and the cable
    hold: FK of the solution puts the TCP there with its x axis along the target."""
    from tamp_tether.world import AxisTarget

    rng = np.random.default_rng(5)
    arm = "assistant.larm"
    frame = world.kin.arms[arm].tcp_frame
    solved = 0
    for _ in range(20):
        p = np.array([rng.uniform(0.45, 0.7), rng.uniform(-0.35, 0.3), rng.uniform(1.1, 1.35)])
        axis = np.array([0.0, 0.0, 1.0]) if rng.random() < 0.5 else np.array([0.0, 0.0, -1.0])
        res = world.ik.solve(world.home, [AxisTarget(frame, p, np.array([1.0, 0, 0]), axis)],
                             [arm], IKOptions(restarts=4), rng)
        if not res.converged:
            continue
        solved += 1
        T = world.kin.tcp_pose(res.q, arm)
        assert np.linalg.norm(T[:3, 3] - p) < 1e-3
        assert float(T[:3, 0] @ axis) > 0.999
    assert solved >= 15


def test_worlds_of_the_same_robots_share_placo_and_give_the_same_answers(world, scenario):
    """Every world of the same URDF uses one placo robot in the process (placo never
    frees one, and a process may build many worlds of one cell). A solve
    sets all the state it reads, so what another world asked before changes no
    answer, bit for bit."""
    from tamp_tether.world import build_world

    kin = world.kin
    a = kin.arms["master.rarm"]
    q = world.home
    q[a.q_index] = 0.5 * (a.lower + a.upper) + 0.3
    target = [PoseTarget(a.tcp_frame, kin.tcp_pose(q, "master.rarm"))]
    first = world.ik.solve(world.home, target, ["master.rarm"])
    other = build_world(scenario)
    assert other is not world and other.ik._robot is world.ik._robot
    rng = np.random.default_rng(3)
    b = other.kin.arms["assistant.larm"]
    for _ in range(5):  # the other world moves the shared robot elsewhere, in other tasks
        qb = other.home
        qb[b.q_index] = rng.uniform(b.lower * 0.5, b.upper * 0.5)
        other.ik.solve(other.home, [PositionTarget(b.tcp_frame,
                                                   other.kin.tcp_pose(qb, b.name)[:3, 3])],
                       [b.name], IKOptions(restarts=2), rng)
        other.ik.solve(qb, target, ["master.rarm"])
    again = world.ik.solve(world.home, target, ["master.rarm"])
    assert first.converged and again.iterations == first.iterations
    np.testing.assert_array_equal(again.q, first.q)
