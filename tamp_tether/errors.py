"""The exception tree. The CLI maps each class to an exit code and one line."""

from __future__ import annotations


class TampTetherError(Exception):
    """Root of every error tamp-tether raises on purpose."""

    exit_code = 3


class ScenarioError(TampTetherError):
    """A scenario file is malformed, names unknown keys, or holds impossible values.

    Attributes:
        file: The file the offending value came from.
        key: Dotted key path inside that file (``robots.master.base.xyz``), or "".
        expected: What a valid value looks like.
        got: A short rendering of what was found, or "".
    """

    exit_code = 2

    def __init__(self, file: str, key: str, expected: str, got: str = "") -> None:
        self.file, self.key, self.expected, self.got = file, key, expected, got
        where = f"{file}: {key}" if key else file
        tail = f", got {got}" if got else ""
        super().__init__(f"{where}: expected {expected}{tail}")


class RobotModelError(TampTetherError):
    """A robot model (URDF, its metadata) is missing or inconsistent."""

    exit_code = 2


class GadgetError(TampTetherError):
    """A gadget is unknown, failed to import, or rejected its parameters."""

    exit_code = 2


class WorldError(TampTetherError):
    """The scene described by a scenario cannot exist (e.g. the table cuts a robot base)."""

    exit_code = 2


class PlanningFailed(TampTetherError):
    """No plan: says what failed, where (goal, action, sample) and why."""

    exit_code = 1


class ValidationError(TampTetherError):
    """A plan failed the independent re-check."""

    exit_code = 1


class BadArgument(TampTetherError):
    """A command-line option has a value the command cannot use."""

    exit_code = 2

    def __init__(self, option: str, expected: str, got: str = "") -> None:
        tail = f", got {got}" if got else ""
        super().__init__(f"{option}: expected {expected}{tail}")
