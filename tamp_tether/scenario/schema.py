"""The scenario format (``schema_version: 1``) as frozen dataclasses.

Every number is SI (m, rad, s, kg). In YAML a number may also be written with
an explicit unit: ``"30 deg"``, ``"325 mm"``. Poses are ``T_world_x`` unless a
field says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from tamp_tether.geometry import Mat4, pose
from tamp_tether.scenario.convert import spec

Vec3 = tuple[float, float, float]
DEG = math.pi / 180.0
METHODS = ("tms+ams", "tms", "cms", "csh")


@dataclass(frozen=True)
class Pose:
    """A rigid pose: translation [m] and roll-pitch-yaw [rad] (URDF convention)."""

    xyz: Vec3 = spec("translation", default=(0.0, 0.0, 0.0), unit="m")
    rpy: Vec3 = spec("roll, pitch, yaw", default=(0.0, 0.0, 0.0), unit="rad")

    def matrix(self) -> Mat4:
        return pose(self.xyz, self.rpy)


@dataclass(frozen=True)
class RobotSpec:
    """One dual-arm robot."""

    model: str = spec("robot folder name under robots/ (e.g. nextage) or a path to a URDF")
    base: Pose = spec("T_world_base: pose of the robot's root link (WAIST)")
    end_effector: Literal["gripper", "suction"] = spec(
        "end effector on both arms", default="gripper")
    home: Mapping[str, float] = spec(
        "joint values [rad] overriding the model's home pose, by joint name", default={},
        unit="rad")


@dataclass(frozen=True)
class Robots:
    """The master handles the tool; the assistant handles the cable."""

    master: RobotSpec = spec("the robot that manipulates the tool")
    assistant: RobotSpec | None = spec(
        "the robot that moves the cable slider (absent for single-robot scenarios)",
        default=None)


@dataclass(frozen=True)
class Shape:
    """A primitive or mesh shape placed in its parent frame."""

    shape: Literal["box", "cylinder", "sphere", "capsule", "mesh"] = spec("shape kind")
    pose: Pose = spec("pose of the shape centre in the parent frame", default=Pose())
    name: str | None = spec("optional name, used in reports", default=None)
    size: Vec3 | None = spec("box edge lengths", default=None, unit="m", gt=0.0)
    radius: float | None = spec("cylinder, sphere or capsule radius", default=None,
                                unit="m", gt=0.0)
    length: float | None = spec("cylinder or capsule length along local z", default=None,
                                unit="m", gt=0.0)
    file: str | None = spec("mesh file (STL, OBJ, DAE), relative to the YAML file",
                            default=None)
    scale: float = spec("mesh scale factor to metres", default=1.0, gt=0.0)
    graspable: bool = spec("tool shapes only: whether grasps may be sampled on it",
                           default=True)


@dataclass(frozen=True)
class Table:
    """The work table: a box whose top face is at height ``top``."""

    top: float = spec("height of the table surface in the world frame", unit="m")
    center: tuple[float, float] = spec("x, y of the table centre", unit="m")
    size: Vec3 = spec("length x, width y, thickness z", unit="m", gt=0.0)


@dataclass(frozen=True)
class Workcell:
    """Everything fixed in the world."""

    table: Table = spec("the work table")
    obstacles: tuple[Shape, ...] = spec("fixed obstacles, poses in the world frame",
                                        default=())


@dataclass(frozen=True)
class ToolSpec:
    """The tethered tool. Shapes, centre of mass and cable attach frame are in the tool frame.
    A tool without a cable (a block picked by a suction cup whose vacuum tube is the
    cable) leaves ``cable_attach`` out and the scenario names ``cable.hand`` instead."""

    name: str = spec("tool name")
    shapes: tuple[Shape, ...] = spec("collision and grasping geometry")
    mass: float = spec("tool mass", unit="kg", gt=0.0)
    com: Vec3 = spec("centre of mass in the tool frame", unit="m")
    cable_attach: Pose | None = spec(
        "T_tool_attach: where the cable leaves the tool; its z axis is the cable exit direction "
        "(null when the cable is fixed to a master hand: cable.hand)", default=None)


@dataclass(frozen=True)
class SliderSpec:
    """The cable slider held by the assistant."""

    size: Vec3 = spec("slider box edges", default=(0.03, 0.03, 0.03), unit="m", gt=0.0)
    offset: float = spec("b: from the slider bottom (cable in) to its top (cable out)",
                         default=0.03, unit="m", ge=0.0, le=0.5)


@dataclass(frozen=True)
class CableHand:
    """A cable fixed to a master end effector (a suction cup's vacuum tube) rather
    than to the tool: it moves with that hand whether or not the hand holds the tool."""

    arm: Literal["rarm", "larm"] = spec("the master arm whose end effector the cable leaves")
    attach: Pose = spec("T_tcp_attach: where the cable leaves the end effector, in its TCP "
                        "frame; its z axis is the cable exit direction")


@dataclass(frozen=True)
class CableSpec:
    """The cable and the slider candidates of the assistant (paper Alg. 1)."""

    radius: float = spec("cable radius", default=0.004, unit="m", gt=0.0, le=0.05)
    slider: SliderSpec = spec("the cable slider", default=SliderSpec())
    omega: float = spec("tool -> slider distance of the candidates", default=0.325, unit="m",
                        gt=0.0, le=2.0)
    omega_tolerance: float = spec("allowed deviation of |s - t| from omega", default=0.05,
                                  unit="m", ge=0.0, le=1.0)
    theta: tuple[float, ...] = spec("candidate polar angles from the tool z axis (theta = 0 is "
                                    "always added)", default=(30 * DEG, 60 * DEG), unit="rad",
                                    ge=0.0, le=math.pi)
    gamma: tuple[float, ...] = spec("candidate azimuths about the tool z axis",
                                    default=tuple(k * 60 * DEG for k in range(6)), unit="rad",
                                    ge=-2 * math.pi, le=2 * math.pi)
    max_bend: float = spec("largest bend at the tool and at the slider", default=math.pi / 2,
                           unit="rad", gt=0.0, le=math.pi)
    candidates: Literal["paper", "wide"] = spec(
        "slider candidate preset of Alg. 1: paper (theta = 0 and theta x gamma at omega, "
        "the paper's order) or wide (theta every 15 deg up to 90 deg, gamma every 30 deg, "
        "theta and gamma added; omega and the ends of omega_range; the slider hand turned "
        "about the cable; nearest first)", default="wide")
    omega_range: tuple[float, float] | None = spec(
        "wide preset: smallest and largest tool -> slider distance of the candidates, within "
        "omega -+ omega_tolerance (default omega -+ omega_tolerance / 2)", default=None,
        unit="m", gt=0.0, le=2.0)
    keep_length: bool = spec(
        "with a gadget that winds on command (the pulley): Alg. 1 first tries, at every "
        "sample, the slider carried with the tool and turned about it so that the cable "
        "keeps its length, before the candidates (beyond the paper: the motor winds less); "
        "false: the candidates only, as in the paper", default=True)
    hand: CableHand | None = spec("the cable leaves a master end effector instead of the tool "
                                  "(then tool.cable_attach is null)", default=None)


@dataclass(frozen=True)
class GadgetSpec:
    """The cable gadget: ``type`` names an installed plugin; the other keys are its
    parameters, validated by that plugin."""

    type: str = spec("installed gadget name (see `tamp-tether gadgets`)")
    params: Mapping[str, Any] = spec("gadget parameters", default={}, internal=True)


@dataclass(frozen=True)
class TaskSpec:
    """Named tool poses T_world_tool (resting on the table) and the goal order."""

    poses: Mapping[str, Pose] = spec("named tool poses, T_world_tool")
    start: str = spec("name of the start pose")
    goals: tuple[str, ...] = spec("names of the goal poses, reached in this order")


@dataclass(frozen=True)
class RegraspSpec:
    """Where the master may put the tool down to regrasp it, and hand it over."""

    spots_x: tuple[float, ...] = spec("x of the table spots for regrasp placements",
                                      default=(0.40, 0.50), unit="m")
    spots_y: tuple[float, ...] = spec("y of the table spots for regrasp placements",
                                      default=(-0.25, 0.0, 0.25), unit="m")
    yaws: tuple[float, ...] = spec("yaw angles of the tool at each spot",
                                   default=tuple(k * 90 * DEG for k in range(4)), unit="rad")
    stability_margin: float = spec("minimum distance from the projected centre of mass to "
                                   "a support facet edge", default=0.01, unit="m", ge=0.0)
    min_tip_angle: float = spec("minimum angle the tool must tip to fall over an edge",
                                default=20 * DEG, unit="rad", ge=0.0, lt=math.pi / 2)
    handover_positions: tuple[Vec3, ...] | None = spec(
        "tool positions in the air for handovers (world), instead of handover_offsets",
        default=None, unit="m")
    handover_offsets: tuple[Vec3, ...] = spec(
        "tool positions in the air for handovers, in the master's base axes from the "
        "midpoint of its arms' shoulders (forward, left, up)",
        default=tuple((x, 0.0, z) for z in (-0.08, 0.0) for x in (0.45, 0.55)), unit="m")
    handover_exit_leans: tuple[float, ...] = spec(
        "with the cable on the tool: angles of its exit axis from the vertical towards the "
        "assistant at the handover poses (0: straight up)",
        default=(0.0, 45 * DEG, 90 * DEG), unit="rad", ge=0.0, le=math.pi / 2)
    handover_spins: tuple[float, ...] = spec(
        "with the cable on the tool: turns of the tool about its exit axis at the handover "
        "poses", default=tuple(k * 45 * DEG for k in range(8)), unit="rad")
    handover_orientations: tuple[Vec3, ...] | None = spec(
        "tool roll-pitch-yaw at the handover positions, instead of the exit leans and spins "
        "(the default when the cable leaves a hand, not the tool: 16 orientations)",
        default=None, unit="rad")


@dataclass(frozen=True)
class ClearanceSpec:
    """Clearance margins the planner keeps, by class of checked pair: closer counts as a
    collision in every planning query (the validator still fails only at contact). A
    pair already closer at the robots' home pose keeps that distance less 1 mm."""

    robot_robot: float = spec("between the two robots", default=0.010, unit="m", ge=0.0,
                              le=0.1)
    robot_self: float = spec("between two links of one robot (and its two hands)",
                             default=0.003, unit="m", ge=0.0, le=0.1)
    robot_environment: float = spec("between a robot and the table or an obstacle",
                                    default=0.001, unit="m", ge=0.0, le=0.1)
    cable: float = spec("between the cable and anything it may not touch, at every slider "
                        "pose (its first 6 cm from the tool left out: it leaves the tool "
                        "there)", default=0.005, unit="m", ge=0.0, le=0.1)

    def margins(self) -> dict[str, float]:
        """Margin [m] by pair class (the field names are the classes)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def robot_margins(self) -> dict[str, float]:
        """The margins of the classes of pairs of robot links (all but the cable's)."""
        return {c: m for c, m in self.margins().items() if c != "cable"}


@dataclass(frozen=True)
class PlannerSpec:
    """Planner options."""

    seed: int = spec("random seed: same scenario and seed give the same plan", default=0,
                     ge=0, lt=2**32)
    time_limit: float = spec("wall-clock safety cap of one job (plan, time, validate, write): "
                             "a run past it stops with status timeout; no planner decision "
                             "depends on it", default=600.0, unit="s", gt=0.0)
    method: Literal["tms+ams", "tms", "cms", "csh"] = spec("planning method",
                                                          default="tms+ams")
    regrasp: RegraspSpec = spec("regrasp placements and handover poses",
                                default=RegraspSpec())
    clearance: ClearanceSpec = spec("clearance margins kept by the planner",
                                    default=ClearanceSpec())


@dataclass(frozen=True)
class Scenario:
    """A tamp-tether scenario."""

    schema_version: Literal[1] = spec("format version")
    name: str = spec("scenario name (also the default plan file's name: no '/')")
    robots: Robots = spec("the two robots")
    workcell: Workcell = spec("table and obstacles")
    tool: ToolSpec = spec("the tethered tool")
    cable: CableSpec = spec("cable and slider")
    gadget: GadgetSpec = spec("the cable gadget")
    task: TaskSpec = spec("poses and goals")
    description: str = spec("free text", default="-")
    planner: PlannerSpec = spec("planner options", default=PlannerSpec())
    extends: str | None = spec("base file this one extends (relative path); keys here override "
                               "its keys, lists are replaced", default=None)
    source: str = spec("path of the scenario file", default="", internal=True)
    content_hash: str = spec("sha256 of the merged scenario content", default="", internal=True)

    def tool_pose(self, name: str) -> Mat4:
        """T_world_tool of a named pose."""
        return self.task.poses[name].matrix()

    def candidate_directions(self) -> np.ndarray:
        """Unit slider directions of the ``paper`` preset in the tool attach frame: theta
        = 0 first, then every (theta, gamma) pair, theta-major (paper Alg. 1 candidate
        list). Alg. 1 and the grasp filter take the chosen preset's candidates from
        :func:`tamp_tether.cable.candidates.slider_candidates`, which also makes these."""
        from tamp_tether.cable.candidates import grid_directions  # one generator

        return grid_directions(self.cable.theta, self.cable.gamma)
