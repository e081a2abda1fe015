"""Shared fixtures: the benchmark workcell, built once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from tamp_tether.scenario import load_scenario
from tamp_tether.world import build_world

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
WORKCELL = SCENARIOS / "balancer" / "workcell.yaml"
#: The paper's Table I tasks (no table spot both hands reach: the tool crosses the
#: table by handovers in the air; minutes each with tms+ams).
PAPER_TASKS = {t: SCENARIOS / "balancer" / f"task_{t}.yaml" for t in ("i", "ii", "iii", "iv", "v")}
#: The same tasks with a regrasp spot in the middle of the table (seconds each): the
#: suite's shared benchmark fixture.
TASKS = {t: SCENARIOS / "balancer" / "mid_spot" / f"task_{t}.yaml" for t in PAPER_TASKS}


@pytest.fixture(scope="session")
def scenario():
    return load_scenario(WORKCELL)


@pytest.fixture(scope="session")
def world(scenario):
    return build_world(scenario)


def _solve_apart(path: str):
    """solve() of a scenario file in a worker process: the solution without its
    scenario and world (the parent loads and builds those again from the file)."""
    import dataclasses

    from tamp_tether.solve import solve

    return dataclasses.replace(solve(load_scenario(path)), scenario=None, world=None)


def pytest_collection_modifyitems(items):
    """The tests that use the shared tms+ams plans run last: the plans are solved in
    a process of their own meanwhile (``_solving``), while the other tests run."""
    items.sort(key=lambda item: "solutions" in getattr(item, "fixturenames", ()))


@pytest.fixture(scope="session", autouse=True)
def _solving(request):
    """Starts solving the benchmark tasks i-v (tms+ams) in one worker process as the
    session starts, when a selected test needs them (``solutions``)."""
    import multiprocessing

    if not any("solutions" in getattr(item, "fixturenames", ())
               for item in request.session.items):
        yield None
        return
    pool = multiprocessing.get_context("spawn").Pool(1)
    # the longest first: the others, shorter, come after
    results = {name: pool.apply_async(_solve_apart, (str(TASKS[name]),))
               for name in ("iv", "i", "ii", "v", "iii")}
    yield results
    pool.terminate()  # a session ended early (-x, a selection) does not wait for it
    pool.join()


@pytest.fixture(scope="session")
def solutions(_solving):
    """tms+ams plans of the benchmark tasks i-v (solved once per test session, in a
    process of its own: each solve depends only on its scenario and seed, so the
    plans are those a solve in this process gives)."""
    import dataclasses

    out = {}
    for name, path in TASKS.items():
        sc = load_scenario(path)
        out[name] = dataclasses.replace(_solving[name].get(), scenario=sc,
                                        world=build_world(sc))
    return out


@pytest.fixture(scope="session")
def left_handover(tmp_path_factory):
    """The master alone (tms) on goal 4 with a regrasp spot on the right only: the
    left goal is reached by a handover in the air. (scenario, solution)."""
    from tamp_tether.solve import SolveOptions, solve

    p = tmp_path_factory.mktemp("left") / "left.yaml"
    p.write_text(f"extends: {WORKCELL}\nname: left\n"
                 "planner:\n  regrasp: {spots_y: [-0.4]}\ntask: {goals: [goal4]}\n")
    sc = load_scenario(p)
    return sc, solve(sc, SolveOptions(method="tms"))


def write_box_stl(path, half):
    """An ASCII STL of a box with half extents ``half`` centred at the origin."""
    v = [(x, y, z) for x in (-half[0], half[0]) for y in (-half[1], half[1])
         for z in (-half[2], half[2])]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7),
             (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = ["solid box"]
    for f in faces:
        lines += [" facet normal 0 0 0", "  outer loop"]
        lines += ["   vertex {} {} {}".format(*v[i]) for i in f]
        lines += ["  endloop", " endfacet"]
    path.write_text("\n".join([*lines, "endsolid box", ""]))
