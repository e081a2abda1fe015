"""The job `solve` runs: the plan file's status is the verdict of the re-check, never a
success the validator rejects; everything but `run` is reproducible."""

from __future__ import annotations

import json

import pytest

from conftest import SCENARIOS
from tamp_tether import job as job_module
from tamp_tether.cli import main
from tamp_tether.validator import Report, Violation

# the quickest four-arm plan of the shipped scenarios (suction cup, pulley)
QUICK = SCENARIOS / "pulley" / "suction_stack.yaml"


@pytest.fixture(scope="module")
def quick_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("job") / "stack.plan.json"
    assert main(["solve", str(QUICK), "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_a_validated_plan_is_a_success_with_its_run_apart(quick_plan):
    assert quick_plan["status"] == "success" and "violations" not in quick_plan
    run = quick_plan["run"]
    assert set(run) >= {"planning_time", "planning_time_total", "wall_time", "host", "date"}
    assert "planning_time" not in quick_plan["metrics"]  # the clock only under run


def test_a_rejected_plan_is_written_as_invalid_with_its_violations(monkeypatch, tmp_path,
                                                                   capsys, quick_plan):
    real = job_module.validate_plan

    def strict(scenario, plan, file="plan", jobs=1):
        report = real(scenario, plan, file)
        assert report.ok  # the same plan as the fixture's: the re-check passes ...
        # ... and a stricter re-check that rejects it must make it invalid
        return Report((Violation(1.25, "collision", "master/rarm_hand - cable"),),
                      report.samples, report.duration)

    monkeypatch.setattr(job_module, "validate_plan", strict)
    out = tmp_path / "stack.plan.json"
    assert main(["solve", str(QUICK), "--out", str(out)]) == 1
    assert "status: invalid" in capsys.readouterr().out
    plan = json.loads(out.read_text())
    assert plan["status"] == "invalid"
    assert plan["violations"] == ["t = 1.250 s  collision: master/rarm_hand - cable"]
    plan.pop("run"), plan.pop("violations"), plan.pop("status")
    same = {k: v for k, v in quick_plan.items() if k not in ("run", "status")}
    assert plan == same  # the plan itself is written in full


def test_solve_profile_prints_the_stages_and_writes_a_loadable_dump(quick_plan, tmp_path,
                                                                    capsys):
    """`solve --profile`: the job's stages, the planning phases and the top functions
    are printed, the dump loads in pstats and holds the planner's functions, and the
    plan is the one without it."""
    import pstats

    out, prof = tmp_path / "stack.plan.json", tmp_path / "solve.prof"
    capsys.readouterr()
    assert main(["solve", str(QUICK), "--out", str(out), "--profile", str(prof)]) == 0
    text = capsys.readouterr().out
    stages = next(line for line in text.splitlines() if line.startswith("profile: stages"))
    for name in ("load", "solve", "timing", "validate", "write"):
        assert f" {name} " in stages
    assert "profile: planning phases world" in text and "tottime" in text
    plan = json.loads(out.read_text())
    stats = pstats.Stats(str(prof))
    assert any(f[0].endswith("solver.py") and f[2] == "solve" for f in stats.stats)
    assert not list(tmp_path.glob(".solve.prof*"))  # written whole, no temporary left
    plan.pop("run")  # the clock differs, nothing else
    assert plan == {k: v for k, v in quick_plan.items() if k != "run"}


def test_solve_profile_to_a_missing_folder_is_one_line_before_any_work(tmp_path, capsys):
    code = main(["solve", str(QUICK), "--out", str(tmp_path / "p.json"),
                 "--profile", str(tmp_path / "nowhere" / "p.prof")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--profile" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "p.json").exists()


def test_a_failed_jobs_stages_name_the_stage_that_failed(monkeypatch, tmp_path):
    """A job whose planner fails counts its time to ``solve`` (not to ``write``)."""
    from tamp_tether.errors import PlanningFailed
    from tamp_tether.scenario import load_scenario

    def fails(scenario, options=None, world=None):
        raise PlanningFailed("no way (stand-in planner)")

    monkeypatch.setattr(job_module, "solve", fails)
    job = job_module.run_job(load_scenario(QUICK), tmp_path / "p.json")
    assert job.status == "no_plan" and list(job.phases) == ["solve", "write"]


def test_solve_shows_its_stages_on_a_terminal_only():
    import io

    from tamp_tether.cli import STAGE_TEXT, _stage_printer
    from tamp_tether.job import STAGES

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert _stage_printer(io.StringIO()) is None  # not a terminal: quiet
    out = Tty()
    show = _stage_printer(out)
    assert show is not None
    for s in STAGES:
        show(s)
    text = out.getvalue()
    assert all(STAGE_TEXT[s] in text for s in STAGES[:-1])
    assert text.endswith("\r")  # the line is cleared for the report


def test_a_job_tells_each_stage_as_it_starts(tmp_path):
    from tamp_tether.job import STAGES
    from tamp_tether.scenario import load_scenario

    seen = []
    job = job_module.run_job(load_scenario(QUICK), tmp_path / "p.json", stage=seen.append)
    assert job.path is not None and seen == list(STAGES)


def test_bench_progress_shows_the_time_left():
    import io

    from tamp_tether.bench import Run, progress_printer

    now = [0.0]
    out = io.StringIO()
    show = progress_printer(out, clock=lambda: now[0])
    r = Run("i", "x.yaml", "tms", 0, status="success", wall_time=10.0)
    show(1, 4, r, resumed=True)  # taken from its record: no time
    now[0] = 20.0
    show(2, 4, r)  # one run in 20 s, two left: 40 s
    now[0] = 30.0
    show(3, 4, r)
    show(4, 4, r)
    lines = out.getvalue().splitlines()
    assert "(from its record)" in lines[0] and "left" not in lines[0]
    assert lines[1].endswith("(10.0 s, about 40 s left)")
    assert lines[2].endswith("(10.0 s, about 15 s left)")
    assert "left" not in lines[3]
