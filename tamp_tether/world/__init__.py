"""The world model: robots (Pinocchio), collision (coal), IK (placo), the tool."""

from tamp_tether.world.collision import Clearance, Contact, Scene
from tamp_tether.world.ik import AxisTarget, IKOptions, IKResult, PoseTarget, PositionTarget
from tamp_tether.world.world import Tool, World, build_world

__all__ = ["AxisTarget", "Clearance", "Contact", "IKOptions", "IKResult", "PoseTarget",
           "PositionTarget", "Scene", "Tool", "World", "build_world"]
