"""`tamp-tether bench`: the table, its files, the OMPL benchmark log, the baselines."""

import csv
import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PAPER_TASKS, TASKS
from tamp_tether.bench import Run, ompl_log, table, task_ids
from tamp_tether.cli import main
from tamp_tether.methods import METHODS

IMPLEMENTED_METHODS = tuple(METHODS)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bench_iii(tmp_path_factory):
    """Every implemented method once on task iii's first goal (a file task_iii.yaml of
    its own: the task keeps its name; two processes at a time)."""
    out = tmp_path_factory.mktemp("bench")
    f = tmp_path_factory.mktemp("task") / "task_iii.yaml"
    f.write_text(f"extends: {TASKS['iii']}\ntask: {{goals: [goal2]}}\n")
    code = main(["bench", str(f), "--runs", "1", "--jobs", "2", "--out", str(out)])
    assert code == 0
    return out, json.loads((out / "bench.json").read_text())


def test_bench_prints_a_table_with_a_column_per_method(bench_iii, capsys):
    out, doc = bench_iii
    assert doc["methods"] == list(IMPLEMENTED_METHODS)
    row = doc["table"]["iii"]
    assert row["goals"] == "2"
    for m in IMPLEMENTED_METHODS:
        assert row[m]["symbol"] in ("○", "Δ", "×")
    runs = {r["method"]: r for r in doc["runs"]}
    assert set(runs) == set(IMPLEMENTED_METHODS)
    # the four-arm planner solves it; the master alone plans but the cable is not clear
    assert runs["tms+ams"]["symbol"] == "○" and runs["tms"]["symbol"] == "Δ"
    rows = list(csv.DictReader((out / "bench.csv").open()))
    assert len(rows) == len(IMPLEMENTED_METHODS)
    for r in doc["runs"]:  # every run left its plan file (no_plan ones too), and it parses
        plan = json.loads(Path(r["plan_file"]).read_text())
        assert plan["method"] == r["method"] and plan["seed"] == r["seed"]


def test_claimed_successes_pass_the_validator(bench_iii):
    _, doc = bench_iii
    for r in doc["runs"]:
        if r["symbol"] == "○":
            assert r["violations"] == 0, r


def test_cms_never_hands_over(bench_iii):
    _, doc = bench_iii
    cms = next(r for r in doc["runs"] if r["method"] == "cms")
    assert cms["handovers"] in (None, 0)
    if cms["symbol"] == "×":
        assert cms["reason"]  # a failure says why


def test_ompl_log_loads_into_a_planner_arena_database(bench_iii, tmp_path):
    out, doc = bench_iii
    db = tmp_path / "bench.db"
    r = subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(db),
                        str(out / "ompl" / "iii.log")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    con = sqlite3.connect(db)
    assert [n for (n,) in con.execute("SELECT name FROM experiments")] == ["task_iii"]
    planners = [n for (n,) in con.execute("SELECT name FROM plannerConfigs ORDER BY id")]
    assert planners == list(IMPLEMENTED_METHODS)
    rows = con.execute("SELECT p.name, r.solved, r.cable_clear FROM runs r "
                       "JOIN plannerConfigs p ON r.plannerid = p.id").fetchall()
    by = {name: (solved, clear) for name, solved, clear in rows}
    for run in doc["runs"]:
        assert by[run["method"]] == (int(run["symbol"] != "×"), int(run["symbol"] == "○"))


def test_a_crash_or_time_out_is_a_result():
    """The table and the log take runs that never produced a plan."""
    runs = [Run("x", "/s/task_x.yaml", "tms", 0, "timeout", "no result within 1 s", None, 1.0),
            Run("x", "/s/task_x.yaml", "tms", 1, "crash", "RuntimeError: boom", None, 0.5)]
    rows = table(runs, ["tms"], {"x": "1"})
    cell = rows["x"]["tms"]
    assert cell.symbol == "×" and cell.mean_time is None
    assert cell.statuses == {"timeout": 1, "crash": 1}
    log = ompl_log("x", runs, ["tms"], {"version": "0", "hostname": "h", "date": "d",
                                        "cpu": "c", "timeout": 1.0})
    assert "2 runs" in log and log.rstrip().endswith(".")


def test_bench_refuses_an_unknown_method(capsys):
    assert main(["bench", str(TASKS["iii"]), "--methods", "tms,magic"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--methods" in err[0] and "magic" in err[0]


def test_a_run_past_its_time_out_is_killed_and_recorded(tmp_path):
    code = main(["bench", str(TASKS["iii"]), "--methods", "tms", "--runs", "1",
                 "--timeout", "0.2", "--out", str(tmp_path)])
    assert code == 0
    doc = json.loads((tmp_path / "bench.json").read_text())
    (run,) = doc["runs"]
    assert run["status"] == "timeout" and run["symbol"] == "×"
    assert doc["table"]["iii"]["tms"]["statuses"] == {"timeout": 1}


def test_task_names_tell_apart_files_of_one_name_in_different_folders():
    ids = task_ids(["/a/balancer/task_i.yaml", "/a/mid_spot/task_i.yaml",
                    "/b/x/mid_spot/task_i.yaml", "/a/balancer/task_ii.yaml"])
    assert ids == {"/a/balancer/task_i.yaml": "balancer/i",
                   "/a/mid_spot/task_i.yaml": "a/mid_spot/i",
                   "/b/x/mid_spot/task_i.yaml": "x/mid_spot/i",
                   "/a/balancer/task_ii.yaml": "ii"}


def test_a_bench_of_two_tasks_of_one_name_keeps_both(tmp_path):
    """balancer/task_iii and mid_spot/task_iii: two rows, two run records, two logs."""
    paper, mid = PAPER_TASKS["iii"], TASKS["iii"]
    code = main(["bench", str(paper), str(mid), "--methods", "tms", "--runs", "1",
                 "--timeout", "0.2", "--out", str(tmp_path)])
    assert code == 0
    doc = json.loads((tmp_path / "bench.json").read_text())
    assert sorted(doc["table"]) == ["balancer/iii", "mid_spot/iii"]
    assert sorted({r["scenario"] for r in doc["runs"]}) == sorted(
        [str(paper.resolve()), str(mid.resolve())])
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        "balancer-iii_tms_0.json", "mid_spot-iii_tms_0.json"]
    assert sorted(p.name for p in (tmp_path / "ompl").iterdir()) == [
        "balancer-iii.log", "mid_spot-iii.log"]
