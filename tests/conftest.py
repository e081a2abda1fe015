"""Shared fixtures: the benchmark workcell, built once per test session."""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from pathlib import Path

import pytest
from hypothesis import settings

from tamp_tether.scenario import load_scenario
from tamp_tether.world import build_world

# Property tests draw the same examples every run: one that failed only sometimes
# would block landing at random (a failure a random run found is kept as an @example).
settings.register_profile("tamp-tether", derandomize=True)
settings.load_profile("tamp-tether")

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
WORKCELL = SCENARIOS / "balancer" / "workcell.yaml"
#: The paper's Table I tasks (no table spot both hands reach: the tool crosses the
#: table by handovers in the air; minutes each with tms+ams).
PAPER_TASKS = {t: SCENARIOS / "balancer" / f"task_{t}.yaml" for t in ("i", "ii", "iii", "iv", "v")}
#: The same tasks with a regrasp spot in the middle of the table (no handover in the
#: air; still up to a minute and a half each with tms+ams: task ii seed 0 89-94 s on
#: 2026-12-24): the suite's shared benchmark fixture.
TASKS = {t: SCENARIOS / "balancer" / "mid_spot" / f"task_{t}.yaml" for t in PAPER_TASKS}
#: The tasks the session solves with tms+ams (``solutions``). Task ii is left out: its
#: 10 master replans took 92 s of the background worker's 401 s (the suite's critical
#: path, 2026-12-25), and each property the shared solves are tested for is tested on
#: the other four (ii's scenario is still loaded and checked, and planned by tms).
SOLVED = {t: p for t, p in TASKS.items() if t != "ii"}


@pytest.fixture(scope="session")
def scenario():
    return load_scenario(WORKCELL)


@pytest.fixture(scope="session")
def world(scenario):
    return build_world(scenario)


def _solve_apart(path: str, text: str | None = None, method: str | None = None):
    """solve() of a scenario file in a worker process (``text``: written to ``path``
    first): the solution without its scenario and world (the parent loads and builds
    those again from the file, :func:`_rebuilt`)."""
    import dataclasses

    from tamp_tether.solver import SolveOptions, solve

    if text is not None:
        Path(path).write_text(text)
    sol = solve(load_scenario(path), SolveOptions(method=method))
    return dataclasses.replace(sol, scenario=None, world=None)


def _rebuilt(sol, path):
    """A solution from :func:`_solve_apart` with its scenario and world again."""
    import dataclasses

    sc = load_scenario(path)
    return dataclasses.replace(sol, scenario=sc, world=build_world(sc))


def _job_apart(path: str, out: str):
    """The whole job (plan, time, validate, write) of a scenario file in a worker
    process: (ok, reason, the plan's actions)."""
    from tamp_tether.job import run_job

    job = run_job(load_scenario(path), Path(out))
    actions = job.solution.actions if job.solution is not None else ()
    return job.ok, job.reason, tuple(actions)


def _example_apart(name: str, out: str):
    """``examples/<name> --out <out>`` in a process of its own: (exit code, stdout,
    stderr, the output folder)."""
    import subprocess
    import sys

    run = subprocess.run([sys.executable, str(ROOT / "examples" / name), "--out", out],
                         capture_output=True, text=True, timeout=900)
    return run.returncode, run.stdout, run.stderr, Path(out)


def _draw(root: str, suite: str, tally=None):
    """Two tasks of two goals drawn from seed 7 of a random suite into ``root``
    (``tally``: the draw's work counted into it)."""
    from tamp_tether.suite import draw_tasks, load_suite

    base = Path(root)
    base.mkdir(parents=True, exist_ok=True)
    (base / "suite.yaml").write_text(suite)
    return draw_tasks(2, 7, 2, base / "tasks", load_suite(base / "suite.yaml"), tally)


#: The random suite the suite tests draw from (obstacles and balancer anchors).
RANDOM_SUITE = """\
obstacles: {count: [1, 2], size: [[0.04, 0.04, 0.04], [0.08, 0.08, 0.08]]}
anchors: [[0.70, 0.0, 1.80], [0.60, 0.30, 1.80]]
"""

