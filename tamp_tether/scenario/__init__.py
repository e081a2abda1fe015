"""Scenario files: schema (frozen dataclasses) and loader."""

from tamp_tether.scenario.loader import load_scenario
from tamp_tether.scenario.schema import Pose, Scenario

__all__ = ["Pose", "Scenario", "load_scenario"]
