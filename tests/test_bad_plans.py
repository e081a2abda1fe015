"""Bad plan files: ``validate`` and ``view`` answer each with one line naming the
file, the first bad key and what was expected (exit 2), a file without a plan
with its status and reason (exit 1), never with a traceback; and the plan reader
gives a plan or a PlanFileError for any input at all."""

import copy
import json
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import TASKS, WORKCELL
from tamp_tether.cli import main
from tamp_tether.errors import PlanFileError
from tamp_tether.export.plan_reader import parse_plan, read_plan
from tamp_tether.export.plan_schema import FORMAT

CORPUS = Path(__file__).parent / "bad_inputs" / "plans"
CASES = yaml.safe_load((CORPUS / "cases.yaml").read_text())


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """A real plan file (task iii, the master alone: a Δ plan, written in full)."""
    path = tmp_path_factory.mktemp("real") / "iii.plan.json"
    main(["solve", str(TASKS["iii"]), "--method", "tms", "--out", str(path)])
    text = path.read_text()
    return path, json.loads(text), text


def _answers(capsys, plan_file, tmp_path, scenario=TASKS["iii"], view_scenario=None):
    """{command: (exit code, stdout, stderr)} of ``validate``, ``view`` and ``export``
    on a file."""
    html = tmp_path / "replay.html"
    view = ["view", str(plan_file), "--html", str(html)]
    export = ["export", str(plan_file), "--bag", str(tmp_path / "plan.mcap")]
    if view_scenario is not None:
        view += ["--scenario", str(view_scenario)]
        export += ["--scenario", str(view_scenario)]
    out = {}
    for command, argv in (("validate", ["validate", str(scenario), str(plan_file)]),
                          ("view", view), ("export", export)):
        capsys.readouterr()
        code = main(argv)
        o, e = capsys.readouterr()
        out[command] = (code, o, e)
    return out


def _refused(capsys, plan_file, tmp_path, code, message, **kw):
    """The three commands refuse ``plan_file`` with exit ``code`` and one line on stderr:
    ``tamp-tether <command>: <file>: ...message...``; nothing else is written."""
    for command, (got, out, err) in _answers(capsys, plan_file, tmp_path, **kw).items():
        lines = err.strip().splitlines()
        assert len(lines) == 1, (command, err)
        assert "Traceback" not in err and "internal error" not in err
        assert lines[0].startswith(f"tamp-tether {command}: {plan_file}: "), lines[0]
        assert message in lines[0], (command, lines[0])
        assert got == code, (command, lines[0])
        assert out == ""
        assert not (tmp_path / "replay.html").exists()
        assert not (tmp_path / "plan.mcap").exists()
        assert not list(tmp_path.glob(".plan.mcap.*"))  # no temporary folder left


def test_the_corpus_lists_every_file_and_has_twenty_or_more():
    files = {p.name for p in CORPUS.iterdir()} - {"cases.yaml"}
    assert files == set(CASES)
    assert len(files) >= 20


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_plan_file_is_refused_in_one_line(name, capsys, tmp_path):
    case = CASES[name]
    _refused(capsys, CORPUS / name, tmp_path, case["exit"], f"{name}: {case['message']}")


def _at(plan, path):
    node = plan
    for k in path[:-1]:
        node = node[k]
    return node, path[-1]


def _set(path, value):
    def edit(plan):
        node, k = _at(plan, path)
        node[k] = value
    return edit


def _delete(path):
    def edit(plan):
        node, k = _at(plan, path)
        del node[k]
    return edit


def _pop(path):
    def edit(plan):
        node, k = _at(plan, path)
        node[k].pop()
    return edit


NAN, INF = float("nan"), float("inf")
P3 = ("trajectories", "master", "points", 3)


def _joints(plan):
    return len(plan["trajectories"]["master"]["joint_names"])


def _points(plan):
    return len(plan["trajectories"]["assistant"]["points"])


def _arm(plan):
    return len(plan["actions"][1]["segments"][0]["joints"])


def _t(plan, k):
    """The time of the assistant's point k (halfway between two for k + 0.5) [s]."""
    t = [p["time_from_start"] for p in plan["trajectories"]["assistant"]["points"]]
    return t[int(k)] if k == int(k) else (t[int(k)] + t[int(k) + 1]) / 2

