"""Shared fixtures: the benchmark workcell, built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from tamp_tether.scenario import load_scenario
from tamp_tether.world import build_world

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
WORKCELL = SCENARIOS / "balancer" / "workcell.yaml"
TASKS = {t: SCENARIOS / "balancer" / f"task_{t}.yaml" for t in ("i", "ii", "iii", "iv", "v")}


@pytest.fixture(scope="session")
def scenario():
    return load_scenario(WORKCELL)


@pytest.fixture(scope="session")
def world(scenario):
    return build_world(scenario)
