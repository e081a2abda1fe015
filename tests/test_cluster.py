"""`tamp-tether bench --scheduler` (a Dask cluster) and `--resume`."""

from __future__ import annotations

import json
import socket

import pytest

from conftest import TASKS
from tamp_tether.cli import main

TASK = str(TASKS["iii"])
ARGS = ["bench", TASK, "--methods", "tms", "--runs", "2"]
SAME = ("task", "method", "seed", "status", "reason", "handovers", "regrasps", "holds",
        "min_clearance", "violations", "symbol")


def _planned(path) -> dict:
    data = json.loads(path.read_text())
    data.pop("run")
    return data


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    assert main([*ARGS, "--jobs", "2", "--out", str(out)]) == 0
    return out


def test_a_cluster_bench_gives_the_local_bench(local, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert main([*ARGS, "--out", str(tmp_path), "--scheduler",
                     cluster.scheduler_address]) == 0
    here, there = (json.loads((d / "bench.json").read_text()) for d in (local, tmp_path))
    assert [{k: r[k] for k in SAME} for r in there["runs"]] == [
        {k: r[k] for k in SAME} for r in here["runs"]]
    assert {t: {m: c["symbol"] for m, c in row.items() if m != "goals"}
            for t, row in there["table"].items()} == {
        t: {m: c["symbol"] for m, c in row.items() if m != "goals"}
        for t, row in here["table"].items()}
    names = sorted(p.name for p in (local / "plans").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "plans").iterdir()) and len(names) == 2
    for name in names:
        assert _planned(tmp_path / "plans" / name) == _planned(local / "plans" / name)
    for r in there["runs"]:  # the plan files are this machine's, in OUT/plans
        assert r["plan_file"].startswith(str(tmp_path / "plans"))


def test_resume_runs_only_what_has_no_record(local, tmp_path, capsys):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(local, out)
    for f in (out / "runs").iterdir():  # the records name their plan files: here now
        rec = json.loads(f.read_text())
        rec["plan_file"] = str(out / "plans" / (f.stem + ".plan.json"))
        f.write_text(json.dumps(rec))
    kept = (out / "runs" / "iii_tms_0.json").read_text()
    (out / "runs" / "iii_tms_1.json").unlink()
    (out / "plans" / "iii_tms_1.plan.json").unlink()
    before = (out / "plans" / "iii_tms_0.plan.json").read_bytes()
    capsys.readouterr()
    assert main([*ARGS, "--jobs", "1", "--out", str(out), "--resume"]) == 0
    assert (out / "runs" / "iii_tms_0.json").read_text() == kept  # not run again
    assert (out / "plans" / "iii_tms_0.plan.json").read_bytes() == before
    assert _planned(out / "plans" / "iii_tms_1.plan.json") == _planned(
        local / "plans" / "iii_tms_1.plan.json")
    runs = json.loads((out / "bench.json").read_text())["runs"]
    assert [r["seed"] for r in runs] == [0, 1] and all(r["status"] == "cable_collision"
                                                       for r in runs)


def test_no_scheduler_at_the_address_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from tamp_tether import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 1.0)
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    capsys.readouterr()
    assert main([*ARGS, "--out", str(tmp_path), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scheduler: expected a Dask scheduler at" in err[0]
    assert "Traceback" not in err[0]


def test_resume_runs_a_crashed_or_timed_out_run_again(tmp_path):
    from tamp_tether.bench import Run, _load_record, _save_record

    plan = tmp_path / "plans" / "iii_tms_0.plan.json"
    plan.parent.mkdir()
    plan.write_text("{}")
    for status, taken in (("crash", False), ("timeout", False), ("cable_collision", True)):
        r = Run("iii", TASK, "tms", 0, status=status, plan_file=str(plan))
        _save_record(tmp_path, r)
        assert _load_record(tmp_path, Run("iii", TASK, "tms", 0)) is taken, status
