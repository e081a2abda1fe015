"""The gadget plugin interface (version 1).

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
- :meth:`Gadget.viewer_shapes` (optional): what a viewer should draw for it.

The core never imports a plugin by name; it only calls these methods.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

#: Version of this interface; a plugin declares the version it implements.
API_VERSION = 1

#: Policies the core implements, by the name a gadget declares in ``policies``.
POLICIES = {
    "tension_hold": "the cable pulls a tool no hand holds: before every release of the "
                    "tool the assistant's free hand holds the cable, and lets go after",
}


@dataclass(frozen=True)
class CableShape:
    """The cable as straight segments, source side last.

    Attributes:
        points: (K, 3) polyline from the tool attach point to the source [m].
        state: The gadget state after this shape (e.g. cable paid out).
    """

    points: NDArray[np.float64]
    state: Any = None

    @property
    def length(self) -> float:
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

    def initial_state(self) -> Any:
        """Gadget state at the start of a plan (None for a stateless gadget)."""
        return None

    def predict(self, attach: NDArray[np.float64], slider: tuple[NDArray[np.float64],
                NDArray[np.float64]] | None, source: NDArray[np.float64],
                state: Any = None) -> CableShape:
        """Straight cable from the tool attach point, through the slider if any, to the
        source. ``slider`` is (bottom point s, top point s + b). Default: straight lines."""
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
