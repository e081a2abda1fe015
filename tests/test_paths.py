"""The dense re-check of joint paths (motion/paths.py)."""

from types import SimpleNamespace

import numpy as np
import pytest

from tamp_tether.motion import paths
from tamp_tether.world import Scene


class _Slab:
    """A stand-in collision model over one joint: contact where |q_j - c| < half, near
    (closer than any margin asked) where |q_j - c| < reach."""

    def __init__(self, j: int, c: float, half: float, reach: float) -> None:
        self.j, self.c, self.half, self.reach = j, c, half, reach
        self.calls = 0

    def in_collision(self, q, scene):
        self.calls += 1
        return abs(q[self.j] - self.c) < self.half

    def near(self, q, scene, margin, arm):
        self.calls += 1
        return abs(q[self.j] - self.c) < self.reach


@pytest.fixture
def arm_world(world):
    return world, "master.larm", world.kin.arms["master.larm"].q_index


@pytest.mark.parametrize("reach", [0.004, 0.0])
def test_a_graze_between_two_checks_is_found_where_a_body_comes_near(arm_world, reach):
    """A contact 1.2 mrad wide between two checks 5 mrad apart: found when the checks
    next to it report a body near (the steps beside them are checked every 1 mrad),
    missed when nothing says near (what the re-check did before)."""
    world, arm, idx = arm_world
    j = idx[0]
    q0 = world.home.copy()
    a = q0[idx].copy()
    b = a.copy()
    b[0] += 0.05  # 10 checks of 5 mrad
    slab = _Slab(j, a[0] + 0.0124, 0.0006, reach)  # between checks 2 and 3
    fake = SimpleNamespace(kin=world.kin, collision=slab)
    bad = paths.first_collision(fake, q0, arm, np.array([a, b]), Scene(), max_step=0.005)
    if reach:
        assert bad in (2, 3)
    else:
        assert bad is None
        assert slab.calls == 11  # one query per check: no refinement where nothing is near


def test_a_clear_path_near_nothing_costs_one_query_per_check(arm_world):
    world, arm, idx = arm_world
    q0 = world.home.copy()
    a = q0[idx].copy()
    b = a + 0.03
    slab = _Slab(idx[0], 10.0, 0.0003, 0.004)
    fake = SimpleNamespace(kin=world.kin, collision=slab)
    assert paths.first_collision(fake, q0, arm, np.array([a, b]), Scene(), 0.005) is None
    assert slab.calls == len(paths.densify(np.array([a, b]), 0.005))


@pytest.mark.parametrize("span", [0.05, 0.015])
def test_a_move_grazing_between_its_ends_collides_where_the_arm_is_near(arm_world, span):
    """The slider arm's moves between two steps: a contact 1.2 mrad wide strictly
    inside a 20 mrad sweep step is found beside a near configuration, the ends
    included (a move shorter than one sweep step has no other configuration)."""
    world, arm, idx = arm_world
    q_to = world.home.copy()
    a = q_to[idx].copy()
    q_to[idx[0]] += span
    slab = _Slab(idx[0], a[0] + span * 0.62, 0.0006, 0.03)
    fake = SimpleNamespace(kin=world.kin, collision=slab)
    assert paths.move_collides(fake, q_to, arm, a, Scene(), 0.02)
    far = _Slab(idx[0], 10.0, 0.0006, 0.03)
    assert not paths.move_collides(SimpleNamespace(kin=world.kin, collision=far), q_to, arm,
                                   a, Scene(), 0.02)


class _Crossing:
    """A stand-in collision model over two joints of two arms: contact only while
    both are near the middle of their moves (two arms passing each other)."""

    def __init__(self, i: int, ci: float, j: int, cj: float, half: float) -> None:
        self.i, self.ci, self.j, self.cj, self.half = i, ci, j, cj, half

    def in_collision(self, q, scene):
        return abs(q[self.i] - self.ci) < self.half and abs(q[self.j] - self.cj) < self.half

    def near(self, q, scene, margin, arm):
        return (abs(q[self.i] - self.ci) < 3 * self.half
                and abs(q[self.j] - self.cj) < 3 * self.half)


def test_two_arms_moving_together_are_checked_together(world):
    """The master's arm moves between two samples while the slider arm moves too (or
    stands still, a reused pose): the check moves both on one line, so arms that
    meet only half-way are found, where moving one arm with the other at its end
    finds nothing."""
    master, slider = world.kin.arms["master.larm"], world.kin.arms["assistant.larm"]
    q_from = world.home.copy()
    q_to = q_from.copy()
    q_to[master.q_index[0]] += 0.04
    q_to[slider.q_index[0]] += 0.04
    cross = _Crossing(master.q_index[0], q_from[master.q_index[0]] + 0.02,
                      slider.q_index[0], q_from[slider.q_index[0]] + 0.02, 0.003)
    fake = SimpleNamespace(kin=world.kin, collision=cross)
    assert paths.moves_collide(fake, q_from, q_to, ("master.larm", "assistant.larm"),
                               Scene(), 0.02)
    # the slider arm's move alone, the master already at the next sample: clear
    assert not paths.move_collides(fake, q_to, "assistant.larm",
                                   q_from[slider.q_index], Scene(), 0.02)
