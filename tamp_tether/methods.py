"""The planning methods of the paper's comparison, one object each.

A :class:`Method` says who moves the cable's slider and what the master's planner
may use: which hands hold the tool, which grasps and intermediate poses, which
limits its carries keep. :func:`master_problem` turns a method into the inputs of
the master's regrasp graph, so ``solve`` (which plans) and ``check`` (which says
what the planner will see) build the same graph.

- ``tms+ams`` (ours): the assistant's slider follows the master (Alg. 1); the
  master uses the grasps that leave the cable room, keeps the cable exit near the
  vertical or leaning towards the assistant, and may hand over and regrasp.
- ``tms``: the master alone, the cable ignored, judged afterwards (the paper's TMS).
- ``cms``: one robot; its left hand holds the slider, the right hand alone
  handles the tool, regrasps on the table only (the authors' earlier planner).
- ``csh``: one robot; the straight cable from the source kept clear in every
  carry and at every graph node, the goals reached without letting go, handovers
  in the air only (the authors' CSH baseline); judged afterwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from tamp_tether.cable.judge import straight_cable_clear
from tamp_tether.cable.room import home_exit_problem, roomy_grasps, upright_poses
from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets.api import Gadget
from tamp_tether.task.grasp_cache import cached_grasps
from tamp_tether.task.grasps import Grasp
from tamp_tether.task.ground import CABLE_CARRY, CarryLimits
from tamp_tether.task.placements import ToolPose, handover_poses, table_placements
from tamp_tether.task.tms import TMSOptions
from tamp_tether.world.world import World


@dataclass(frozen=True)
class Method:
    """Attributes:
    name: As in the scenario's ``planner.method`` and ``--method``.
    summary: One line for help texts.
    slider_arms: Who may hold the slider: None for no slider (the cable judged
        afterwards), ``()`` for the assistant's arms, else these arms.
    tool_arms: The master arms that may hold the tool (None: both).
    cable_room: Grasps, poses and carries leave the cable room for the slider.
    straight_cable: Carries and graph nodes keep the straight cable clear; goals are
        reached without letting go.
    via: The intermediate poses the master may use: ``all``, ``air`` (handovers
        only) or ``table`` (regrasps on the table only).
    """

    name: str
    summary: str
    slider_arms: tuple[str, ...] | None
    tool_arms: tuple[str, ...] | None = None
    cable_room: bool = False
    straight_cable: bool = False
    via: str = "all"

    @property
    def has_slider(self) -> bool:
        return self.slider_arms is not None

    @property
    def by_assistant(self) -> bool:
        """The assistant robot holds the slider (its free hand can hold the cable)."""
        return self.slider_arms == ()


TMS_AMS = Method("tms+ams", "master and assistant: the slider follows the tool (ours)", (),
                 cable_room=True)
TMS = Method("tms", "the master alone, the cable ignored and judged afterwards", None)
CMS = Method("cms", "one robot: the left hand holds the slider, the right the tool",
             ("master.larm",), tool_arms=("master.rarm",), cable_room=True, via="table")
CSH = Method("csh", "one robot: the straight cable kept clear, handovers in the air", None,
             straight_cable=True, via="air")
METHODS: dict[str, Method] = {m.name: m for m in (TMS_AMS, TMS, CMS, CSH)}


def get_method(name: str, file: str = "", key: str = "planner.method") -> Method:
    """The method called ``name``.

    Raises:
        ScenarioError: no such method (the message lists them).
    """
    m = METHODS.get(name)
    if m is None:
        raise ScenarioError(file or "(arguments)", key,
                            f"one of the methods {', '.join(METHODS)}", repr(name))
    return m


@dataclass(frozen=True)
class MasterProblem:
    """The master's regrasp graph inputs under a method.

    Attributes:
        grasps: The grasps the master may use (indices from 0).
        via: Intermediate poses (table placements, handover poses in the air).
        options: The master planner's options, carry limits included.
        arms: The master arms that may hold the tool (None: both).
        exit_problem: Why the cable's exit breaks the carry limits at home ("" if not).
    """

    grasps: list[Grasp]
    via: list[ToolPose]
    options: TMSOptions
    arms: list[str] | None
    exit_problem: str = ""


def master_problem(method: Method, world: World, gadget: Gadget,
                   options: TMSOptions | None = None) -> MasterProblem:
    """What the master's planner sees under ``method``."""
    opt = options or TMSOptions()
    grasps = cached_grasps(world, "master.rarm", opt.grasps)
    spec = world.scenario.planner.regrasp
    via = table_placements(world, spec) + handover_poses(world, spec)
    why = ""
    if method.cable_room:
        if opt.carry is None:
            opt = replace(opt, carry=CABLE_CARRY)
        grasps = roomy_grasps(world, "master.rarm", grasps)
        via = upright_poses(world, via, opt.carry)
        why = home_exit_problem(world, opt.carry.max_exit_tilt)
    if method.straight_cable:
        opt = replace(opt, carry=CarryLimits(math.pi, None, straight_cable_clear(world, gadget)),
                      hold_at_goals=True)
    if method.via != "all":
        via = [p for p in via if p.kind == method.via]
    arms = list(method.tool_arms) if method.tool_arms else None
    return MasterProblem(grasps, via, opt, arms, why)
