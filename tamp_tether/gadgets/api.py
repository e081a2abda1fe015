"""The gadget plugin interface (version 2).

A gadget keeps the cable straight: a tool balancer (spring reel at a fixed
anchor) or a motorized pulley (held by an assistant hand, winding on command).
A plugin subclasses :class:`Gadget`, registers the class under the entry-point
group ``tamp_tether.gadgets`` with its scenario name, and implements:

- :meth:`Gadget.from_params`: read and validate its ``gadget:`` parameters;
- :meth:`Gadget.source`: where the cable leaves the gadget (the point h);
- :meth:`Gadget.predict`: the straight segments of the cable for a tool attach
  point and an optional slider, and the gadget's new state;
- :attr:`Gadget.policies`: the policies it contributes, by name, from
  :data:`POLICIES` (the core implements them: ``tension_hold`` inserts the
  assistant's CableHold / CableRelease around every release of the tool);
- :meth:`Gadget.check_shape` (optional): the constraints it adds on a predicted
  cable (e.g. a cable budget); the assistant planner rejects a slider pose whose
  cable it refuses, with the reason it gives;
- :meth:`Gadget.viewer_shapes` (optional): what a viewer should draw for it;
- :meth:`Gadget.holding_arm` (optional): the assistant arm that holds the gadget
  (a hand-held pulley): the core leaves that arm where it is and uses the
  other one for the slider;
- :meth:`Gadget.command`, :meth:`Gadget.apply`, :meth:`Gadget.check_state`
  (optional, for gadgets with state such as the cable paid out): at every
  planned slider step the core asks for a command (the ``over_extension``
  policy: the master and the slider wait while it runs), replays the commands
  to know the state at any time, and lets the validator check the state
  against the cable; :meth:`Gadget.early_command` (optional): the same command
  ahead of the step that needs it, so the core can choose where the robots
  stop;
- :meth:`Gadget.motor_limits` (optional, with the ``concurrent_winding``
  policy): the motor's top cable speed and how far the cable paid out may be
  from the cable's length; the core then runs the motor while the robots move
  (a speed profile it derives from the timed motion) instead of asking for
  commands at the steps.

Version 2 added ``holding_arm``, ``command``, ``apply``, ``check_state``,
``GadgetCommand`` and the ``over_extension`` policy, and ``initial_state``
now receives the cable at the start. ``motor_limits``, ``MotorLimits`` and the
``concurrent_winding`` policy were added later within version 2, and then
``early_command``: optional, a plugin without them works as before.

The core never imports a plugin by name; it only calls these methods.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import ScenarioError

#: Version of this interface; a plugin declares the version it implements.
API_VERSION = 2

#: Policies the core implements, by the name a gadget declares in ``policies``.
POLICIES = {
    "tension_hold": "the cable pulls a tool no hand holds: before every release of the "
                    "tool the assistant's free hand holds the cable, and lets go after",
    "over_extension": "the gadget pays cable out and winds it in on command: when it asks "
                      "(the cable's length and the length paid out differ too much), the "
                      "master and the slider wait while the command runs",
    "concurrent_winding": "with over_extension: the gadget's motor runs while the robots "
                          "move, at a speed profile matched to the cable's length rate "
                          "within Gadget.motor_limits(); moves the motor cannot keep up "
                          "with are slowed down, no one waits for a command",
}


def check_keys(params: Mapping[str, Any], allowed: Sequence[str], gadget: str,
               file: str) -> None:
    """For a plugin's ``from_params``: raise the ScenarioError that names the first
    key of ``params`` not in ``allowed`` (``gadget.<key>``)."""
    for k in params:
        if k not in allowed:
            raise ScenarioError(file, f"gadget.{k}",
                                f"a {gadget} parameter (one of: {', '.join(allowed)})",
                                "an unknown key")


@dataclass(frozen=True)
class GadgetCommand:
    """A command to the gadget's motor.

    Attributes:
        kind: ``wind`` (cable in) or ``unwind`` (cable out).
        length: Cable moved [m] (> 0).
        speed: Cable speed [m/s] (> 0).
    """

    kind: str
    length: float
    speed: float

    @property
    def duration(self) -> float:
        return self.length / self.speed


@dataclass(frozen=True)
class MotorLimits:
    """What the core needs to run a gadget's motor while the robots move
    (``concurrent_winding``).

    Attributes:
        speed: The motor's top cable speed [m/s] (> 0).
        slack: The most the cable paid out may differ from the cable's geometric
            length [m] (> 0): the bound :meth:`Gadget.check_state` allows.
    """

    speed: float
    slack: float


@dataclass(frozen=True)
class CableShape:
    """The cable as straight segments, source side last.

    Attributes:
        points: (K, 3) polyline from the attach point (on the tool or on a master
            hand) to the source [m].
        state: The gadget state after this shape (e.g. cable paid out).
    """

    points: NDArray[np.float64]
    state: Any = None

    @functools.cached_property
    def length(self) -> float:
        """Worked out once per shape (a shape is frozen; the stop-and-wind schedule
        asks for it at every step of every stretch it explores)."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