# (id, the change to the real plan, what the line must say after the file's name)
VARIANTS = [
    ("points_a_string", _set(("trajectories", "master", "points"), "0 0 0"),
     'trajectories.master.points: expected an array of trajectory points, got the string '
     '"0 0 0"'),
    ("nan_position", _set((*P3, "positions", 2), NAN),
     "trajectories.master.points[3].positions[2]: expected a finite number, got NaN"),
    ("infinite_velocity", _set(("trajectories", "assistant", "points", 100, "velocities", 0),
                               INF),
     "trajectories.assistant.points[100].velocities[0]: expected a finite number, "
     "got Infinity"),
    ("nan_acceleration_after_a_nan_in_a_later_point",
     lambda p: (_set(("trajectories", "master", "points", 9, "positions", 0), NAN)(p),
                _set((*P3, "accelerations", 14), NAN)(p)),
     "trajectories.master.points[3].accelerations[14]: expected a finite number, got NaN"),
    ("infinite_tool_pose", _set(("samples", 10, "T_world_tool", 0, 3), -INF),
     "samples[10].T_world_tool[0][3]: expected a finite number, got -Infinity"),
    ("position_a_string", _set((*P3, "positions", 2), "0.5"),
     'trajectories.master.points[3].positions[2]: expected a finite number, got the '
     'string "0.5"'),
    ("position_true", _set((*P3, "positions", 2), True),
     "trajectories.master.points[3].positions[2]: expected a finite number, got true"),
    ("position_null", _set((*P3, "positions", 2), None),
     "trajectories.master.points[3].positions[2]: expected a finite number, got null"),
    ("positions_one_short", _pop((*P3, "positions")),
     lambda p: f"trajectories.master.points[3].positions: expected {_joints(p)} numbers (one "
     f"per trajectories.master.joint_names), got an array of {_joints(p) - 1} items"),
    ("point_without_velocities", _delete((*P3, "velocities")),
     "trajectories.master.points[3].velocities: expected an array of numbers, got nothing "
     "(the key is missing)"),
    ("point_with_an_unknown_key", _set((*P3, "effort"), [0.0]),
     "trajectories.master.points[3].effort: expected only the keys time_from_start, "
     "positions, velocities, accelerations, got an unknown key"),
    ("negative_time", _set((*P3, "time_from_start"), -1.0),
     "trajectories.master.points[3].time_from_start: expected a time ≥ 0 [s], got -1.0"),
    ("time_going_back", _set((*P3, "time_from_start"), 0.0),
     "trajectories.master.points[3].time_from_start: expected a time after the previous "
     "point's"),
    ("robots_on_two_clocks", lambda p: _set((*P3, "time_from_start"), _t(p, 2.5))(p),
     lambda p: f"trajectories.master.points[3].time_from_start: expected {_t(p, 3)} s (the "
     "time of trajectories.assistant.points[3]: the robots share one clock), got "
     f"{_t(p, 2.5)}"),
    ("a_robot_with_fewer_points", _pop(("trajectories", "master", "points")),
     lambda p: f"trajectories.master.points: expected {_points(p)} points (as many as "
     "trajectories.assistant.points: the robots share one clock), got an array of "
     f"{_points(p) - 1} items"),
    ("trajectory_of_an_unknown_joint", _set(("trajectories", "master", "joint_names", 0),
                                            "RARM_JOINT9"),
     'trajectories.master.joint_names[0]: expected a joint of "master" in joint_names '
     '(without the robot\'s prefix), got the string "RARM_JOINT9"'),
    ("no_trajectory", _set(("trajectories",), {}),
     "trajectories: expected an object of one trajectory per robot, got an empty object"),
    ("q_start_one_short", _pop(("q_start",)),
     lambda p: f"q_start: expected {len(p['q_start'])} numbers (one per joint_names), got an "
     f"array of {len(p['q_start']) - 1} items"),
    ("action_of_an_unknown_kind", _set(("actions", 2, "kind"), "teleport"),
     'actions[2].kind: expected one of "pick", "transfer", "place", "release", "regrasp", '
     '"handover", "cable_hold", "cable_release", "wind", "unwind", got the string "teleport"'),
    ("pick_without_a_grasp", _delete(("actions", 0, "grasp")),
     "actions[0].grasp: expected an index (an integer ≥ 0), got nothing (the key is missing)"),
    ("pick_of_a_grasp_not_in_grasps", _set(("actions", 0, "grasp"), 999),
     "actions[0].grasp: expected the index of one of grasps, got 999"),
    ("action_index_out_of_place", _set(("actions", 2, "index"), 1),
     "actions[2].index: expected 2 (its place in actions), got 1"),
    ("waypoint_one_short", _pop(("actions", 1, "segments", 0, "waypoints", 1)),
     lambda p: f"actions[1].segments[0].waypoints[1]: expected {_arm(p)} numbers (one per "
     f"segment's joints), got an array of {_arm(p) - 1} items"),
    ("segment_of_an_unknown_joint", _set(("actions", 1, "segments", 0, "joints", 0),
                                         "master/NOPE"),
     'actions[1].segments[0].joints[0]: expected a joint of joint_names, got the string '
     '"master/NOPE"'),
    ("segment_of_an_unknown_kind", _set(("actions", 1, "segments", 0, "kind"), "fly"),
     'actions[1].segments[0].kind: expected one of "free", "approach", "depart", "carry", '
     '"lift", "lower", got the string "fly"'),
    ("no_segment_at_all", lambda p: [a.update(segments=[]) for a in p["actions"]],
     "actions: expected actions with segments (the robots' moves), got no segment at all"),
    ("sample_cable_of_one_point", lambda p: p["samples"][4]["cable"].pop(),
     "samples[4].cable: expected a polyline: an array of at least 2 points, got an array of "
     "1 item"),
    ("sample_pose_of_three_rows", _pop(("samples", 10, "T_world_tool")),
     "samples[10].T_world_tool: expected a pose: a 4 x 4 array of numbers, got an array of 3 "
     "items"),
    ("sample_slider_of_two_numbers", _set(("samples", 3, "slider"), [0.5, 0.0]),
     "samples[3].slider: expected a point: an array of 3 numbers [m], got an array of 2 "
     "items"),
    ("sample_transition_a_string", _set(("samples", 2, "transition"), "yes"),
     'samples[2].transition: expected true or false, got the string "yes"'),
    ("sample_with_an_unknown_key", _set(("samples", 5, "colour"), "red"),
     "samples[5].colour: expected only the keys index, action, time, T_world_tool, holders, "
     "transition, slider, cable, got an unknown key"),
    ("no_sample", _set(("samples",), []),
     "samples: expected an array of samples, got an array of 0 items"),
    ("grasp_pose_with_nan", _set(("grasps", 7, "T_tool_tcp", 2, 2), NAN),
     "grasps[7].T_tool_tcp[2][2]: expected a finite number, got NaN"),
    ("two_grasps_with_one_index", _set(("grasps", 1, "index"), 0),
     "grasps[1].index: expected an index no other grasp has, got 0"),
    ("metrics_duration_a_string", _set(("metrics", "execution_duration"), "long"),
     'metrics.execution_duration: expected a time ≥ 0 [s], got the string "long"'),
    ("cable_verdict_with_nan", _set(("cable", "min_clearance"), NAN),
     "cable.min_clearance: expected a finite number or null, got NaN"),
    ("assistant_a_number", _set(("assistant",), 5),
     "assistant: expected the assistant's plan (an object), or null for a master-only "
     "method, got 5"),
    ("zeroed_content_hash", _set(("scenario", "content_hash"), "0" * 64),
     "scenario.content_hash: expected the sha256 of the scenario's content (64 lowercase hex "
     "digits, not all zero)"),
    ("invalid_without_violations", _set(("status",), "invalid"),
     "violations: expected a non-empty array of strings, got nothing (the key is missing)"),
    ("run_with_infinity", _set(("run", "wall_time"), INF),
     "run.wall_time: expected a finite number, got Infinity"),
]


