"""The bad-input corpus: every scenario and robot model folder under
``tests/bad_inputs/scenarios/`` and ``tests/bad_inputs/robots/`` through the CLI.

A case is a ``<name>.yaml`` scenario, or a folder holding ``scenario.yaml`` (and the
files it uses: a base file, a mesh, a robot model folder's ``robot.yaml`` and URDF).
What it must produce is written in its header comments, or in ``expected.yaml``
beside it (for a file that cannot hold comments)::

    # expect: <a substring of the one-line message>     (one line each, all must appear)
    # file: <a file of the case the message must name> (default: the scenario file)

Each case must give, for ``check`` and for ``solve`` (which must fail before
planning): exit code 2, exactly one line on stderr naming the file, every expected
substring, no traceback, nothing on stdout and no file written.
"""

from __future__ import annotations

import tracemalloc
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from tamp_tether.cli import main
from tamp_tether.errors import ScenarioError
from tamp_tether.scenario import load_scenario
from tamp_tether.scenario.safeyaml import MAX_FILE_BYTES

CORPUS = Path(__file__).resolve().parent / "bad_inputs"


@dataclass(frozen=True)
class Case:
    name: str
    scenario: Path
    expect: tuple[str, ...]
    names_file: Path | None  # the file the message must name (None: robots with no file)


def _case(name: str, scenario: Path) -> Case:
    folder = scenario.parent
    sidecar = folder / "expected.yaml"
    if scenario.name == "scenario.yaml" and sidecar.is_file():
        spec = yaml.safe_load(sidecar.read_text())
        expect, file = tuple(spec["expect"]), spec.get("file")
    else:
        head = scenario.read_bytes().decode("utf-8", "replace").splitlines()
        expect = tuple(ln.split(":", 1)[1].strip() for ln in head if ln.startswith("# expect:"))
        files = [ln.split(":", 1)[1].strip() for ln in head if ln.startswith("# file:")]
        file = files[0] if files else None
    names = (folder / file) if file else scenario
    if file == "None":
        names = None
    return Case(name, scenario, expect, names)


def _cases() -> list[Case]:
    out = []
    for kind in ("scenarios", "robots"):
        for p in sorted((CORPUS / kind).iterdir()):
            if p.suffix == ".yaml":
                out.append(_case(f"{kind}/{p.stem}", p))
            elif (p / "scenario.yaml").is_file():
                out.append(_case(f"{kind}/{p.name}", p / "scenario.yaml"))
    return out


CASES = _cases()


def test_the_corpus_is_large_and_every_case_says_what_it_expects():
    assert len(CASES) >= 45
    assert sum(c.name.startswith("robots/") for c in CASES) >= 20
    for c in CASES:
        assert c.expect, f"{c.name}: no '# expect:' line"


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def _assert_one_line_exit_2(case: Case, rc: int, out: str, err: str) -> None:
    lines = err.strip().splitlines()
    assert rc == 2, f"{case.name}: exit {rc}, stderr: {err[:500]}"
    assert len(lines) == 1, f"{case.name}: {len(lines)} lines on stderr: {err[:500]}"
    assert "Traceback" not in err and "internal error" not in err
    assert out == "", f"{case.name}: wrote on stdout: {out[:300]}"
    for s in case.expect:
        assert s in lines[0], f"{case.name}: {s!r} not in: {lines[0]}"
    if case.names_file is not None:
        named = str(case.names_file.resolve()) in lines[0] or str(case.names_file) in lines[0]
        assert named, f"{case.name}: the message does not name {case.names_file}: {lines[0]}"


