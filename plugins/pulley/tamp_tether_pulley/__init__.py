"""The motorized pulley: a reel with a motor, held by one of the assistant's hands.

Any cable (a vacuum tube, a power cord) is wound on the pulley; it leaves the
pulley at its outlet (the source point h, which moves with the hand), runs
through the cable slider in the assistant's other hand and on to the tool. The
pulley does not pull: the cable stays straight because the planner winds it in
or pays it out. Its state is the cable paid out [m]; when the geometric length
of the cable (outlet -> slider -> tool) differs from it by ``threshold`` or
more, it asks for a ``wind`` or ``unwind`` command at ``speed`` that makes them
equal again (the ``over_extension`` policy: the robots wait meanwhile; the
paper's stop-and-wind, ``winding: stop``). With ``winding: concurrent`` the
motor runs while the robots move instead (the ``concurrent_winding`` policy):
the core derives its speed profile from the timed motion, at most ``speed``,
with the cable paid out within ``threshold`` of the cable's length, and slows
the moves the motor cannot keep up with. The cable budget: at most
``cable_length - min_on_reel`` may be paid out.

With ``winding: stop`` the pulley can also straighten the cable before it is
``threshold`` off (:meth:`Pulley.early_command`): the core then chooses where the
robots stop to wind, at the fewest seconds in all (a stop where the robots stand
still anyway costs only the motor's time), and the motor still runs at every
step where the cable is ``threshold`` off (``wind_at: planned``, the default). With
``wind_at: threshold`` the robots stop exactly where the cable first is
``threshold`` off, as the paper words it.

Scenario keys (``gadget:``): ``hand`` (the assistant arm holding it,
``assistant.larm`` or ``assistant.rarm``), ``outlet`` [m] (the cable outlet in
that hand's TCP frame), ``threshold`` [m], ``speed`` [m/s], ``cable_length``
[m], ``min_on_reel`` [m], ``winding`` (``stop``, the default, or ``concurrent``),
``wind_at`` (``planned``, the default, or ``threshold``; with ``winding: stop``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets.api import (
    CableShape,
    Gadget,
    GadgetCommand,
    MotorLimits,
    ViewerShape,
    check_keys,
)

__version__ = "0.1.0"

HANDS = ("assistant.larm", "assistant.rarm")
#: ``gadget.winding``: stop and wind (the paper's), or wind while the robots move
WINDINGS = ("stop", "concurrent")
#: ``gadget.wind_at``: where the robots stop to wind (with ``winding: stop``)
WIND_AT = ("planned", "threshold")


#: The least cable an early command moves [m]: below it the cable is straight.
EARLY_MIN = 1e-4


def _number(params: Mapping[str, Any], key: str, file: str, default: float, lo: float,
            hi: float, unit: str) -> float:
    v = params.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) \
            or not lo < float(v) <= hi:
        raise ScenarioError(file, f"gadget.{key}", f"a number in ({lo:g}, {hi:g}] [{unit}]",
                            repr(v))
    return float(v)


class Pulley(Gadget):
    """Motorized pulley held by an assistant hand; state: cable paid out [m]."""

    name: ClassVar[str] = "pulley"
    api_version: ClassVar[int] = 2
    policies: ClassVar[frozenset[str]] = frozenset({"over_extension"})
    KEYS: ClassVar[tuple[str, ...]] = ("hand", "outlet", "threshold", "speed", "cable_length",
                                       "min_on_reel", "winding", "wind_at")
    #: ``stop`` or ``concurrent``
    winding: ClassVar[str] = "stop"

    def __init__(self, hand: str, outlet: NDArray[np.float64], threshold: float, speed: float,
                 cable_length: float, min_on_reel: float, wind_at: str = "planned") -> None:
        self.hand = hand
        self.wind_at = wind_at
        self.outlet = np.asarray(outlet, dtype=float)
        self.threshold = threshold
        self.speed = speed
        self.cable_length = cable_length
        self.min_on_reel = min_on_reel

    @property
    def budget(self) -> float:
        """The most cable that may be paid out [m]."""
        return self.cable_length - self.min_on_reel

    @classmethod
    def from_params(cls, params: Mapping[str, Any], file: str) -> Pulley:
        check_keys(params, cls.KEYS, "pulley", file)
        hand = params.get("hand", "assistant.larm")
        if hand not in HANDS:
            raise ScenarioError(file, "gadget.hand", f"one of {', '.join(HANDS)}", repr(hand))
        outlet = params.get("outlet", [0.0, 0.0, 0.05])
        if (not isinstance(outlet, (list, tuple)) or len(outlet) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and math.isfinite(float(x)) for x in outlet)):
            raise ScenarioError(file, "gadget.outlet",
                                "a list of 3 numbers [m] (the outlet in the hand's TCP frame)",
                                repr(outlet))
        threshold = _number(params, "threshold", file, 0.02, 0.0, 0.5, "m")
        speed = _number(params, "speed", file, 0.1, 0.0, 2.0, "m/s")
        length = _number(params, "cable_length", file, 3.0, 0.0, 100.0, "m")
        keep = params.get("min_on_reel", 0.2)
        if isinstance(keep, bool) or not isinstance(keep, (int, float)) or not (
                0.0 <= float(keep) < length):
            raise ScenarioError(file, "gadget.min_on_reel",
                                f"a length [m] >= 0 and below gadget.cable_length ({length:g})",
                                repr(keep))
        winding = params.get("winding", "stop")
        if winding not in WINDINGS:
            raise ScenarioError(file, "gadget.winding", f"one of {', '.join(WINDINGS)}",
                                repr(winding))
        wind_at = params.get("wind_at", "planned")
        if wind_at not in WIND_AT:
            raise ScenarioError(file, "gadget.wind_at", f"one of {', '.join(WIND_AT)}",
                                repr(wind_at))
        kind = ConcurrentPulley if winding == "concurrent" else Pulley
        return kind(hand, np.array(outlet, dtype=float), threshold, speed, length, float(keep),
                    wind_at)

    def source(self, T_world_hands: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        T = np.asarray(T_world_hands[self.hand], dtype=float)
        return T[:3, :3] @ self.outlet + T[:3, 3]

    def holding_arm(self) -> str | None:
        return self.hand

    def initial_state(self, shape: CableShape | None = None) -> float:
        """At the start the cable is straight: as much is paid out as it is long."""
        return 0.0 if shape is None else shape.length

    def command(self, state: Any, shape: CableShape) -> tuple[Any, GadgetCommand | None]:
        d = shape.length - float(state)
        if abs(d) < self.threshold:
            return state, None
        return self._straighten(shape, d)

    def early_command(self, state: Any, shape: CableShape) -> tuple[Any, GadgetCommand] | None:
        """Straighten the cable now, though it is less than ``threshold`` off
        (``wind_at: planned``; None with ``wind_at: threshold`` or when it is straight)."""
        d = shape.length - float(state)
        if self.wind_at != "planned" or abs(d) < EARLY_MIN:
            return None
        return self._straighten(shape, d)

    def _straighten(self, shape: CableShape, d: float) -> tuple[float, GadgetCommand]:
        """Pay out (d > 0) or wind in the cable's mismatch ``d`` [m]: then as much is
        paid out as the cable is long."""
        return shape.length, GadgetCommand("unwind" if d > 0 else "wind", abs(d), self.speed)

    def apply(self, state: Any, command: GadgetCommand, fraction: float = 1.0) -> float:
        sign = 1.0 if command.kind == "unwind" else -1.0
        return float(state) + sign * command.length * fraction

    def check_shape(self, shape: CableShape) -> str | None:
        if shape.length > self.budget:
            return (f"cable budget exceeded ({shape.length:.3f} m of "
                    f"{self.budget:.3f} m that may be paid out)")
        return None

    def check_state(self, state: Any, shape: CableShape, slack: float = 0.0) -> str | None:
        d = shape.length - float(state)
        if abs(d) > self.threshold + slack:
            return (f"cable {'over-extended' if d > 0 else 'slack'} by {abs(d):.3f} m "
                    f"(paid out {float(state):.3f} m, needed {shape.length:.3f} m, threshold "
                    f"{self.threshold:g} m)")
        if float(state) > self.budget + 1e-9:
            return f"cable budget exceeded (paid out {float(state):.3f} m of {self.budget:.3f} m)"
        return None

    def viewer_shapes(self, T_world_hands: Mapping[str, NDArray[np.float64]]
                      ) -> list[ViewerShape]:
        """The pulley: a drum (8 cm across) in the hand, its axis along the hand's y."""
        T = np.asarray(T_world_hands[self.hand], dtype=float).copy()
        R = T[:3, :3]
        Tc = np.eye(4)
        Tc[:3, :3] = R @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        Tc[:3, 3] = T[:3, 3] + R @ (self.outlet * 0.5)
        return [ViewerShape("cylinder", (0.04, 0.05), Tc, (0.8, 0.4, 0.1))]


class ConcurrentPulley(Pulley):
    """The pulley with ``winding: concurrent``: its motor runs while the robots move."""

    policies: ClassVar[frozenset[str]] = frozenset({"over_extension", "concurrent_winding"})
    winding: ClassVar[str] = "concurrent"

    def motor_limits(self) -> MotorLimits:
        return MotorLimits(self.speed, self.threshold)