@pytest.mark.parametrize("edit,message", [v[1:] for v in VARIANTS], ids=[v[0] for v in VARIANTS])
def test_bad_variant_of_a_real_plan_names_its_first_bad_key(real, tmp_path, capsys, edit,
                                                            message):
    _, plan, _ = real
    bad = copy.deepcopy(plan)
    edit(bad)
    path = tmp_path / "bad.plan.json"
    path.write_text(json.dumps(bad))  # NaN and Infinity as Python's json writes them
    text = message(plan) if callable(message) else message
    _refused(capsys, path, tmp_path, 2, f"{path}: {text}")


def test_a_real_plan_cut_short_is_a_truncated_file(real, tmp_path, capsys):
    _, _, text = real
    path = tmp_path / "cut.plan.json"
    path.write_text(text[: len(text) * 3 // 5])
    _refused(capsys, path, tmp_path, 2, "(file): expected a JSON plan file, got a text that "
             "ends early, a truncated file?")


@pytest.mark.parametrize("inside", ["0.", "e-", "-", "tr", "nul"])
def test_a_plan_cut_inside_a_number_or_word_is_a_truncated_file(real, tmp_path, capsys, inside):
    """Where the cut falls must not matter (the run object's digits move it from run
    to run): a file that ends inside a token is cut short, not malformed."""
    _, _, text = real
    at = text.index('"q_start":[') + len('"q_start":[')
    path = tmp_path / "cut.plan.json"
    path.write_text(text[:at] + ("1" if inside[0] == "e" else "") + inside)
    _refused(capsys, path, tmp_path, 2, "(file): expected a JSON plan file, got a text that "
             "ends early, a truncated file?")


def test_a_byte_that_is_not_utf8_is_named_with_its_offset(real, tmp_path, capsys):
    _, _, text = real
    data = text.encode()
    at = data.index(b"\"description\":\"pick") + 16
    path = tmp_path / "latin.plan.json"
    path.write_bytes(data[:at] + b"\xef" + data[at + 1:])
    _refused(capsys, path, tmp_path, 2, "(file): expected a JSON plan file (UTF-8 text), got "
             f"bytes that are not UTF-8 (0xef at byte {at})")


def test_an_overflowing_number_literal_is_not_finite(real, tmp_path, capsys):
    _, _, text = real
    path = tmp_path / "overflow.plan.json"
    path.write_text(text.replace('"q_start":[', '"q_start":[1e999,', 1))
    assert path.read_text() != text
    _refused(capsys, path, tmp_path, 2, "q_start[0]: expected a finite number, got Infinity")


def test_a_plan_for_another_scenario_is_refused(real, tmp_path, capsys):
    path, _, _ = real
    _refused(capsys, path, tmp_path, 2, "scenario.content_hash: expected", scenario=TASKS["ii"],
             view_scenario=TASKS["ii"])
    _refused(capsys, path, tmp_path, 2,
             "a plan made for scenario 'task_iii_mid_spot', not 'task_ii_mid_spot'",
             scenario=TASKS["ii"], view_scenario=TASKS["ii"])


def test_a_plan_for_an_earlier_content_of_its_scenario_is_refused(real, tmp_path, capsys):
    path, _, _ = real
    changed = tmp_path / "task_iii.yaml"
    changed.write_text(f"extends: {TASKS['iii']}\nname: task_iii_mid_spot\n"
                       "planner: {seed: 7}\n")
    _refused(capsys, path, tmp_path, 2,
             "a plan made for an earlier content of 'task_iii_mid_spot'",
             scenario=changed, view_scenario=changed)


def test_view_without_the_scenario_file_asks_for_it(real, tmp_path, capsys):
    _, plan, _ = real
    bad = copy.deepcopy(plan)
    del bad["scenario"]["file"]
    path = tmp_path / "nofile.plan.json"
    path.write_text(json.dumps(bad))
    capsys.readouterr()
    assert main(["view", str(path), "--html", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario.file: expected the scenario file the plan was made for " \
        "(or give --scenario)" in err[0]


@pytest.mark.parametrize("status", ["no_plan", "timeout"])
def test_a_file_without_a_plan_is_reported_with_its_status_and_reason(real, tmp_path, capsys,
                                                                       status):
    _, plan, _ = real
    keep = ("format", "tamp_tether_version", "package_versions", "scenario", "method", "seed")
    reason = "goal 2 (goal2): no path for master.rarm\n  after 3 replans"
    empty = {**{k: plan[k] for k in keep}, "status": status, "reason": reason,
             "run": {"wall_time": 61.2}}
    path = tmp_path / f"{status}.plan.json"
    path.write_text(json.dumps(empty))
    _refused(capsys, path, tmp_path, 1, f"{path}: status {status}, no plan in this file: goal 2 "
             "(goal2): no path for master.rarm after 3 replans")


def test_the_no_plan_file_solve_writes_is_reported_as_such(tmp_path, capsys):
    far = tmp_path / "far.yaml"
    far.write_text(f"extends: {WORKCELL}\ntask:\n  poses:\n"
                   "    start: {xyz: [0.40, -0.40, 0.935]}\n"
                   "    far: {xyz: [0.90, 0.0, 0.935]}\n"
                   "  goals: [far]\n")
    path = tmp_path / "far.plan.json"
    assert main(["solve", str(far), "--method", "tms", "--out", str(path)]) == 1
    assert json.loads(path.read_text())["status"] == "no_plan"
    _refused(capsys, path, tmp_path, 1, "status no_plan, no plan in this file: goal 1 (far)",
             scenario=far)


def test_an_invalid_plan_is_rechecked_and_drawn_with_a_note(real, tmp_path, capsys):
    _, plan, _ = real
    invalid = {**plan, "status": "invalid", "violations": ["t = 4.334 s  collision: x"]}
    path = tmp_path / "invalid.plan.json"
    path.write_text(json.dumps(invalid))
    answers = _answers(capsys, path, tmp_path)
    code, out, err = answers["validate"]  # re-checked as usual: this one breaks the limits
    assert code == 1 and out.startswith("INVALID: ") and err == ""
    code, out, err = answers["view"]
    assert code == 0 and err == "" and (tmp_path / "replay.html").stat().st_size > 0
    assert f"note: {path} has status invalid: the re-check rejected this plan (first: " \
        "t = 4.334 s  collision: x)" in out


def test_the_real_plan_is_read_as_written(real):
    path, plan, _ = real
    assert read_plan(path) == plan


def test_a_plan_written_before_samples_had_transition_and_slider_keys_still_reads(real):
    _, plan, _ = real
    old = copy.deepcopy(plan)
    for s in old["samples"]:
        s.pop("transition")
        s.pop("slider", None)
    assert parse_plan(json.dumps(old)) == old


# --- any input: a plan or a PlanFileError ------------------------------------------


@pytest.fixture(scope="module")
def mini(real):
    """The real plan made small (3 trajectory points, 3 samples, the grasps it uses,
    2 waypoints a segment), still a valid plan: JSON text to fuzz."""
    _, plan, _ = real
    p = copy.deepcopy(plan)
    for tr in p["trajectories"].values():
        tr["points"] = tr["points"][:3]
    p["samples"] = p["samples"][:3]
    used = {a["grasp"] for a in p["actions"] if "grasp" in a}
    p["grasps"] = [g for g in p["grasps"] if g["index"] in used]
    for a in p["actions"]:
        for s in a["segments"]:
            s["waypoints"] = s["waypoints"][:2]
    assert parse_plan(json.dumps(p)) == p
    return p


def _read_or_refused(data):
    try:
        plan = parse_plan(data, "fuzz.json")
    except PlanFileError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.json: ")
        return None
    assert isinstance(plan, dict) and plan["format"] == FORMAT
    return plan


_SCALARS = (st.none() | st.booleans() | st.integers() | st.just(10**400)
            | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20))
JSON = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.text(max_size=10), inner, max_size=4), max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_any_bytes_give_a_plan_or_a_plan_file_error(data):
    _read_or_refused(data)


@settings(max_examples=150, deadline=None)
@given(JSON)
def test_any_json_value_gives_a_plan_or_a_plan_file_error(value):
    _read_or_refused(json.dumps(value))
    _read_or_refused(json.dumps({"format": FORMAT, "status": "no_plan", "run": value}))


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_any_change_to_a_plan_gives_a_plan_or_a_plan_file_error(mini, data):
    plan = copy.deepcopy(mini)
    parent, key, node = None, None, plan
    while isinstance(node, (dict, list)) and node and data.draw(st.integers(0, 5)) > 0:
        key = data.draw(st.sampled_from(list(node) if isinstance(node, dict)
                                        else range(len(node))))
        parent, node = node, node[key]
    if parent is None:
        plan = data.draw(JSON)
    elif data.draw(st.booleans()):
        del parent[key]
    else:
        parent[key] = data.draw(JSON)
    got = _read_or_refused(json.dumps(plan))
    if got is not None:  # what it accepts has finite numbers only
        json.dumps(got, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_any_cut_of_a_plan_gives_a_plan_or_a_plan_file_error(mini, data):
    text = json.dumps(mini)
    cut = data.draw(st.integers(0, len(text)))
    got = _read_or_refused(text[:cut].encode())
    assert got is None or cut >= len(text.rstrip())