#: goal 4 with a regrasp spot on the right only (``left_handover``)
LEFT_HANDOVER = (f"extends: {WORKCELL}\nname: left\n"
                 "planner:\n  regrasp: {spots_y: [-0.4]}\ntask: {goals: [goal4]}\n")
POWER_CORD = SCENARIOS / "pulley" / "power_cord.yaml"
#: goal 1 alone, for the one-robot baseline CMS (``cms_goal1``)
CMS_GOAL1 = f"extends: {WORKCELL}\nname: cms1\ntask: {{goals: [goal1]}}\n"
#: Session fixture -> the background jobs it takes its results from, each
#: (name, function, arguments; "{tmp}" in an argument: the session's folder for them).
BACKGROUND = {
    "solutions": [(f"solve/{t}", _solve_apart, (str(path),)) for t, path in SOLVED.items()],
    "paper_handover": [("paper_handover", _job_apart,
                        (str(PAPER_TASKS["i"].parent / "handover.yaml"),
                         "{tmp}/handover.plan.json"))],
    "left_handover": [("left_handover", _solve_apart,
                       ("{tmp}/left.yaml", LEFT_HANDOVER, "tms"))],
    "power_cord": [("power_cord", _solve_apart, (str(POWER_CORD),))],
    "cms_goal1": [("cms_goal1", _solve_apart, ("{tmp}/cms1.yaml", CMS_GOAL1, "cms"))],
    "example_plan_in_code": [("example/plan_in_code", _example_apart,
                              ("plan_in_code.py", "{tmp}/plan_in_code"))],
}
#: The order the worker takes the jobs in: task iv, much the longest, last, so that
#: the tests of the others run while it is solved; task iii after five others (a
#: plan must not depend on what ran before in the process).
_ORDER = ("left_handover", "power_cord", "solve/v", "cms_goal1", "solve/i",
          "solve/iii", "example/plan_in_code", "paper_handover", "solve/iv")
assert sorted(_ORDER) == sorted(job for jobs in BACKGROUND.values() for job, _, _ in jobs), \
    "every background job has its place in _ORDER (a job without one is never started)"


def _job_rank(item) -> int:
    """-1 for a test that takes no background result; else the worker's position of
    the last job it waits for: a test parametrized by ``task`` waits for that task's
    solve, one marked ``tasks(...)`` for those, any other test of ``solutions`` for
    all of them. (A test reading a task it does not declare only waits longer.)"""
    names = getattr(item, "fixturenames", ())
    ranks = [-1]
    for name in set(BACKGROUND) & set(names) - {"solutions"}:
        ranks += [_ORDER.index(job) for job, _, _ in BACKGROUND[name]]
    if "solutions" in names:
        task = getattr(getattr(item, "callspec", None), "params", {}).get("task")
        mark = item.get_closest_marker("tasks")
        tasks = [task] if task in SOLVED else list(mark.args) if mark else list(SOLVED)
        ranks += [_ORDER.index(f"solve/{t}") for t in tasks]
    return max(ranks)


def pytest_collection_modifyitems(items):
    """The tests that take results of the background jobs run last, in the order the
    worker finishes the jobs: the jobs run in a process of their own meanwhile
    (``_background``), while the other tests run."""
    items.sort(key=_job_rank)


@pytest.fixture(scope="session", autouse=True)
def _background(request, tmp_path_factory):
    """Starts, as the session starts, the expensive computations that the selected
    tests need (``BACKGROUND``) in one worker process, in the order ``_ORDER``: the
    benchmark tasks i-v (tms+ams), the paper workcell's handover job and the other
    shared solves.
    Yields job name -> async result."""
    import multiprocessing

    needed = {name for item in request.session.items for name in BACKGROUND
              if name in getattr(item, "fixturenames", ())}
    if not needed:
        yield {}
        return
    tmp = str(tmp_path_factory.mktemp("background"))
    jobs = {job: (fn, tuple(a.replace("{tmp}", tmp) if isinstance(a, str) else a
                            for a in args))
            for name in needed for job, fn, args in BACKGROUND[name]}
    pool = multiprocessing.get_context("spawn").Pool(1)
    results = {job: pool.apply_async(*jobs[job]) for job in _ORDER if job in jobs}
    yield results
    pool.terminate()  # a session ended early (-x, a selection) does not wait for it
    pool.join()


