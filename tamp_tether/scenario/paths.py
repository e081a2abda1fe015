"""Where scenario files may point: the shipped data, the user's folders.

The shipped robot models and scenarios live in the checkout's top-level
``robots/`` and ``scenarios/`` folders; an installed wheel carries copies of them
as ``tamp_tether/_data/`` (``setup.py`` copies them at build time).

A scenario's file references (``extends``, a robot model path, a mesh file)
resolve only inside

- the folder of the scenario file named on the command line, and below it;
- the shipped ``robots/`` and ``scenarios/``;
- the folders listed in the environment variable ``TAMP_TETHER_PATH``
  (``os.pathsep``-separated), which are also searched for robot model names
  (``<folder>/<name>/robot.yaml`` or ``<folder>/robots/<name>/robot.yaml``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from tamp_tether.errors import ScenarioError

#: Environment variable: extra folders scenarios may use.
ENV = "TAMP_TETHER_PATH"
_PKG = Path(__file__).resolve().parents[1]  # tamp_tether/
#: A robot model name (a folder name, not a path).
MODEL_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")


def data_root() -> Path:
    """The folder holding the shipped ``robots/`` and ``scenarios/``:
    ``tamp_tether/_data`` in an installed wheel, the checkout's top folder otherwise."""
    packaged = _PKG / "_data"
    return packaged if (packaged / "robots").is_dir() else _PKG.parent


def shipped_robots() -> Path:
    return data_root() / "robots"


def shipped_scenarios() -> Path:
    return data_root() / "scenarios"


def env_folders() -> list[Path]:
    """The folders of ``$TAMP_TETHER_PATH``, resolved, in order."""
    raw = os.environ.get(ENV, "")
    return [Path(p).expanduser().resolve() for p in raw.split(os.pathsep) if p.strip()]


def robot_folders() -> list[Path]:
    """Folders searched for robot model names, first match wins."""
    out: list[Path] = []
    for f in env_folders():
        out += [f, f / "robots"]
    return [*out, shipped_robots()]


def allowed_roots(scenario_file: Path) -> list[Path]:
    """The folders the references of the scenario ``scenario_file`` may point into."""
    return [scenario_file.resolve().parent, shipped_robots().resolve(),
            shipped_scenarios().resolve(), *env_folders()]


def _plain_path(value: str, file: str, key: str) -> None:
    if "\0" in value or len(value) > 4096:
        raise ScenarioError(file, key, "a file path", repr(value[:60]))


def check_inside(path: Path, roots: list[Path], file: str, key: str) -> Path:
    """``path`` resolved, if it lies inside one of ``roots``.

    Raises:
        ScenarioError: naming ``file`` and ``key``, when it lies elsewhere.
    """
    _plain_path(str(path), file, key)
    p = path.resolve()
    if not any(p.is_relative_to(r) for r in roots):
        raise ScenarioError(
            file, key, f"a path inside the scenario's folder ({roots[0]}), the shipped "
            f"robots/ or scenarios/, or a folder listed in ${ENV}", str(p))
    return p


def find_scenario(name: str | Path) -> Path:
    """The scenario file ``name`` stands for: the path itself when it exists (or is
    absolute), else the shipped scenario or the one in a ``$TAMP_TETHER_PATH``
    folder of that relative name (``scenarios/balancer/task_i.yaml``,
    ``balancer/task_i.yaml`` or ``balancer/task_i``), so the shipped scenarios
    can be named from any folder. A name found nowhere comes back as it is: the
    loader then says it does not exist."""
    p = Path(name)
    try:
        if p.is_absolute() or p.exists() or "\0" in str(p):
            return p
    except OSError:  # a name too long to stat
        return p
    for base in (data_root(), shipped_scenarios(), *env_folders()):
        for cand in (base / p, base / f"{p}.yaml"):
            try:
                if cand.is_file() and cand.resolve().is_relative_to(base.resolve()):
                    return cand
            except OSError:
                continue
    return p
