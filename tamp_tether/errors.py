"""The exception tree. The CLI maps each class to an exit code and one line."""

from __future__ import annotations

from typing import TypeVar

_E = TypeVar("_E", bound=BaseException)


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


def detached(exc: _E) -> _E:
    """``exc`` without its traceback and the exceptions chained to it: an exception
    kept after it was handled (a replan's failure, kept for its reason) otherwise keeps
    alive every frame it went through and their locals (the given-up plan's samples,
    Alg. 1's runs on them). Returns the same object."""
    exc.__traceback__ = None
    exc.__context__ = exc.__cause__ = None
    return exc


class PlanningTimeout(PlanningFailed):
    """The wall-clock safety cap (``solve --timeout``, ``planner.time_limit``) ended the
    run before a plan was found: a safety stop, not a planner decision.

    Attributes:
        limit: The cap [s].
        where: The stage and place that noticed it.
    """

    def __init__(self, limit: float, where: str, last: str = "") -> None:
        self.limit, self.where, self.last = limit, where, last
        tail = f"; best diagnosis so far: {last}" if last else ""
        super().__init__(f"time limit of {limit:g} s reached in {where}{tail}")


class ValidationError(TampTetherError):
    """A plan failed the independent re-check."""

    exit_code = 1


class BadArgument(TampTetherError):
    """A command-line option has a value the command cannot use."""

    exit_code = 2

    def __init__(self, option: str, expected: str, got: str = "") -> None:
        tail = f", got {got}" if got else ""
        super().__init__(f"{option}: expected {expected}{tail}")


class PlanFileError(TampTetherError):
    """A plan file is unreadable, not a ``tamp-tether-plan/1`` file, breaks its
    schema, or does not belong to the scenario it is checked against.

    Attributes:
        file: The plan file.
        key: JSON path of the first bad value (``trajectories.master.points[3]``), or
            ``(file)`` when the file as a whole is wrong.
        expected: What a valid value looks like.
        got: A short rendering of what was found, or "".
    """

    exit_code = 2

    def __init__(self, file: str, key: str, expected: str, got: str = "") -> None:
        self.file, self.key, self.expected, self.got = file, key, expected, got
        tail = f", got {got}" if got else ""
        super().__init__(f"{file}: {key}: expected {expected}{tail}")


class NoPlanInFile(TampTetherError):
    """A well-formed plan file of a run that found no plan (``no_plan``) or was
    stopped by its time cap (``timeout``): there is nothing to check or show.

    Attributes:
        file: The plan file.
        status: ``no_plan`` or ``timeout``.
        reason: The file's reason (which goal, action or sample failed and why).
    """

    exit_code = 1

    def __init__(self, file: str, status: str, reason: str) -> None:
        self.file, self.status, self.reason = file, status, reason
        one_line = " ".join(reason.split())
        if len(one_line) > 1000:
            one_line = one_line[:1000] + "…"
        super().__init__(f"{file}: status {status}, no plan in this file: {one_line}")
