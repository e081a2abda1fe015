"""``tamp-tether bench --scheduler tcp://HOST:PORT``: the bench's runs on a Dask
distributed cluster (the extra ``tamp-tether[cluster]``; ``docs/cluster.md``).

Each run is one Dask task. On its worker it runs the same job as a local run
(:func:`tamp_tether.bench._record`: plan, time, validate, write) in a child
process of its own, killed at the run's time-out; the task returns the run's
record and the plan file's text, and this machine writes the plan file into
``OUT/plans`` and the record into ``OUT/runs``. A plan depends only on its
scenario, method and seed, so the files (outside their ``run`` objects) and the
table are those of a local run.

The workers need the package and the gadget plugins installed, and the scenario
files (and the files they refer to) at the same paths as here: a shared folder,
or the same checkout at the same place.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from tamp_tether.bench import Run, plan_name
from tamp_tether.errors import TampTetherError
from tamp_tether.export.atomic import write_atomically

#: Seconds to wait for the scheduler to answer.
CONNECT_TIMEOUT = 10.0

_CHILD = ("import json, sys; from tamp_tether.bench import _record; "
          "print(json.dumps(_record(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4])))")


class ClusterError(TampTetherError):
    """The cluster cannot be used: the extra is not installed, or the scheduler does
    not answer. Exit 2, one line."""

    exit_code = 2


def run_isolated(scenario: str, method: str, seed: int, timeout: float) -> dict:
    """One run in a child process on this (worker) machine: the run's record, with the
    plan file's text under ``plan_text`` (None when no file was written)."""
    with tempfile.TemporaryDirectory(prefix="tamp-tether-run-") as tmp:
        plan = Path(tmp) / "plan.json"
        t0 = time.monotonic()
        try:
            done = subprocess.run([sys.executable, "-c", _CHILD, scenario, method, str(seed),
                                   str(plan)], capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            rec: dict = {"status": "timeout", "reason": f"no result within {timeout:g} s"}
        else:
            lines = done.stdout.strip().splitlines()
            try:
                rec = json.loads(lines[-1]) if done.returncode == 0 and lines else {}
            except ValueError:
                rec = {}
            if not rec:
                rec = {"status": "crash", "reason": f"the run's process died (exit "
                       f"{done.returncode}): {done.stderr.strip()[-300:]}"}
        rec["wall_time"] = time.monotonic() - t0
        rec["plan_text"] = plan.read_text(encoding="utf-8") if plan.is_file() else None
        return rec


def run_on_cluster(todo: list[Run], out: Path, timeout: float, scheduler: str,
                   finished: Callable[[Run], None]) -> None:
    """Run ``todo`` on the cluster at ``scheduler``; ``finished(run)`` as each ends.

    Raises:
        ClusterError: no ``distributed`` installed, or no scheduler at that address.
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ClusterError("--scheduler: expected the distributed library (pip install "
                           "'tamp-tether[cluster]'), got none installed") from None
    if not todo:
        return
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"--scheduler: expected a Dask scheduler at {scheduler}, got no "
                           f"answer ({type(exc).__name__}: {exc})") from None
    try:
        # no fixed key: a key is shared by every bench on the scheduler (and two tasks
        # of one name, balancer/task_i and mid_spot/task_i, would be one task)
        futures = {client.submit(run_isolated, r.scenario, r.method, r.seed, timeout,
                                 pure=False): r for r in todo}
        for fut in as_completed(futures):
            r = futures[fut]
            try:
                rec = fut.result()
            except Exception as exc:  # the task itself failed (a worker lost, ...)
                rec = {"status": "crash", "reason": f"{type(exc).__name__}: {exc}",
                       "plan_text": None}
            text = rec.pop("plan_text", None)
            rec.pop("plan_file", None)
            if text is not None:
                path = out / "plans" / f"{plan_name(r)}.plan.json"
                write_atomically(path, lambda tmp, t=text: Path(tmp).write_text(
                    t, encoding="utf-8"))
                r.plan_file = str(path)
            for k, v in rec.items():
                if hasattr(r, k):
                    setattr(r, k, v)
            finished(r)
    finally:
        client.close()