def _no_files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_check_answers_one_line_exit_2(case, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, err = _run(["check", str(case.scenario)], capsys)
    _assert_one_line_exit_2(case, rc, out, err)
    assert _no_files(tmp_path) == []


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_solve_fails_before_planning_and_writes_nothing(case, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plan = tmp_path / "plan.json"
    rc, out, err = _run(["solve", str(case.scenario), "--out", str(plan), "--html",
                         str(tmp_path / "replay.html")], capsys)
    _assert_one_line_exit_2(case, rc, out, err)
    assert _no_files(tmp_path) == []


def test_corpus_files_are_unchanged_by_the_runs():
    """No case writes into the corpus (a probe file, a cache)."""
    stray = [p for p in CORPUS.rglob("*") if p.name.startswith(".tamp-tether")]
    assert stray == []


# --- bounds: memory (the times: benchmarks/bench_bad_inputs.py) -------------------
BOUNDED = ["scenarios/alias_bomb_under_description", "scenarios/alias_bomb_under_gadget",
           "scenarios/alias_bomb_in_list", "scenarios/merge_key_bomb",
           "scenarios/deep_flow_nesting", "scenarios/deep_nesting_through_aliases",
           "scenarios/integer_of_5000_digits", "robots/robot_yaml_alias_bomb",
           "robots/urdf_entity_bomb"]


def _peak(fn) -> float:
    """Peak Python memory [MB] of ``fn()``, which must raise. Tests bound memory, not
    time (a time bound fails on a loaded machine; the benchmark prints the times)."""
    tracemalloc.start()
    try:
        with pytest.raises(Exception):  # noqa: B017 - which one: the CLI tests above
            fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize("name", BOUNDED)
def test_bounded_memory_for_bombs(name):
    case = next(c for c in CASES if c.name == name)
    if name.startswith("robots/"):
        from tamp_tether.world import build_world

        sc = load_scenario(case.scenario)
        peak = _peak(lambda: build_world(sc))
    else:
        peak = _peak(lambda: load_scenario(case.scenario))
    assert peak < 100.0, peak


def test_an_oversized_scenario_is_refused_before_it_is_parsed(tmp_path, capsys):
    """A 1.2 MB scenario (valid YAML: a long comment) is refused by its size, before
    the parser holds more than a few copies of it."""
    p = tmp_path / "big.yaml"
    p.write_text("# " + "x" * (MAX_FILE_BYTES + 200_000) + "\nschema_version: 1\n")
    assert _peak(lambda: load_scenario(p)) < 20.0
    with pytest.raises(ScenarioError, match=r"at most 1 MB"):
        load_scenario(p)
    rc, _, err = _run(["check", str(p)], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and str(p) in err


def dense_scenario(path: Path) -> Path:
    """A scenario just under the size limit, full of values (refused by the value count)."""
    row = "[0.1, 0.2, 0.3]"
    n = (MAX_FILE_BYTES - 100) // (len(row) + 2)
    path.write_text("x: [" + ", ".join([row] * n) + "]\n")
    return path


def test_a_1mb_scenario_at_the_limit_is_refused_by_its_value_count(tmp_path):
    p = dense_scenario(tmp_path / "dense.yaml")
    assert p.stat().st_size <= MAX_FILE_BYTES
    with pytest.raises(ScenarioError, match=r"value"):
        load_scenario(p)
    assert _peak(lambda: load_scenario(p)) < 200.0


# --- command-line arguments --------------------------------------------------------
SCENARIO = str(CORPUS.parents[1] / "scenarios" / "balancer" / "task_i.yaml")
ARGS = {
    "seed -1": (["solve", SCENARIO, "--seed", "-1"], "--seed: expected an integer 0 <= seed"),
    "seed 2^64": (["solve", SCENARIO, "--seed", str(2**64)], "< 2^32"),
    "seed 2**64": (["solve", SCENARIO, "--seed", "2**64"], "< 2^32"),
    "seed words": (["solve", SCENARIO, "--seed", "forty"], "< 2^32"),
    "max-lines -5": (["validate", SCENARIO, "p.json", "--max-lines", "-5"],
                     "--max-lines: expected an integer >= 0"),
    "empty methods": (["bench", SCENARIO, "--methods", ""], "--methods: expected a comma"),
    "only commas": (["bench", SCENARIO, "--methods", " , ,"], "--methods: expected a comma"),
    "unknown method": (["bench", SCENARIO, "--methods", "tms,magic"], "magic"),
    "out is a folder": (["solve", SCENARIO, "--out", "{tmp}"], "--out: expected a file to write"),
    "out in a missing folder": (["solve", SCENARIO, "--out", "{tmp}/no/such/p.json"],
                                "--out: expected a file in an existing folder"),
    "out in /proc": (["solve", SCENARIO, "--out", "/proc/p.json"],
                     "--out: expected a path this user may write"),
    "html in a missing folder": (["solve", SCENARIO, "--html", "{tmp}/no/r.html"],
                                 "--html: expected a file in an existing folder"),
    "view png into a folder": (["view", "p.json", "--png", "{tmp}"],
                               "--png: expected a file to write"),
    "bench out is a file": (["bench", SCENARIO, "--out", "{tmp}/f.txt"],
                            "--out: expected a folder to write into"),
    "unknown command": (["sovle", SCENARIO], "invalid choice: 'sovle'"),
}


@pytest.mark.parametrize("name", sorted(ARGS))
def test_bad_arguments_are_one_line_exit_2_before_any_work(name, capsys, tmp_path,
                                                           monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f.txt").write_text("a file\n")
    argv, expect = ARGS[name]
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    import tamp_tether.world.world as world_mod

    def no_world(*args, **kwargs):  # refused before any robot model is loaded
        raise AssertionError("a world was built for bad arguments")

    monkeypatch.setattr(world_mod, "_load_models", no_world)
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and expect in err, (rc, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert _no_files(tmp_path) == ["f.txt"]


def test_scenario_seed_bounds_match_the_cli(tmp_path):
    from conftest import WORKCELL

    p = tmp_path / "s.yaml"
    p.write_text(f"extends: {WORKCELL}\nplanner: {{seed: {2**32 - 1}}}\n")
    assert load_scenario(p).planner.seed == 2**32 - 1
    p.write_text(f"extends: {WORKCELL}\nplanner: {{seed: {2**32}}}\n")
    with pytest.raises(ScenarioError, match=r"planner.seed: expected an integer >= 0 and "
                                            r"< 4294967296"):
        load_scenario(p)
