"""The wall-clock cap ends a run from inside the planner's loops, with status timeout;
it is a safety stop only (tests/test_determinism.py: the plan does not depend on it)."""

from __future__ import annotations

import json
import time

import pytest

from conftest import TASKS, WORKCELL
from tamp_tether import deadline
from tamp_tether.cli import main
from tamp_tether.errors import PlanningFailed, PlanningTimeout
from tamp_tether.scenario import load_scenario


def test_the_sooner_of_two_caps_holds_and_ends_with_its_block():
    assert not deadline.expired() and deadline.remaining() is None
    # an inner, later cap does not extend the outer one
    with deadline.time_cap(0.001), deadline.time_cap(100.0):
        time.sleep(0.005)
        assert deadline.expired()
        with pytest.raises(PlanningTimeout, match=r"0\.001 s reached in here"):
            deadline.check("here")
    deadline.check("outside")  # no cap any more
    with deadline.time_cap(None):
        assert deadline.remaining() is None


def test_a_timeout_is_a_planning_failure_with_the_last_diagnosis():
    exc = PlanningTimeout(5.0, "Alg. 1 at master sample 3", "no IK for the slider hand")
    assert isinstance(exc, PlanningFailed) and exc.exit_code == 1
    assert "best diagnosis so far: no IK for the slider hand" in str(exc)


def test_solve_stops_at_its_timeout_and_writes_status_timeout(tmp_path, capsys):
    out = tmp_path / "ii.plan.json"
    assert main(["solve", str(TASKS["ii"]), "--timeout", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "time limit of 1 s reached in" in err[0]
    plan = json.loads(out.read_text())
    assert plan["status"] == "timeout" and plan["reason"].startswith("time limit of 1 s")
    assert "wall_time" in plan["run"] and "trajectories" not in plan


@pytest.mark.parametrize("bad", ["0", "-3", "inf", "nan"])
def test_solve_refuses_a_timeout_that_is_not_a_positive_number(bad, tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["solve", str(TASKS["iii"]), "--timeout", bad, "--out", str(out)]) == 2
    assert "--timeout" in capsys.readouterr().err and not out.exists()


def test_a_callers_cap_replaces_the_scenarios_time_limit(monkeypatch):
    """``solve --timeout 2400`` on a scenario with ``time_limit: 600`` may run 2400 s:
    solve() sets the scenario's cap only when its caller set none."""
    from tamp_tether import solver

    seen = []

    def spy(scenario, options, world):
        seen.append(deadline.remaining())
        return "planned"

    monkeypatch.setattr(solver, "_solve", spy)
    sc = load_scenario(WORKCELL)
    assert sc.planner.time_limit == 600
    with deadline.time_cap(2400.0):
        assert solver.solve(sc) == "planned"
    assert solver.solve(sc) == "planned"  # no caller's cap: the scenario's
    assert 2390 < seen[0] <= 2400 and 590 < seen[1] <= 600
