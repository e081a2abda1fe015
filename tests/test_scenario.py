import copy
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import PAPER_TASKS, ROOT, SCENARIOS, TASKS, WORKCELL
from tamp_tether.errors import RobotModelError, ScenarioError
from tamp_tether.scenario import Scenario, load_scenario


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _over(tmp_path, overrides: str):
    """A scenario that extends the benchmark workcell and overrides some keys."""
    return _write(tmp_path, f"extends: {WORKCELL}\n{overrides}")


def test_tasks_extend_the_shared_workcell():
    sc = load_scenario(PAPER_TASKS["ii"])
    assert sc.name == "task_ii"
    assert sc.task.goals == ("goal3", "goal2", "goal5")
    assert sc.robots.assistant is not None
    assert sc.gadget.type == "balancer" and "anchor" in sc.gadget.params
    assert sc.cable.omega == pytest.approx(0.325)
    assert sc.cable.theta == pytest.approx((math.radians(30), math.radians(60)))


def test_candidate_directions_are_the_13_of_algorithm_1(scenario):
    d = scenario.candidate_directions()
    assert d.shape == (13, 3)
    assert d[0].tolist() == [0.0, 0.0, 1.0]
    assert all(abs(1 - sum(v * v for v in row)) < 1e-12 for row in d)


def test_unit_strings_are_converted_to_si(tmp_path):
    sc = load_scenario(_over(tmp_path, 'cable: {omega: "325 mm", max_bend: "90 deg"}\n'))
    assert sc.cable.omega == pytest.approx(0.325)
    assert sc.cable.max_bend == pytest.approx(math.pi / 2)


def test_content_hash_is_stable_and_tracks_content(tmp_path):
    a = load_scenario(TASKS["i"]).content_hash
    assert a == load_scenario(TASKS["i"]).content_hash
    assert a != load_scenario(TASKS["ii"]).content_hash


BAD = {
    "missing file": ("extends: nowhere.yaml\n", "extends", "an existing file"),
    "malformed yaml": ("a: [1,\n", "", "valid YAML (line"),
    "not a mapping": ("- 1\n- 2\n", "", "a YAML mapping"),
    "unknown top-level key": ("cabel: {radius: 0.004}\n", "cabel", "one of: schema_version"),
    "unknown nested key": ("cable: {radius: 0.004, colour: red}\n", "cable.colour",
                           "a known key at cable"),
    "wrong type": ("planner: {seed: fast}\n", "planner.seed", "an integer"),
    "wrong vector length": ("robots: {master: {base: {xyz: [0, 0]}}}\n",
                            "robots.master.base.xyz", "a list of 3"),
    "wrong unit": ('cable: {omega: "30 deg"}\n', "cable.omega", "a length [m]"),
    "implausible value (mm given as m)": ("cable: {radius: 4}\n", "cable.radius", "<= 0.05"),
    "negative length": ("cable: {slider: {size: [0.03, -0.03, 0.03]}}\n",
                        "cable.slider.size[1]", "> 0"),
    "unknown method": ("planner: {method: magic}\n", "planner.method", "one of 'tms+ams'"),
    "goal not among poses": ("task: {goals: [goal1, goal9]}\n", "task.goals[1]",
                             "the name of a pose"),
    "start not among poses": ("task: {start: nowhere}\n", "task.start", "the name of a pose"),
    "empty goal list": ("task: {goals: []}\n", "task.goals", "at least one goal"),
    "shape missing its size": ("tool: {shapes: [{shape: box}]}\n", "tool.shapes[0].size",
                               "a value for a box"),
    "shape with a foreign field": (
        "tool: {shapes: [{shape: sphere, radius: 0.02, size: [1, 1, 1]}]}\n",
        "tool.shapes[0].size", "no 'size' for a sphere"),
    "unknown robot model": ("robots: {master: {model: pr2}}\n", "robots.master.model",
                            "available: nextage"),
    "unknown home joint": ("robots: {master: {home: {ELBOW: 0.1}}}\n",
                           "robots.master.home.ELBOW", "a joint of nextage"),
    "bad schema version": ("schema_version: 2\n", "schema_version", "one of 1"),
    "two cable ends": ("cable: {hand: {arm: rarm, attach: {xyz: [0, 0, -0.06]}}}\n",
                       "cable.hand", "exactly one cable end"),
    "no cable end": ("tool: {cable_attach: null}\n", "tool.cable_attach",
                     "exactly one cable end"),
    "cable on an unknown hand": (
        "tool: {cable_attach: null}\ncable: {hand: {arm: head, attach: {xyz: [0, 0, 0]}}}\n",
        "cable.hand.arm", "one of 'rarm'"),
}


