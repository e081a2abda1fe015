"""Reading a plan file's timed trajectories back (validator and viewers)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import ScenarioError


def joint_table(plan: dict, joint_names: Sequence[str], file: str = "plan"
                ) -> tuple[NDArray[np.float64], ...]:
    """(t, q, qd, qdd) over ``joint_names`` (``<robot>/<joint>``) from the plan's
    per-robot trajectories; joints no trajectory names keep ``q_start``.

    Raises:
        ScenarioError: no trajectories, robots on different times, unknown joints.
    """
    names = list(joint_names)
    t_ref = q = qd = qdd = None
    for robot, tr in (plan.get("trajectories") or {}).items():
        t = np.array([p["time_from_start"] for p in tr["points"]])
        if t_ref is None:
            t_ref = t
            q = np.repeat(np.asarray(plan["q_start"], float)[None, :], len(t), axis=0)
            qd, qdd = np.zeros_like(q), np.zeros_like(q)
        elif len(t) != len(t_ref) or np.max(np.abs(t - t_ref)) > 1e-9:
            raise ScenarioError(file, f"trajectories.{robot}", "the same times for every robot",
                                "other times")
        cols = []
        for n in tr["joint_names"]:
            if f"{robot}/{n}" not in names:
                raise ScenarioError(file, f"trajectories.{robot}.joint_names",
                                    "joints of the scenario's robots", repr(n))
            cols.append(names.index(f"{robot}/{n}"))
        q[:, cols] = [p["positions"] for p in tr["points"]]
        qd[:, cols] = [p["velocities"] for p in tr["points"]]
        qdd[:, cols] = [p["accelerations"] for p in tr["points"]]
    if t_ref is None:
        raise ScenarioError(file, "trajectories", "timed trajectories", "none")
    return t_ref, q, qd, qdd


def index_at(times: NDArray[np.float64], t: float) -> int:
    """Index of the last of ``times`` (ascending) not after ``t`` (0 before the first)."""
    return int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
