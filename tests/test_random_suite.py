"""`tamp-tether bench --random N`: drawn tasks, the suite file, the report."""

import json
import math

import pytest

from tamp_tether.bench import Run, table
from tamp_tether.check import CheckOptions, check_scenario
from tamp_tether.cli import main
from tamp_tether.scenario import load_scenario
from tamp_tether.suite import format_summary, summarize
from tamp_tether.world import build_world


def test_same_seed_and_suite_write_the_same_task_files(drawn):
    a, b, tally = drawn  # b's work was counted: counting does not change the draw
    assert [p.name for p in a] == ["random_000.yaml", "random_001.yaml"]
    assert [p.name for p in a] == [p.name for p in b]
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
    assert a[0].read_bytes() != a[1].read_bytes()
    # every task's three poses passed check, and each cell built
    assert tally["poses"] >= 2 * 3 and tally["variants"] >= 2


def test_every_drawn_pose_rests_face_down_and_passes_check(drawn):
    for path in drawn[0]:
        sc = load_scenario(path)  # the normal loader and its path rules
        assert len(sc.task.goals) == 2 and sc.workcell.obstacles
        world = build_world(sc)
        report = check_scenario(world, CheckOptions(method="tms+ams"))
        assert report.ok, path.read_text()
        depth = -world.tool.hull_points[:, 2].min()
        for name in (sc.task.start, *sc.task.goals):
            p = sc.task.poses[name]
            assert p.rpy[:2] == (0.0, 0.0) and -math.pi <= p.rpy[2] <= math.pi
            assert p.xyz[2] == pytest.approx(world.table.top + depth, abs=1e-6)


@pytest.mark.parametrize("text, key", [
    ("obstacle: {count: 1}\n", "obstacle"),
    ("obstacles: {count: two}\n", "obstacles.count"),
    ("obstacles: {count: 1, sizes: [0.1, 0.1, 0.1]}\n", "obstacles.sizes"),
    ("anchors: [0.7, 0.0, 1.8]\n", "anchors"),
    ("tools: [{scenario: missing.yaml}]\n", "tools[0].scenario"),
    ("tools: [{shape: box}]\n", "tools[0].shape"),
    ("base: nowhere.yaml\n", "base"),
])
def test_bad_suite_file_exits_2_with_one_line_naming_file_and_key(tmp_path, capsys, text,
                                                                 key):
    f = tmp_path / "bad_suite.yaml"
    f.write_text(text)
    code = main(["bench", "--random", "1", "--suite", str(f), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(f) in err and f": {key}: " in err
    assert not (tmp_path / "o" / "tasks").exists()  # stopped before any draw


def test_missing_suite_file_exits_2(tmp_path, capsys):
    f = tmp_path / "nope.yaml"
    assert main(["bench", "--random", "1", "--suite", str(f), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(f) in err


def test_ratio_counts_tasks_where_tms_plans():
    runs = [Run("a", "a.yaml", "tms", 0, "cable_collision"),
            Run("a", "a.yaml", "tms+ams", 0, "success"),
            Run("b", "b.yaml", "tms", 0, "cable_collision"),
            Run("b", "b.yaml", "tms+ams", 0, "no_plan", "no master hand at goal2"),
            Run("c", "c.yaml", "tms", 0, "no_plan", "no master hand at goal3"),
            Run("c", "c.yaml", "tms+ams", 0, "success")]
    methods = ["tms+ams", "tms"]
    s = summarize(runs, table(runs, methods, {}), methods)
    assert s["ratio"] == (1, 2)  # c is not counted: tms does not plan it
    assert s["counts"]["tms+ams"] == {"○": 2, "Δ": 0, "×": 1}
    assert s["reasons"][0]["reason"] == "no master hand at goalN"
    text = format_summary(s, methods)
    assert "tms+ams ○ / tasks where tms plans (○ or Δ): 1/2 = 50 %" in text


@pytest.mark.slow
def test_tiny_random_bench_writes_the_table_and_the_ratio_line(tmp_path, capsys):
    out = tmp_path / "rs"
    code = main(["bench", "--random", "1", "--goals", "1", "--methods", "tms", "--runs", "1",
                 "--jobs", "1", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    assert "random_000" in printed and "TMS" in printed
    assert "ratio tms+ams ○ / tasks where tms plans (○ or Δ):" in printed
    assert (out / "tasks" / "random_000.yaml").is_file()
    doc = json.loads((out / "bench.json").read_text())
    assert doc["random"]["tasks"] == 1 and doc["random"]["goals"] == 1
    assert [r["task"] for r in doc["runs"]] == ["random_000"]
