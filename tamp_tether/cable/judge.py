"""Judge a finished master-only plan against the straight cable (paper baseline TMS).

The cable is one straight segment from the gadget's source to the tool's
attach point. It is checked at every sample against every robot link, the
table, the obstacles and the tool; every release of the tool while the
gadget pulls on it (no tension hold) is a placement under tension; and for a
gadget that must be commanded (a pulley) every motor command the moving cable
would need is one the plan does not make. Any of these makes the verdict
``cable_collision`` (the paper's Δ).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from tamp_tether.cable.ends import TRIM_SOURCE, TRIM_TOOL
from tamp_tether.gadgets.api import Gadget
from tamp_tether.geometry import trim_segment
from tamp_tether.task.actions import Action, Regrasp, Release
from tamp_tether.task.trajectory import Sample
from tamp_tether.world.collision import Scene
from tamp_tether.world.world import World


@dataclass(frozen=True)
class CableHit:
    sample: int
    action: int
    bodies: tuple[str, ...]


@dataclass(frozen=True)
class CableVerdict:
    """Attributes:
    status: ``success`` or ``cable_collision``.
    hits: Samples where the cable touches something, with the bodies.
    releases_under_tension: Actions releasing the tool while the cable pulls on it.
    min_clearance: Smallest cable clearance over the samples [m].
    samples: Samples checked.
    uncommanded: For a gadget with motor commands (a pulley): the commands the
        straight cable would have needed that this plan does not carry out.
    """

    status: str
    hits: tuple[CableHit, ...] = field(default_factory=tuple)
    releases_under_tension: tuple[int, ...] = field(default_factory=tuple)
    min_clearance: float = float("inf")
    samples: int = 0
    uncommanded: int = 0

    def summary(self) -> str:
        if self.status == "success":
            return f"success (min cable clearance {self.min_clearance:.4f} m)"
        parts = []
        if self.hits:
            bodies = sorted({b for h in self.hits for b in h.bodies})
            parts.append(f"cable touches {', '.join(bodies)} at {len(self.hits)} of "
                         f"{self.samples} samples (first: sample {self.hits[0].sample}, "
                         f"action {self.hits[0].action})")
        if self.releases_under_tension:
            parts.append(f"{len(self.releases_under_tension)} placement(s) under tension "
                         f"(actions {', '.join(map(str, self.releases_under_tension))})")
        if self.uncommanded:
            parts.append(f"the gadget would need {self.uncommanded} motor commands the plan "
                         "does not make (the cable goes slack or over-extends)")
        return "cable_collision: " + "; ".join(parts)


def straight_cable_clear(world: World, gadget: Gadget):
    """A test ``ok(q, T_world_tool, holder)`` that the straight cable from the
    source to the carried tool touches nothing (for the CSH baseline's motion
    constraints), with the same trimmed capsule as the judge."""
    kin = world.kin

    def ok(q, T_world_tool, holder: str) -> bool:
        hands = kin.tcp_poses(q, world.arms_of("assistant"))
        attach = world.attach_frame(q, T_world_tool)[:3, 3]
        p0, p1 = trim_segment(attach, gadget.source(hands), TRIM_TOOL, TRIM_SOURCE)
        scene = Scene(tool=T_world_tool, tool_holders=frozenset({holder}))
        return world.collision.segment_clearance(q, scene, p0, p1).distance > 0.0

    return ok


def judge_straight_cable(world: World, gadget: Gadget, actions: list[Action],
                         samples: Iterable[Sample]) -> CableVerdict:
    """Check the straight cable at every sample and the releases under tension."""
    hits, clearance, n = [], float("inf"), 0
    motor = gadget.winds_on_command
    state, uncommanded = None, 0
    for s in samples:
        n += 1
        hands = world.kin.tcp_poses(s.q, world.arms_of("assistant"))
        source = gadget.source(hands)
        attach = world.attach_frame(s.q, s.T_world_tool)[:3, 3]
        if motor:  # the plan makes no motor command: count those the cable needs
            shape = gadget.predict(attach, None, source, state)
            if state is None:
                state = gadget.initial_state(shape)
            state, cmd = gadget.command(state, shape)
            uncommanded += cmd is not None
        p0, p1 = trim_segment(attach, source, TRIM_TOOL, TRIM_SOURCE)
        scene = Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=not s.holders)
        c = world.collision.segment_clearance(s.q, scene, p0, p1)
        clearance = min(clearance, c.distance)
        if c.distance <= 0.0:
            bodies = world.collision.segment_contacts(s.q, scene, p0, p1)
            hits.append(CableHit(s.index, s.action, tuple(bodies)))
    releases = ()
    if gadget.tension_on_release and world.cable_end.on_tool:
        releases = tuple(i for i, a in enumerate(actions) if isinstance(a, (Release, Regrasp)))
    status = "cable_collision" if hits or releases or uncommanded else "success"
    return CableVerdict(status, tuple(hits), releases, clearance, n, uncommanded)
