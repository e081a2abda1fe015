"""The World: kinematics, collision geometry and IK of a scenario's workcell.

``build_world(scenario)`` is the second stage of the pipeline. The World holds
no configuration: every query takes ``q`` (and a :class:`Scene`) explicitly.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import RobotModelError, ScenarioError, WorldError
from tamp_tether.geometry import Mat4, pose
from tamp_tether.scenario.schema import Scenario, Shape, TaskSpec
from tamp_tether.world.collision import CollisionWorld, Scene
from tamp_tether.world.ik import IKSolver
from tamp_tether.world.kinematics import Kinematics
from tamp_tether.world.robot_model import RobotModel, load_robot_model
from tamp_tether.world.shapes import Solid, solid_from_shape

log = logging.getLogger(__name__)

T = TypeVar("T")


@dataclass(frozen=True)
class Tool:
    """The tethered tool, in its own frame.

    Attributes:
        name: Tool name.
        solids: Collision shapes placed in the tool frame.
        hull_points: Points whose convex hull bounds the tool [m].
        mass: [kg]
        com: Centre of mass in the tool frame [m].

    Where the cable leaves it (if it does) is the World's :class:`CableEnd`.
    """

    name: str
    solids: tuple[Solid, ...]
    hull_points: NDArray[np.float64]
    mass: float
    com: NDArray[np.float64]


@dataclass(frozen=True)
class CableEnd:
    """Where the cable is fixed at the master's side.

    Attributes:
        arm: None: on the tool, ``T`` = T_tool_attach. Else the master arm (e.g.
            ``master.rarm``) whose end effector it leaves, ``T`` = T_tcp_attach: it
            moves with that hand, holding the tool or not.
        T: The attach frame in the tool or TCP frame (z = cable exit direction).
    """

    arm: str | None
    T: Mat4

    @property
    def on_tool(self) -> bool:
        return self.arm is None


@dataclass(frozen=True)
class TableGeometry:
    top: float
    x_range: tuple[float, float]
    y_range: tuple[float, float]


class World:
    """Everything the planner queries about the workcell.

    Attributes:
        scenario: The scenario it was built from.
        kin: Forward kinematics of all robots.
        collision: Collision queries.
        ik: Inverse kinematics.
        tool: The tool model.
        table: Table surface bounds.
        models: Robot models by role.
    """

    def __init__(self, scenario: Scenario, kin: Kinematics, collision: CollisionWorld,
                 ik: IKSolver, tool: Tool, table: TableGeometry,
                 models: dict[str, RobotModel], cable_end: CableEnd,
                 cell_values: dict | None = None) -> None:
        self.scenario = scenario
        self.cable_end = cable_end
        self.kin = kin
        self.collision = collision
        self.ik = ik
        self.tool = tool
        self.table = table
        self.models = models
        #: values computed once for the cell (:meth:`cell_value`), shared by with_task
        self._cell_values: dict = {} if cell_values is None else cell_values

    @property
    def home(self) -> NDArray[np.float64]:
        """Home configuration (a copy)."""
        return self.kin.home.copy()

    def with_task(self, task: TaskSpec) -> World:
        """This cell with another task: the scenario's ``task`` replaced, everything
        else shared (the task's poses are not part of the world; none of its queries
        depends on the ones before). What ``build_world`` of that scenario would
        give, without building the cell again."""
        return World(dataclasses.replace(self.scenario, task=task), self.kin, self.collision,
                     self.ik, self.tool, self.table, self.models, self.cable_end,
                     self._cell_values)

    def cell_value(self, key: tuple, compute: Callable[[], T]) -> T:
        """``compute()``, once per cell: a value that depends on the cell (robots, tool,
        cable, obstacles) and ``key``, not on the task, kept for the worlds
        :meth:`with_task` makes (the random suite's draw checks hundreds of poses in
        one cell)."""
        if key not in self._cell_values:
            self._cell_values[key] = compute()
        return self._cell_values[key]

    def toward_assistant(self) -> NDArray[np.float64]:
        """Horizontal unit vector from the master's base towards the assistant's (the
        master's +x without an assistant): where the cable's slider is held from."""
        robots = self.scenario.robots
        T_m = robots.master.base.matrix()
        v = T_m[:3, 0].copy()
        if robots.assistant is not None:
            v = robots.assistant.base.matrix()[:3, 3] - T_m[:3, 3]
        v[2] = 0.0
        n = float(np.linalg.norm(v))
        return v / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])

    def arms_of(self, robot: str) -> list[str]:
        return [a for a, arm in self.kin.arms.items() if arm.robot == robot]

    def attach_frame(self, q: NDArray[np.float64], T_world_tool: Mat4) -> Mat4:
        """T_world_attach: where the cable leaves the tool (or the master hand it is
        fixed to) with the robots at ``q`` and the tool at ``T_world_tool``; z is the
        cable exit direction. The one place every stage takes the cable's end from."""
        end = self.cable_end
        if end.arm is None:
            return T_world_tool @ end.T
        return self.kin.tcp_pose(q, end.arm) @ end.T


def _table_solid(sc: Scenario) -> Solid:
    t = sc.workcell.table
    shape = Shape(shape="box", size=t.size, name="table")
    solid = solid_from_shape(shape, "table")
    T = pose((t.center[0], t.center[1], t.top - t.size[2] / 2))
    return Solid("table", solid.geometry, T, (T[:3, :3] @ solid.hull_points.T).T + T[:3, 3])


def build_tool(sc: Scenario) -> Tool:
    solids = tuple(solid_from_shape(s, f"{sc.tool.name}/{i}")
                   for i, s in enumerate(sc.tool.shapes))
    hull = np.vstack([s.hull_points for s in solids])
    return Tool(sc.tool.name, solids, hull, sc.tool.mass, np.array(sc.tool.com))


def cable_end(sc: Scenario) -> CableEnd:
    hand = sc.cable.hand
    if hand is None:
        assert sc.tool.cable_attach is not None  # the loader checks one of the two is given
        return CableEnd(None, sc.tool.cable_attach.matrix())
    return CableEnd(f"master.{hand.arm}", hand.attach.matrix())


def _load_models(sc: Scenario) -> dict[str, tuple[RobotModel, Mat4]]:
    out = {}
    specs = {"master": sc.robots.master, "assistant": sc.robots.assistant}
    for role, spec in specs.items():
        if spec is None:
            continue
        try:
            model = load_robot_model(spec.model, spec.end_effector)
        except RobotModelError as exc:
            raise ScenarioError(sc.source, f"robots.{role}.model",
                                "an installed robot model or a URDF path", str(exc)) from None
        joints = {j.get("name") for j in model.urdf.iter("joint") if j.get("type") != "fixed"}
        for jn in spec.home:
            if jn not in joints:
                names = ", ".join(sorted(joints))
                raise ScenarioError(sc.source, f"robots.{role}.home.{jn}",
                                    f"a joint of {model.name} (one of: {names})", repr(jn))
        out[role] = (model, spec.base.matrix())
    return out


def build_world(sc: Scenario) -> World:
    """Build the World of a scenario.

    Raises:
        ScenarioError: a robot model is missing or a home joint is unknown.
        WorldError: the fixed scene is impossible (the table cuts a robot base) or a
            robot collides at its home pose.
    """
    robots = _load_models(sc)
    overrides = {"master": dict(sc.robots.master.home)}
    if sc.robots.assistant is not None:
        overrides["assistant"] = dict(sc.robots.assistant.home)
    try:
        kin = Kinematics(robots, overrides)
    except RobotModelError as exc:
        raise ScenarioError(sc.source, "robots.*.home", "home joint values inside the limits",
                            str(exc)) from None
    env = [_table_solid(sc)] + [
        dataclasses.replace(solid_from_shape(s, ""), name=f"obstacle/{s.name or i}")
        for i, s in enumerate(sc.workcell.obstacles)]
    tool = build_tool(sc)
    collision = CollisionWorld(kin, env, list(tool.solids), sc.cable.slider.size,
                               sc.cable.radius, sc.planner.clearance.robot_margins())
    static = collision.static_contacts()
    if static:
        raise WorldError(f"{sc.source}: fixed bodies intersect: "
                         + "; ".join(str(c) for c in static))
    home_contacts = collision.contacts(kin.home, Scene())
    if home_contacts:
        role = home_contacts[0].body_a.split("/", 1)[0]
        if role not in robots:
            role = home_contacts[0].body_b.split("/", 1)[0]
        srdf = robots[role][0].srdf_path if role in robots else None
        raise WorldError(
            f"{sc.source}: robots.{role}.home: expected a home pose free of collisions "
            f"(every link pair {srdf.name if srdf else 'an SRDF'} does not disable is "
            "checked), got " + "; ".join(str(c) for c in home_contacts))
    t = sc.workcell.table
    table = TableGeometry(t.top, (t.center[0] - t.size[0] / 2, t.center[0] + t.size[0] / 2),
                          (t.center[1] - t.size[1] / 2, t.center[1] + t.size[1] / 2))
    ik = IKSolver(kin)
    log.debug("world: %d joints, %d bodies", kin.nq, len(collision.body_names))
    return World(sc, kin, collision, ik, tool, table, {r: m for r, (m, _) in robots.items()},
                 cable_end(sc))
