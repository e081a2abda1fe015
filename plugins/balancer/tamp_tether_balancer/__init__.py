"""The tool balancer: a spring reel hung above the workspace at a fixed anchor.

Its string runs from the anchor through the cable slider to the tool under a
constant tension, so the cable is straight and a tool no hand holds is pulled
(placements need the assistant to hold the cable).

Scenario keys (``gadget:``): ``anchor`` [m] (world position of the reel's
outlet), ``tension`` [N] (> 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tamp_tether.errors import ScenarioError
from tamp_tether.gadgets.api import Gadget, ViewerShape, check_keys

__version__ = "0.1.0"


def _vector3(params: Mapping[str, Any], key: str, file: str) -> NDArray[np.float64]:
    v = params.get(key)
    if (not isinstance(v, (list, tuple)) or len(v) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            or not all(math.isfinite(float(x)) for x in v)):
        raise ScenarioError(file, f"gadget.{key}", "a list of 3 numbers [m]", repr(v))
    return np.array(v, dtype=float)


class Balancer(Gadget):
    """Constant-tension tool balancer at a fixed anchor."""

    name: ClassVar[str] = "balancer"
    api_version: ClassVar[int] = 2
    policies: ClassVar[frozenset[str]] = frozenset({"tension_hold"})
    KEYS: ClassVar[tuple[str, ...]] = ("anchor", "tension")

    def __init__(self, anchor: NDArray[np.float64], tension: float) -> None:
        self.anchor = np.asarray(anchor, dtype=float)
        self.tension = float(tension)

    @classmethod
    def from_params(cls, params: Mapping[str, Any], file: str) -> Balancer:
        check_keys(params, cls.KEYS, "balancer", file)
        if "anchor" not in params:
            raise ScenarioError(file, "gadget.anchor", "the balancer anchor [x, y, z] [m]",
                                "nothing")
        anchor = _vector3(params, "anchor", file)
        tension = params.get("tension", 10.0)
        if isinstance(tension, bool) or not isinstance(tension, (int, float)) or not (
                0.0 < float(tension) <= 500.0):
            raise ScenarioError(file, "gadget.tension", "a force [N] > 0 and <= 500",
                                repr(tension))
        return cls(anchor, float(tension))

    def source(self, T_world_hands: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        return self.anchor.copy()

    def viewer_shapes(self, T_world_hands: Mapping[str, NDArray[np.float64]]
                      ) -> list[ViewerShape]:
        """The reel: a drum (10 cm across, axis horizontal) just above its outlet."""
        T = np.eye(4)
        T[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        T[:3, 3] = self.anchor + np.array([0.0, 0.0, 0.06])
        return [ViewerShape("cylinder", (0.05, 0.08), T, (0.2, 0.3, 0.8))]
