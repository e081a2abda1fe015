"""The symbolic layer: typed actions with preconditions and effects.

A task plan is a sequence of actions; :func:`apply_all` runs them on a
:class:`SymbolicState` and raises :class:`ActionError` at the first whose
precondition does not hold, so an inconsistent sequence is caught when it is
built. Grounding gives each action its joint-space motion segments.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray


class ActionError(Exception):
    """An action whose precondition does not hold in the current state."""


@dataclass(frozen=True)
class SymbolicState:
    """Attributes:
    holders: Arms holding the tool (empty: it rests; two: mid-handover).
    tool_at: Name of the tool pose (where it rests, or where the hand holds it).
    resting: The tool lies on the table.
    in_air: The tool is held at a pose in the air (a handover pose), not over a table pose.
    cable_held: An assistant hand holds the cable (tension hold).
    paid_out: Cable paid out by a motorized pulley [m] (None without a pulley).
    """

    holders: frozenset[str] = frozenset()
    tool_at: str = ""
    resting: bool = True
    in_air: bool = False
    cable_held: bool = False
    paid_out: float | None = None


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class Segment:
    """One continuous motion of one arm.

    Attributes:
        kind: ``free`` (OMPL), ``approach``/``depart`` (Cartesian, hand empty),
            ``carry`` (OMPL, tool in hand), ``lift``/``lower`` (Cartesian, tool in hand).
        arm: The moving arm.
        path: (K, n_arm) joint waypoints [rad].
        holding: Arms holding the tool during the segment.
    """

    kind: str
    arm: str
    path: NDArray[np.float64]
    holding: frozenset[str] = frozenset()


@dataclass(frozen=True)
class Action:
    """Base of every action. ``segments`` is filled by grounding."""

    segments: tuple[Segment, ...] = field(default=(), kw_only=True)

    kind = "action"

    def check(self, s: SymbolicState) -> None:
        """Raise ActionError if the precondition does not hold."""

    def effect(self, s: SymbolicState) -> SymbolicState:
        return s

    def describe(self) -> str:
        return self.kind


def _need(cond: bool, what: str) -> None:
    if not cond:
        raise ActionError(what)


@dataclass(frozen=True)
class Pick(Action):
    arm: str
    grasp: int
    at: str
    kind = "pick"

    def check(self, s):
        _need(not s.holders and s.resting,
              f"pick: the tool must rest free (held by {set(s.holders)})")
        _need(s.tool_at == self.at, f"pick at {self.at}: the tool is at {s.tool_at}")

    def effect(self, s):  # grasped; it still rests until a transfer lifts it
        return replace(s, holders=frozenset({self.arm}))

    def describe(self):
        return f"pick {self.at} with {self.arm} (grasp {self.grasp})"


@dataclass(frozen=True)
class Transfer(Action):
    arm: str
    to: str
    air: bool = False  # the target is a pose in the air (for a handover)
    kind = "transfer"

    def check(self, s):
        _need(s.holders == {self.arm}, f"transfer by {self.arm}: held by {set(s.holders)}")

    def effect(self, s):
        return replace(s, tool_at=self.to, in_air=self.air, resting=False)

    def describe(self):
        return f"transfer to {self.to} with {self.arm}"


@dataclass(frozen=True)
class Place(Action):
    """Lower the held tool onto a table pose (the hand still holds it)."""

    arm: str
    at: str
    kind = "place"

    def check(self, s):
        _need(s.holders == {self.arm}, f"place by {self.arm}: held by {set(s.holders)}")
        _need(s.tool_at == self.at and not s.in_air and not s.resting,
              f"place at {self.at}: the tool is at {s.tool_at}{' (in the air)' * s.in_air}")

    def effect(self, s):
        return replace(s, resting=True)

    def describe(self):
        return f"place at {self.at} with {self.arm}"


@dataclass(frozen=True)
class Release(Action):
    """Open the hand and move it away from the resting tool."""

    arm: str
    kind = "release"

    def check(self, s):
        _need(s.holders == {self.arm} and s.resting,
              f"release by {self.arm}: the tool must rest in its hand "
              f"(held by {set(s.holders)}, resting {s.resting})")

    def effect(self, s):
        return replace(s, holders=frozenset())

    def describe(self):
        return f"release with {self.arm}"


@dataclass(frozen=True)
class Regrasp(Action):
    """Let go of the tool resting on the table and grasp it again (other grasp or arm)."""

    from_arm: str
    to_arm: str
    grasp: int
    at: str
    kind = "regrasp"

    def check(self, s):
        _need(s.holders == {self.from_arm} and s.resting,
              f"regrasp at {self.at}: the tool must rest in the hand of {self.from_arm} "
              f"(held by {set(s.holders)}, resting {s.resting})")
        _need(s.tool_at == self.at, f"regrasp at {self.at}: the tool is at {s.tool_at}")

    def effect(self, s):
        return replace(s, holders=frozenset({self.to_arm}))

    def describe(self):
        return f"regrasp at {self.at}: {self.from_arm} -> {self.to_arm} (grasp {self.grasp})"


@dataclass(frozen=True)
class Handover(Action):
    from_arm: str
    to_arm: str
    grasp: int
    at: str
    kind = "handover"

    def check(self, s):
        _need(s.holders == {self.from_arm}, f"handover from {self.from_arm}: held by "
              f"{set(s.holders)}")
        _need(self.from_arm != self.to_arm, "handover needs two arms")
        _need(s.tool_at == self.at and s.in_air,
              f"handover at {self.at}: the tool is at {s.tool_at}"
              f"{'' if s.in_air else ' (not in the air)'}")

    def effect(self, s):
        return replace(s, holders=frozenset({self.to_arm}))

    def describe(self):
        return f"handover at {self.at}: {self.from_arm} -> {self.to_arm} (grasp {self.grasp})"


@dataclass(frozen=True)
class CableHold(Action):
    arm: str
    kind = "cable_hold"

    def check(self, s):
        _need(not s.cable_held, "cable_hold: the cable is already held")

    def effect(self, s):
        return replace(s, cable_held=True)

    def describe(self):
        return f"cable hold with {self.arm}"


@dataclass(frozen=True)
class CableRelease(Action):
    arm: str
    kind = "cable_release"

    def check(self, s):
        _need(s.cable_held, "cable_release: the cable is not held")
        _need(bool(s.holders), "cable_release: the master must hold the tool first")

    def effect(self, s):
        return replace(s, cable_held=False)

    def describe(self):
        return f"cable release with {self.arm}"


@dataclass(frozen=True)
class Wind(Action):
    """Motorized pulley winds ``length`` [m] of cable in."""

    length: float
    kind = "wind"

    def check(self, s):
        _need(s.paid_out is not None, "wind: no pulley")
        _need(self.length > 0 and s.paid_out >= self.length, "wind: more than is paid out")

    def effect(self, s):
        return replace(s, paid_out=s.paid_out - self.length)


@dataclass(frozen=True)
class Unwind(Action):
    """Motorized pulley pays ``length`` [m] of cable out."""

    length: float
    kind = "unwind"

    def check(self, s):
        _need(s.paid_out is not None and self.length > 0, "unwind: no pulley")

    def effect(self, s):
        return replace(s, paid_out=s.paid_out + self.length)


def apply_all(state: SymbolicState, actions: list[Action]) -> SymbolicState:
    """Run actions on a state, checking each precondition."""
    for i, a in enumerate(actions):
        try:
            a.check(state)
        except ActionError as exc:
            raise ActionError(f"action {i} ({a.describe()}): {exc}") from None
        state = a.effect(state)
    return state