@dataclass(frozen=True)
class ViewerShape:
    """A shape a viewer draws for a gadget.

    Attributes:
        kind: ``box`` (size = edges), ``cylinder`` (size = radius, length; axis z)
            or ``sphere`` (size = radius) [m].
        size: As above.
        T_world_shape: Pose of the shape's centre.
        color: RGB in [0, 1].
    """

    kind: str
    size: tuple[float, ...]
    T_world_shape: NDArray[np.float64]
    color: tuple[float, float, float] = (0.5, 0.5, 0.5)


class Gadget(ABC):
    """Base class of cable gadgets.

    Class attributes:
        name: The ``gadget.type`` value that selects this gadget.
        api_version: The interface version the plugin implements.
        policies: Names of the policies it contributes (keys of :data:`POLICIES`).
    """

    name: ClassVar[str] = ""
    api_version: ClassVar[int] = API_VERSION
    policies: ClassVar[frozenset[str]] = frozenset()

    @property
    def tension_on_release(self) -> bool:
        """The cable pulls an unheld tool (the ``tension_hold`` policy)."""
        return "tension_hold" in self.policies

    @property
    def winds_on_command(self) -> bool:
        """The gadget pays cable out and winds it in on command, so a change of the
        cable's length costs motor time (the ``over_extension`` policy)."""
        return "over_extension" in self.policies

    @classmethod
    @abstractmethod
    def from_params(cls, params: Mapping[str, Any], file: str) -> Gadget:
        """Build from the scenario's ``gadget:`` keys (without ``type``).

        Raises:
            ScenarioError: naming ``file``, the key (``gadget.<key>``) and what was expected.
        """

    @abstractmethod
    def source(self, T_world_hands: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        """Cable source point h in the world [m].

        Args:
            T_world_hands: TCP poses of the assistant's arms by arm name, for gadgets
                held by a hand (a fixed anchor ignores them).
        """

    def initial_state(self, shape: CableShape | None = None) -> Any:
        """Gadget state at the start of a plan, given the cable there (None for a
        stateless gadget). A state must be JSON-serialisable (it goes into the plan
        file)."""
        return None

    def holding_arm(self) -> str | None:
        """The assistant arm holding the gadget (``assistant.larm`` …), or None for a
        gadget fixed in the world."""
        return None

    def command(self, state: Any, shape: CableShape) -> tuple[Any, GadgetCommand | None]:
        """Called at every planned slider step, in order, with the state so far and
        the cable there: the state after this step and the command to run before
        the motion continues (None: nothing to do)."""
        return state, None

    def early_command(self, state: Any, shape: CableShape) -> tuple[Any, GadgetCommand] | None:
        """The command that would bring the state to the cable at a step where
        :meth:`command` asks for none yet (the cable not yet far enough off), and the
        state after it; None (the default) when the gadget does not run early. The
        ``over_extension`` policy may run it where the robots stop anyway, or where
        stopping a little early saves a later stop: it plans where the robots stop
        (:mod:`tamp_tether.cable.winding`); a command :meth:`command` asks for still
        runs where it asks."""
        return None

    def motor_limits(self) -> MotorLimits | None:
        """The motor's limits, for a gadget with the ``concurrent_winding`` policy
        (None: the gadget has no motor to run while the robots move). The state
        after running the motor is :meth:`apply` of ``wind`` / ``unwind`` commands."""
        return None

    def apply(self, state: Any, command: GadgetCommand, fraction: float = 1.0) -> Any:
        """The state once ``fraction`` of ``command`` has run."""
        return state

    def check_state(self, state: Any, shape: CableShape, slack: float = 0.0) -> str | None:
        """The validator's check of the state against the cable (``slack``: how much
        the cable may have changed since the planner's last step [m]): None when
        they agree, else why not."""
        return None

    def predict(self, attach: NDArray[np.float64], slider: tuple[NDArray[np.float64],
                NDArray[np.float64]] | None, source: NDArray[np.float64],
                state: Any = None) -> CableShape:
        """Straight cable from the attach point (tool or master hand), through the slider
        if any, to the source. ``slider`` is (bottom point s, top point s + b). Default:
        straight lines."""
        pts = [attach] if slider is None else [attach, slider[0], slider[1]]
        return CableShape(np.array([*pts, source], dtype=float), state)

    def check_shape(self, shape: CableShape) -> str | None:
        """The constraints the gadget adds on a predicted cable: None when ``shape``
        is fine, else why not (one short phrase, e.g. "cable budget exceeded")."""
        return None

    def viewer_shapes(self, T_world_hands: Mapping[str, NDArray[np.float64]]
                      ) -> list[ViewerShape]:
        """What a viewer should draw for the gadget (default: a ball at the source)."""
        T = np.eye(4)
        T[:3, 3] = self.source(T_world_hands)
        return [ViewerShape("sphere", (0.03,), T)]
