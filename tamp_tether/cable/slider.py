"""The slider's data for Alg. 1 (:mod:`tamp_tether.cable.ams`).

Slider grasps (arm x hand turned up / down), the steps and the plan Alg. 1
produces, and its options. The slider candidates and their order are in
:mod:`tamp_tether.cable.candidates`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4
from tamp_tether.world.collision import Scene
from tamp_tether.world.world import World


@dataclass(frozen=True)
class SliderGrasp:
    """Attributes: index; arm holding the slider; up: +1 when the TCP x axis points
    up, -1 down; T_slider_tcp: the TCP in the slider frame at zero rotation about
    the vertical (the slider box turns with the hand about the vertical); torso and
    turn: the robot's torso turned for the whole plan (:func:`slider_grasps`)."""

    index: int
    arm: str
    up: float
    b: float  # slider height [m]
    #: the joint that turns the arm's torso about the vertical (full name), held at
    #: ``turn`` [rad] through the whole plan; None: the torso stays at its home (the paper)
    torso: str | None = None
    turn: float = 0.0

    @functools.cached_property
    def T_slider_tcp(self) -> Mat4:
        T = np.eye(4)
        x = np.array([0.0, 0.0, self.up])
        z = np.array([-1.0, 0.0, 0.0])  # approach, horizontal
        T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
        T[:3, 3] = (0.0, 0.0, self.b / 2)
        return T


@dataclass(frozen=True)
class AssistantSample:
    """The assistant at one master sample (or a transition step between two).

    Attributes:
        sample: Index of the master sample.
        transition: True for an inserted step (the master waits meanwhile).
        q_arm: Joints of the slider arm [rad].
        slider: Slider bottom point s [m].
        cable: Cable polyline tool -> slider bottom, slider top -> source [m].
        candidate: Candidate index (:attr:`AMSPlanner.candidates`, then its hold extras;
            -1 when reused; off the candidates, -2 turned to keep the cable's length, -3
            carried with the tool without the turn).
        clearance: Cable clearance at this step [m].
        cable_before: On the first transition step of a sample: the cable when the
            master has arrived there and the slider has not moved yet (checked as the
            kept pose: where the slider was, with the tool at this sample); else None.
        wait_why: On the first transition step of a sample the master waits at: why the
            slider could not make that move while the master moved (``""`` elsewhere).
    """

    sample: int
    transition: bool
    q_arm: NDArray[np.float64]
    slider: NDArray[np.float64]
    cable: NDArray[np.float64]
    candidate: int
    clearance: float
    cable_before: NDArray[np.float64] | None = None
    wait_why: str = ""


@dataclass(frozen=True)
class AssistantPlan:
    """The slider's motion: its grasp (and so the arm holding it), the other arm
    of that robot when it is free for tension holds (None when the slider is in
    the master's own hand, the CMS baseline), one step per sample or transition."""

    grasp: SliderGrasp
    free_arm: str | None
    steps: tuple[AssistantSample, ...]
    reused: int
    grasps_tried: int
    min_clearance: float

    def by_sample(self) -> dict[int, list[AssistantSample]]:
        """The steps of each master sample: its transitions first, then its own."""
        out: dict[int, list[AssistantSample]] = {}
        for st in self.steps:
            out.setdefault(st.sample, []).append(st)
        return out


@dataclass(frozen=True)
class AMSOptions:
    """Attributes:
    step: Largest slider move between two checked steps [m].
    lookahead: Samples ahead at which a candidate, kept still, must also pass; one
        that does not is taken only when nothing else (not even reuse) works.
    margin: Cable clearance a newly chosen candidate must have [m] (a reused pose,
        a transition step or a first pose keeps the scenario's smaller cable margin,
        ``planner.clearance.cable``): the slider then changes side while there is
        still room to move, before a hand closes in on the cable.
    max_joint_step: Largest joint change of the slider arm between steps [rad].
    sweep_step: Resolution [rad] of the check of the slider arm's move between steps.
    min_height: Lowest slider bottom above the table top [m].
    max_samples: Alg. 1's work budget: the master samples it may go through over one
        solve (every slider grasp, every replan of the master; a resumed run counts
        from where it resumes). A deterministic end for a solve that would otherwise
        run into the wall-clock cap.
    """

    step: float = 0.02
    max_joint_step: float = 0.25
    sweep_step: float = 0.02
    margin: float = 0.015
    lookahead: int = 25
    min_height: float = 0.05
    max_samples: int = 40_000


#: How far [rad] a slider grasp beyond the paper's turns the assistant's torso (and
#: so its slider arm's shoulder towards the table) for the whole plan. On the random
#: suite's dead ends (2026-12-25, docs/benchmark.md) the slider hand reaches 7 of the
#: 73 slider directions over random_003's start with the torso at home, 15 with it
#: turned 30 deg; at 45 deg the assistant's other arm, at its home, touches its body.
TORSO_TURN = math.radians(30)


def slider_grasps(world: World, arms: Sequence[str]) -> list[SliderGrasp]:
    """Slider grasps: each of ``arms`` x hand turned up / down (deterministic order);
    then, for each of the assistant's arms whose torso turns about the vertical
    (:meth:`Kinematics.torso_yaw`), the same two with the torso turned
    :data:`TORSO_TURN` the way that brings that arm's shoulder nearer the table's
    centre, when the assistant at its home is clear of collision so turned. They
    come last, and Alg. 1 tries them only when asked (``AMSPlanner.plan(turned=True)``,
    from the master's ``TURN_TORSO_AFTER``-th replan on)."""
    out = []
    b = world.scenario.cable.slider.offset
    for arm in arms:
        for up in (1.0, -1.0):
            out.append(SliderGrasp(len(out), arm, up, b))
    for arm in arms:
        turned = torso_turn(world, arm)
        if turned is None:
            continue
        for up in (1.0, -1.0):
            out.append(SliderGrasp(len(out), arm, up, b, *turned))
    return out


def torso_turn(world: World, arm: str) -> tuple[str, float] | None:
    """(joint, turn) of :func:`slider_grasps`' turned grasps of ``arm``, or None (not
    the assistant's arm, no torso yaw joint, no turn that brings the shoulder
    nearer, or the turned robot collides at its home)."""
    kin = world.kin
    a = kin.arms[arm]
    joint = kin.torso_yaw(arm) if a.robot == "assistant" else None
    if joint is None:
        return None
    k = kin.q_index(joint)
    centre = np.array([*world.scenario.workcell.table.center, 0.0])

    def shoulder_off(turn: float) -> float:
        q = world.home
        q[k] += turn
        d = kin.frame_pose(q, a.joints[0])[:3, 3] - centre
        return math.hypot(float(d[0]), float(d[1]))

    best = min((TORSO_TURN, -TORSO_TURN), key=shoulder_off)
    q = world.home
    q[k] += best
    if (shoulder_off(best) >= shoulder_off(0.0) or not kin.lower[k] <= q[k] <= kin.upper[k]
            or world.collision.in_collision(q, Scene())):
        return None
    return joint, float(q[k])


def chain(kin, g: SliderGrasp):
    """The joints ``g`` sets (:class:`tamp_tether.world.kinematics.Arm`): its arm's,
    after the torso joint when ``g`` turns the torso. ``AssistantSample.q_arm`` holds
    their values; the IK moves the arm's own only."""
    return kin.arms[g.arm] if g.torso is None else kin.with_joint(g.arm, g.torso)