class _Solutions(Mapping):
    """Task name -> its tms+ams solution, waited for when first read (a test of one
    task runs as soon as that task is solved)."""

    def __init__(self, results) -> None:
        self._results = results
        self._got: dict[str, object] = {}

    def __getitem__(self, name: str):
        if name not in self._got:
            self._got[name] = _rebuilt(self._results[f"solve/{name}"].get(), TASKS[name])
        return self._got[name]

    def __iter__(self):
        return iter(SOLVED)

    def __len__(self) -> int:
        return len(SOLVED)


@pytest.fixture(scope="session")
def solutions(_background):
    """tms+ams plans of the benchmark tasks in ``SOLVED`` (solved once per test session, in a
    process of its own: each solve depends only on its scenario and seed, so the
    plans are those a solve in this process gives)."""
    return _Solutions(_background)


@pytest.fixture(scope="session")
def raw_iii(solutions):
    """Task iii's master plan with Alg. 1's own slider plan (no transitions handed
    over, no smoothing) and what the checks need: (solution, checks, samples, held,
    raw plan). Shared by the tests of Alg. 1 and of what follows it (session:
    one run of Alg. 1 over the whole plan)."""
    import numpy as np

    from tamp_tether.cable.ams import AMSPlanner
    from tamp_tether.cable.checks import CableChecks
    from tamp_tether.cable.hold import HoldTest, held_flags, hold_windows
    from tamp_tether.gadgets.registry import load_gadget
    from tamp_tether.solver import assistant_samples

    sol = solutions["iii"]
    w, sc, task = sol.world, sol.scenario, sol.task
    gadget = load_gadget(sc.gadget.type, dict(sc.gadget.params), sc.source)
    ams = AMSPlanner(CableChecks(w, gadget, np.random.default_rng(0)))
    samples = assistant_samples(w, task)
    windows = hold_windows(task.actions)
    held = held_flags(samples, windows)
    test = HoldTest(ams.checks).use(samples, windows)
    raw = ams.plan(samples, task.q_start, held, hold_ok=test)
    return sol, ams.checks, samples, held, raw


@pytest.fixture(scope="session")
def paper_handover(_background):
    """The job of the paper workcell's handover scenario (goal 4 from the start, no
    table spot both hands reach): (ok, reason, actions)."""
    return _background["paper_handover"].get()


@pytest.fixture(scope="session")
def drawn(tmp_path_factory):
    """The random suite's two tasks drawn twice from one seed (two lists of files, the
    second draw's work counted: a Counter; drawn here, not in the background worker:
    its jobs take as long as the rest)."""
    root = tmp_path_factory.mktemp("suite")
    tally = Counter()
    return (_draw(str(root / "a"), RANDOM_SUITE), _draw(str(root / "b"), RANDOM_SUITE, tally),
            tally)


@pytest.fixture(scope="session")
def left_handover(_background, tmp_path_factory):
    """The master alone (tms) on goal 4 with a regrasp spot on the right only: the
    left goal is reached by a handover in the air. (scenario, solution)."""
    sol = _background["left_handover"].get()
    p = tmp_path_factory.mktemp("left") / "left.yaml"
    p.write_text(LEFT_HANDOVER)
    sol = _rebuilt(sol, p)
    return sol.scenario, sol


@pytest.fixture(scope="session")
def cms_goal1(_background, tmp_path_factory):
    """The one-robot baseline CMS on goal 1 of the paper workcell: (scenario,
    solution)."""
    p = tmp_path_factory.mktemp("cms") / "cms1.yaml"
    p.write_text(CMS_GOAL1)
    sol = _rebuilt(_background["cms_goal1"].get(), p)
    return sol.scenario, sol


@pytest.fixture(scope="session")
def example_plan_in_code(_background):
    """``examples/plan_in_code.py`` run apart: (exit code, stdout, stderr, its output
    folder)."""
    return _background["example/plan_in_code"].get()


@pytest.fixture(scope="session")
def power_cord(_background):
    """The tms+ams solution of the shipped pulley scenario ``power_cord``."""
    return _rebuilt(_background["power_cord"].get(), POWER_CORD)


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