STANDALONE = ("malformed yaml", "not a mapping", "missing file")  # no extends of the workcell


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_key_and_expectation(tmp_path, case):
    text, key, expected = BAD[case]
    standalone = case in STANDALONE
    path = _write(tmp_path, text) if standalone else _over(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        sc = load_scenario(path)
        if case in ("unknown robot model", "unknown home joint"):
            from tamp_tether.world import build_world

            build_world(sc)
    e = err.value
    assert e.key == key
    assert expected in str(e)
    assert str(path) in str(e) or (case == "missing file" and str(path) in e.file)


def test_each_bad_input_gets_its_own_message(tmp_path):
    messages = set()
    for i, case in enumerate(sorted(BAD)):
        text, _, _ = BAD[case]
        d = tmp_path / str(i)
        d.mkdir()
        standalone = case in STANDALONE
        path = _write(d, text) if standalone else _over(d, text)
        try:
            sc = load_scenario(path)
            from tamp_tether.world import build_world

            build_world(sc)
        except ScenarioError as e:
            messages.add(str(e).replace(str(d), ""))
    assert len(messages) == len(BAD) >= 10


def test_error_in_a_base_file_names_the_base_file(tmp_path):
    base = _write(tmp_path, yaml.safe_dump({"extends": str(WORKCELL),
                                            "cable": {"radius": "big"}}), "base.yaml")
    child = _write(tmp_path, "extends: base.yaml\nname: child\n", "child.yaml")
    with pytest.raises(ScenarioError) as err:
        load_scenario(child)
    assert err.value.file == str(base.resolve()) and err.value.key == "cable.radius"


def test_extends_cycle_is_an_error(tmp_path):
    _write(tmp_path, "extends: b.yaml\n", "a.yaml")
    _write(tmp_path, "extends: a.yaml\n", "b.yaml")
    with pytest.raises(ScenarioError, match="no cycle of extends"):
        load_scenario(tmp_path / "a.yaml")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "tamp_tether.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_bad_input_is_one_line_exit_2_no_traceback(tmp_path):
    path = _over(tmp_path, "cable: {radius: 4}\n")
    out = _cli("check", str(path))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert str(path) in lines[0] and "cable.radius" in lines[0]


def test_cli_missing_file_exit_2(tmp_path):
    out = _cli("check", str(tmp_path / "absent.yaml"))
    assert out.returncode == 2 and "absent.yaml" in out.stderr and "Traceback" not in out.stderr


def test_schema_command_prints_a_json_schema_of_the_format():
    out = _cli("schema")
    assert out.returncode == 0
    schema = json.loads(out.stdout)
    props = schema["properties"]
    assert {"schema_version", "robots", "tool", "cable", "gadget", "task", "planner"} <= set(props)
    assert schema["additionalProperties"] is False
    assert "omega" in props["cable"]["properties"]
    assert "extends" in props and "source" not in props


def test_shipped_scenarios_validate_against_the_schema_shape():
    """Every shipped scenario loads (the loader is the schema's executable form)."""
    shipped = sorted(SCENARIOS.rglob("*.yaml"))
    assert set(TASKS.values()) <= set(shipped) and len(shipped) >= 10
    for path in shipped:
        load_scenario(path)


# --- bounds, duplicates and where files may be ----------------------------------------
def test_anchors_aliases_and_merge_keys_within_bounds_still_load(tmp_path):
    sc = load_scenario(_over(tmp_path, "task:\n  poses:\n"
                             "    start: &p {xyz: [0.4, -0.4, 0.935]}\n"
                             "    goal1: {<<: *p, rpy: [0, 0, 1]}\n"
                             "    goal2: *p\n"))
    poses = sc.task.poses
    assert poses["goal1"].xyz == poses["goal2"].xyz == poses["start"].xyz == (0.4, -0.4, 0.935)
    assert poses["goal1"].rpy == (0, 0, 1)


def test_a_duplicate_key_names_the_file_the_key_and_both_lines(tmp_path):
    p = _over(tmp_path, "cable:\n  radius: 0.004\n  radius: 0.005\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert err.value.file == str(p) and err.value.key == "cable.radius"
    assert "again at line 4 (first at line 3)" in str(err.value)


def test_extends_outside_the_tree_needs_TAMP_TETHER_PATH(tmp_path, monkeypatch):
    from tamp_tether.scenario.paths import ENV

    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "base.yaml").write_text(f"extends: {WORKCELL}\nname: base\n")
    (tmp_path / "job").mkdir()
    child = _write(tmp_path / "job", "extends: ../lib/base.yaml\nname: child\n")
    monkeypatch.delenv(ENV, raising=False)
    with pytest.raises(ScenarioError) as err:
        load_scenario(child)
    assert err.value.key == "extends" and "TAMP_TETHER_PATH" in str(err.value)
    monkeypatch.setenv(ENV, os.pathsep.join(["/nonexistent", str(tmp_path / "lib")]))
    assert load_scenario(child).name == "child"


def test_robot_model_names_are_searched_in_TAMP_TETHER_PATH(tmp_path, monkeypatch):
    from tamp_tether.scenario.paths import ENV
    from tamp_tether.world.robot_model import load_robot_model

    shutil.copytree(ROOT / "robots" / "nextage", tmp_path / "robots" / "mybot",
                    ignore=shutil.ignore_patterns("*.py"))
    with pytest.raises(RobotModelError, match=r"'mybot' not found \(available: nextage"):
        load_robot_model("mybot", "gripper")
    monkeypatch.setenv(ENV, str(tmp_path))
    m = load_robot_model("mybot", "gripper")
    assert m.urdf_path == tmp_path / "robots" / "mybot" / "robot.urdf"


def test_shipped_scenarios_are_found_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("scenarios/balancer/task_i.yaml", "balancer/task_i.yaml", "balancer/task_i"):
        assert Path(load_scenario(name).source) == PAPER_TASKS["i"]
    with pytest.raises(ScenarioError, match="an existing file"):
        load_scenario("balancer/task_ix.yaml")


@pytest.mark.slow
def test_a_built_wheel_carries_the_robots_and_scenarios(tmp_path):
    """`pip install .` (not editable): the wheel holds robots/ and scenarios/ as
    tamp_tether/_data/, and the installed package finds them from another folder."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("tamp_tether", "robots", "scenarios"):
        shutil.copytree(ROOT / name, src / name,
                        ignore=shutil.ignore_patterns("__pycache__", "_data"))
    for name in ("setup.py", "pyproject.toml", "README.md", "MANIFEST.in"):
        shutil.copy(ROOT / name, src / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                        str(tmp_path / "dist"), str(src)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("tamp_tether-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    assert "tamp_tether/_data/robots/nextage/robot.urdf" in names
    assert "tamp_tether/_data/scenarios/balancer/task_i.yaml" in names
    assert "tamp_tether/_data/scenarios/pulley/suction_stack.yaml" in names
    target = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(target), str(wheel)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    probe = ("import tamp_tether, tamp_tether.scenario.paths as p;"
             "from tamp_tether.scenario import load_scenario;"
             "from tamp_tether.world.robot_model import load_robot_model;"
             "print(tamp_tether.__file__); print(p.data_root());"
             "print(load_scenario('balancer/task_i.yaml').source);"
             "print(load_robot_model('nextage', 'gripper').urdf_path)")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                       cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(target)}, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.splitlines()
    data = target / "tamp_tether" / "_data"
    assert lines == [str(target / "tamp_tether" / "__init__.py"), str(data),
                     str(data / "scenarios" / "balancer" / "task_i.yaml"),
                     str(data / "robots" / "nextage" / "robot.urdf")]


# --- property: any YAML gives a Scenario or a ScenarioError -----------------------------
def _load_text(text: str):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.yaml"
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            return load_scenario(p)
        except ScenarioError as exc:
            return exc


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=300))
def test_any_text_gives_a_scenario_or_a_scenario_error(text):
    assert isinstance(_load_text(text), Scenario | ScenarioError)


TOKENS = ["a", "name", "tool", "extends", "schema_version", ": ", ":", "- ", "\n", "  ",
          "&x ", "*x", "&y ", "*y", "[", "]", "{", "}", ", ", "<<: ", "? ", "---\n", "!!str ",
          "!!int ", "!!binary ", "!!set ", "1", "-1", "0x1F", "1e999", ".nan", "'q'", '"\\0"',
          "yes", "null", "2024-13-45", "#c", "|\n", ">\n", "\t", "%YAML 1.1\n"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_any_yaml_shaped_text_gives_a_scenario_or_a_scenario_error(tokens):
    assert isinstance(_load_text("".join(tokens)), Scenario | ScenarioError)


_LEAF = (st.none() | st.booleans() | st.integers(-(10**30), 10**30)
         | st.sampled_from([2**32, 2**64, -1, 0, 1]) | st.floats()
         | st.text(max_size=12) | st.sampled_from(["30 deg", "325 mm", "1 furlong", "..",
                                                   "/etc/passwd", "nextage", "goal1", "box"]))
_VALUE = st.recursive(_LEAF, lambda inner: st.lists(inner, max_size=4)
                      | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)
_BASE = yaml.safe_load(WORKCELL.read_text())


def _paths(node, prefix=()):
    yield prefix
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(
        node, list) else ()
    for k, v in items:
        yield from _paths(v, (*prefix, k))


_ALL_PATHS = list(_paths(_BASE))[1:]


def _leaf(path):
    node = _BASE
    for k in path:
        node = node[k]
    return node


# numbers (and numbers with units) replaced by other numbers: mostly loads, reaches the world
_NUMBER_PATHS = [p for p in _ALL_PATHS
                 if (isinstance(_leaf(p), int | float) and not isinstance(_leaf(p), bool))
                 or (isinstance(_leaf(p), str) and _leaf(p).endswith(" deg"))]
_EDIT = (st.tuples(st.sampled_from(_ALL_PATHS), st.none() | _VALUE)
         | st.tuples(st.sampled_from(_NUMBER_PATHS),
                     st.floats(-3, 3) | st.sampled_from([0, 1e-9, 1e9, float("nan")])))


@settings(max_examples=300, deadline=None)
@given(st.lists(_EDIT, min_size=1, max_size=3))
@example([(("tool",), {"]": None})])  # a key ending in "]" (found by a random run)
@example([(("cable",), []), (("cable", "radius"), None)])  # a key into a list (the test's own bug)
def test_any_mutated_scenario_gives_a_world_or_a_typed_error(edits):
    """Replace (or, for None, delete) values of the shipped workcell; then load it and
    build what `check` and `solve` build first: a result or a TampTetherError, never
    another exception."""
    from tamp_tether.errors import TampTetherError
    from tamp_tether.gadgets.registry import scenario_gadget
    from tamp_tether.world import build_world

    raw = copy.deepcopy(_BASE)
    for path, value in edits:
        node = raw
        for k in path[:-1]:
            try:
                node = node[k]
            except (KeyError, IndexError, TypeError):
                break
        else:
            if isinstance(node, dict) and value is None:
                node.pop(path[-1], None)
            elif isinstance(node, dict) or (isinstance(node, list) and isinstance(
                    path[-1], int) and path[-1] < len(node)):
                node[path[-1]] = value
    result = _load_text(yaml.safe_dump(raw))
    if isinstance(result, Scenario):
        try:
            scenario_gadget(result)
            build_world(result)
        except TampTetherError:
            pass
    else:
        assert isinstance(result, ScenarioError)
