"""Build step of the wheel: the shipped robot models and scenarios become package
data. The checkout keeps them in the top-level ``robots/`` and ``scenarios/``
folders; a (non-editable) build copies both into ``tamp_tether/_data/``, where
``tamp_tether.scenario.paths.data_root`` finds them in an installed package. An
editable install reads the checkout's folders and copies nothing. Everything else
is in ``pyproject.toml``.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA = ("robots", "scenarios")


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for name in DATA:
            target = Path(self.build_lib) / "tamp_tether" / "_data" / name
            if target.exists():  # a stale copy of an earlier build
                shutil.rmtree(target)
            shutil.copytree(ROOT / name, target,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


setup(cmdclass={"build_py": BuildPyWithData})
