import json
import math
import subprocess
import sys

import pytest
import yaml

from conftest import SCENARIOS, TASKS, WORKCELL
from tamp_tether.errors import ScenarioError
from tamp_tether.scenario import load_scenario


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _over(tmp_path, overrides: str):
    """A scenario that extends the benchmark workcell and overrides some keys."""
    return _write(tmp_path, f"extends: {WORKCELL}\n{overrides}")


def test_tasks_extend_the_shared_workcell():
    sc = load_scenario(TASKS["ii"])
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


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_key_and_expectation(tmp_path, case):
    text, key, expected = BAD[case]
    standalone = case in ("malformed yaml", "not a mapping")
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
        standalone = case in ("malformed yaml", "not a mapping")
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
