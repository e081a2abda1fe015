"""The cable's constraints at one master sample (checkConstraints and isReusable
of the paper's Algorithm 1) and the geometry they need: where the cable is
attached, where the slider and the source are, the cable's shape and the scene
that holds both segments. :class:`tamp_tether.cable.ams.AMSPlanner` (the loop of
Algorithm 1) asks these checks; the later stages (blend, tension holds, tied
free-hand moves) ask the same checks of their own poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tamp_tether.cable.candidates import BEND_MARGIN_DEG
from tamp_tether.cable.ends import TRIM_SLIDER, TRIM_SOURCE, TRIM_TOOL, WINDING_SLACK, past_exit
from tamp_tether.cable.slider import AMSOptions, AssistantSample, SliderGrasp, chain
from tamp_tether.gadgets.api import CableShape, Gadget
from tamp_tether.geometry import Mat4, angle_between, inv, norm, trim_segment
from tamp_tether.motion.paths import moves_collide
from tamp_tether.task.trajectory import Sample
from tamp_tether.world.collision import Attached, Scene
from tamp_tether.world.ik import AxisTarget, IKOptions, PoseTarget
from tamp_tether.world.world import World

_X = np.array([1.0, 0.0, 0.0])


@dataclass
class Check:
    """What a check found: ``ok``, else ``why`` not; the assistant configuration
    ``q``, the cable polyline and (when computed) its clearance [m]."""

    ok: bool
    why: str = ""
    q: NDArray[np.float64] | None = None
    clearance: float | None = None
    cable: NDArray[np.float64] | None = None


class CableChecks:
    """The constraints on the slider, the assistant and the cable.

    Args:
        world: The world.
        gadget: The gadget (its source of the cable, shape prediction and limits).
        rng: Random generator of the slider hand's IK restarts.
        options: Alg. 1's options (heights, margins, steps).
        slider_arms: The arms that may hold the slider (default: the assistant's; the
            CMS baseline gives the master's left arm). A hand-held gadget keeps its hand.
    """

    def __init__(self, world: World, gadget: Gadget, rng: np.random.Generator,
                 options: AMSOptions | None = None,
                 slider_arms: Sequence[str] | None = None) -> None:
        self.w = world
        held = gadget.holding_arm()  # a hand-held gadget keeps its hand
        self.slider_arms = tuple(a for a in (slider_arms or world.arms_of("assistant"))
                                 if a != held)
        self.rng = rng
        self.gadget = gadget
        self.opt = options or AMSOptions()
        sc = world.scenario
        self.omega = sc.cable.omega
        self.tol = sc.cable.omega_tolerance
        # a little inside the limit: the motion between two checked samples stays within it
        self.max_bend = sc.cable.max_bend - math.radians(BEND_MARGIN_DEG)
        self.b = sc.cable.slider.offset
        #: cable clearance every slider pose keeps [m] (``planner.clearance.cable``)
        self.cable_margin = sc.planner.clearance.cable
        self._assistant = tuple(world.arms_of("assistant"))
        #: the gadget winds on command: a change of the cable's length costs motor time
        self.winds = gadget.winds_on_command
        self._tcp_box: dict[int, Mat4] = {}
        self._shoulders: dict[tuple, NDArray[np.float64]] = {}
        self._reach: dict[str, tuple[float, NDArray[np.float64]]] = {}

    # --- geometry ---------------------------------------------------------------
    def attach(self, s: Sample) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        T = self.w.attach_frame(s.q, s.T_world_tool)
        return T[:3, 3], T[:3, :3]

    def source(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.gadget.source(self.w.kin.tcp_poses(q, self._assistant))

    def slider_point(self, q: NDArray[np.float64], g: SliderGrasp) -> NDArray[np.float64]:
        """The slider's bottom point s with the slider hand at ``q`` (the box hangs
        b / 2 below the TCP)."""
        T = self.w.kin.tcp_pose(q, g.arm)
        return T[:3, 3] - np.array([0.0, 0.0, self.b / 2])

    def candidate_yaw(self, s_pt: NDArray[np.float64], g: SliderGrasp,
                      roll: float | None) -> float | None:
        """Azimuth [rad] of the slider hand's approach axis for a candidate's ``roll``
        (from the horizontal direction shoulder -> slider), None for a free roll."""
        if roll is None:
            return None
        d = s_pt - self._shoulder(g)
        return math.atan2(float(d[1]), float(d[0])) + roll

    def _shoulder(self, g: SliderGrasp) -> NDArray[np.float64]:
        """The origin of the slider arm's first joint (fixed through the plan: the torso
        stays at its home, or at the grasp's turn)."""
        key = (g.arm, g.torso, g.turn)
        sh = self._shoulders.get(key)
        if sh is None:
            q = self.w.home
            if g.torso is not None:
                q[self.w.kin.q_index(g.torso)] = g.turn
            sh = self.w.kin.frame_pose(q, self.w.kin.arms[g.arm].joints[0])[:3, 3]
            self._shoulders[key] = sh
        return sh

    def hand_yaw(self, q: NDArray[np.float64], g: SliderGrasp) -> float:
        """Azimuth [rad] of the slider hand's approach axis at ``q``."""
        z = self.w.kin.tcp_pose(q, g.arm)[:3, 2]
        return math.atan2(float(z[1]), float(z[0]))

    def beyond_reach(self, centre: NDArray[np.float64], g: SliderGrasp,
                     yaw: float | None) -> bool:
        """The slider hand's TCP at ``centre`` (held upright; its approach at azimuth
        ``yaw``, None: any) puts the hand link's origin farther from the arm's first
        joint than the arm ever reaches (:meth:`Kinematics.hand_reach`, plus 1 mm for
        the IK's tolerances): no IK can solve it. With the yaw free, the hand's origin
        lies on a horizontal circle about the TCP's vertical; the nearest point counts."""
        r = self._reach.get(g.arm)
        if r is None:
            kin = self.w.kin
            a = kin.arms[g.arm]
            T_hand, T_tcp = kin.frame_poses(self.w.home, [a.hand_link, a.tcp_frame])
            v = inv(T_tcp)[:3, :3] @ (T_hand[:3, 3] - T_tcp[:3, 3])  # the hand in the TCP
            r = self._reach[g.arm] = (kin.hand_reach(g.arm) + 1e-3, v)
        radius, v = r
        shoulder = self._shoulder(g)
        if yaw is not None:
            hand = centre + _tcp_pose(centre, g.up, yaw)[:3, :3] @ v
            return norm(hand - shoulder) > radius
        # the TCP's x axis is vertical: v's x component is the hand's height over it
        d = centre + np.array([0.0, 0.0, g.up * v[0]]) - shoulder
        rho = math.hypot(float(v[1]), float(v[2]))
        return math.hypot(math.hypot(float(d[0]), float(d[1])) - rho, float(d[2])) > radius

    def cable_shape(self, t, s, h) -> CableShape:
        """The gadget's cable from the attach point t through the slider at s to h."""
        return self.gadget.predict(t, (s, s + np.array([0.0, 0.0, self.b])), h)

    def cable_jump(self, before: NDArray[np.float64], after: NDArray[np.float64]) -> bool:
        """The cable's length changes by more than ``WINDING_SLACK`` from one slider step
        to the next (polylines), with a gadget that winds on command
        (``over_extension``): its commands are made at the steps only, so within such
        a step the cable would go slack or over-extend past what a command fixes."""
        if not self.winds:
            return False
        return abs(CableShape(after).length - CableShape(before).length) > WINDING_SLACK

    def scene(self, s: Sample, g: SliderGrasp, pts: NDArray[np.float64],
              touching: frozenset[str] = frozenset()) -> Scene:
        seg1 = trim_segment(pts[0], pts[1], TRIM_TOOL, TRIM_SLIDER)
        seg2 = trim_segment(pts[2], pts[-1], TRIM_SLIDER, TRIM_SOURCE)
        T_tcp_box = self._tcp_box.get(g.index)
        if T_tcp_box is None:
            T_tcp_box = inv(g.T_slider_tcp)
            T_tcp_box[:3, 3] += T_tcp_box[:3, :3] @ np.array([0.0, 0.0, self.b / 2])
            self._tcp_box[g.index] = T_tcp_box
        return Scene(tool=s.T_world_tool, tool_holders=s.holders, tool_resting=s.near_table,
                     slider=Attached(g.arm, T_tcp_box), cable=(seg1, seg2),
                     cable_touching=touching)

    # --- constraints ----------------------------------------------------------------
    def pose_fault(self, s_pt: NDArray[np.float64], t: NDArray[np.float64],
                   R: NDArray[np.float64], tol: float | None = None) -> str:
        """The first of :meth:`check`'s tests that the slider point alone fails, with the
        tool's attach point t and frame R at the sample (they ask nothing of the
        assistant): the slider too low, the tool-slider distance off ``omega`` by more
        than ``tol`` (None: the scenario's tolerance), the bend at the tool; "" when it
        passes them."""
        if s_pt[2] < self.w.table.top + self.opt.min_height:
            return "slider too low"
        mu_ts = s_pt - t
        if abs(norm(mu_ts) - self.omega) > (self.tol if tol is None else tol):
            return "tool-slider distance"
        if angle_between(mu_ts, R[:, 2]) > self.max_bend:
            return "bend at the tool"
        return ""

    def check(self, s_pt: NDArray[np.float64], sample: Sample, g: SliderGrasp,
              q_warm: NDArray[np.float64], q_arm: NDArray[np.float64] | None = None,
              touching: frozenset[str] = frozenset(), tol: float | None = None,
              first: bool = False, coarse: bool = False, margin: bool = True,
              jump: bool = True, yaw: float | None = None) -> Check:
        """checkConstraints (with IK) or isReusable (``q_arm`` given: no IK).

        ``tol`` overrides the tool-slider distance tolerance (transition steps lie
        off the candidate sphere). ``first``: the first pose of a sequence (the
        assistant gets there by a free move): IK with restarts, no joint-jump limit.
        ``coarse``: only the geometric tests (height, distance, bends), no IK.
        ``margin``: require the clearance margin of a newly chosen candidate (every
        pose keeps the scenario's cable margin, ``planner.clearance.cable``).
        ``jump``: limit the slider arm's joint change from ``q_warm``. ``yaw``: the
        azimuth [rad] of the hand's approach axis (None: free about the vertical)."""
        w = self.w
        t, R = self.attach(sample)
        fault = self.pose_fault(s_pt, t, R, tol)
        if fault:
            return Check(False, fault)
        mu_ts = s_pt - t
        arm = chain(w.kin, g)
        q = sample.q.copy()
        q[arm.q_index] = q_warm[arm.q_index]
        h = self.source(q)
        top = s_pt + np.array([0.0, 0.0, self.b])
        if angle_between(mu_ts, h - top) > self.max_bend:
            return Check(False, "bend at the slider")
        if coarse:
            return Check(True)
        if q_arm is None:
            centre = s_pt + np.array([0.0, 0.0, self.b / 2])
            # not with restarts (``first``): they draw from the rng, which later
            # checks read, whether the attempts succeed or not
            if not first and self.beyond_reach(centre, g, yaw):
                return Check(False, "no IK for the slider hand")
            if yaw is None:
                target = AxisTarget(arm.tcp_frame, centre, _X, np.array([0.0, 0.0, g.up]))
            else:
                target = PoseTarget(arm.tcp_frame, _tcp_pose(centre, g.up, yaw))
            ik_opt = IKOptions(max_iterations=40, restarts=3 if first else 0)
            try:
                res = w.ik.solve(q, [target], [g.arm], ik_opt, self.rng)
            except RuntimeError:
                if yaw is not None:
                    raise
                # placo's axis task gives a NaN step when the warm start meets the axis
                # exactly (as after a candidate with a set roll): the same slider pose
                # with the hand's present turn is a solution of the free one
                target = PoseTarget(arm.tcp_frame, _tcp_pose(centre, g.up, self.hand_yaw(q, g)))
                res = w.ik.solve(q, [target], [g.arm], ik_opt, self.rng)
            if not res.converged:
                return Check(False, "no IK for the slider hand")
            q = res.q
        else:
            q[arm.q_index] = q_arm
        if jump and not first and (np.max(np.abs(q[arm.q_index] - q_warm[arm.q_index]))
                                   > self.opt.max_joint_step):
            return Check(False, "slider arm joint jump")
        h = self.source(q)
        shape = self.cable_shape(t, s_pt, h)
        refused = self.gadget.check_shape(shape)
        if refused:
            return Check(False, f"gadget: {refused}")
        pts = shape.points
        scene = self.scene(sample, g, pts, touching)
        if w.collision.in_collision(q, scene):
            return Check(False, "collision")
        if jump and not first and q_arm is None and self.sweep_collides(q_warm, q, arm, scene):
            return Check(False, "slider arm sweep collides")
        clearance = None
        # every pose keeps the cable margin; a newly chosen candidate Alg. 1's larger one
        need = self.cable_margin
        if margin and q_arm is None and not first:
            need = max(need, self.opt.margin)
        if need > 0:
            clearance = self.clearance(q, scene)
            if clearance < need:
                return Check(False, "cable clearance below the margin")
        return Check(True, q=q, cable=pts, clearance=clearance)

    def clearance_of(self, c: Check, sample: Sample, g: SliderGrasp, touching) -> float:
        """Cable clearance of a passed check (reusing it when the check computed it)."""
        if c.clearance is not None:
            return c.clearance
        return self.clearance(c.q, self.scene(sample, g, c.cable, touching))

    def clearance(self, q, scene: Scene) -> float:
        """The cable's clearance [m] beyond its first ``MARGIN_EXIT`` from the tool
        (where it leaves the tool): the slider -> source segment's and the rest of the
        tool -> slider segment's, against everything the scene checks them against."""
        p0, p1 = scene.cable[1]
        c2 = self.w.collision.segment_clearance(q, scene, p0, p1).distance
        # segment 1 is measured beyond the exit only (no margin is asked before it)
        return min(c2, self._exit_clearance(q, scene))

    def sweep_collides(self, q_from, q_to, arm, scene: Scene) -> bool:
        """The move from the previous step ``q_from`` to ``q_to`` (the slider arm ``arm``,
        and the master's arm when it moved between the two samples, on one straight
        joint line; the cable as at ``q_to``) hits something in between: checked every
        ``sweep_step`` rad, finer beside a configuration where a moving arm is near a
        contact (:func:`tamp_tether.motion.paths.moves_collide`); or the master's arms
        on their line, the slider arm where the cable leaves it (at ``q_to``), come
        closer to the cable than its margin at those steps. The end itself is checked
        by the caller. A master move longer than a step keeps the margin as two do."""
        kin = self.w.kin
        moving = [a for a in kin.arms.values() if a.name == arm.name or np.any(
            np.abs(np.asarray(q_to)[a.q_index] - np.asarray(q_from)[a.q_index]) > 1e-12)]
        if moves_collide(self.w, q_from, q_to, [a.name for a in moving], scene,
                         self.opt.sweep_step):
            return True
        others = [a for a in moving if a.name != arm.name]
        if self.cable_margin <= 0 or not others:
            return False
        idx = np.concatenate([a.q_index for a in others])
        a, b = np.asarray(q_from, dtype=float)[idx], np.asarray(q_to, dtype=float)[idx]
        n = int(np.ceil(np.max(np.abs(b - a)) / self.opt.sweep_step))
        q = np.array(q_to, dtype=float, copy=True)
        for k in range(1, n):
            q[idx] = a + (b - a) * (k / n)
            if self.clearance(q, scene) < self.cable_margin:
                return True
        return False

    def _exit_clearance(self, q, scene: Scene) -> float:
        """Clearance of segment 1 beyond the exit zone (MARGIN_EXIT from the tool):
        the clearance margin is not asked of the cable where it leaves the tool."""
        p0, p1 = scene.cable[0]
        start = past_exit(p0, p1)
        if start is None:
            return float("inf")
        return self.w.collision.segment_clearance(q, scene, start, p1).distance

    def arm_near_cable(self, q, scene: Scene, arm: str, margin: float) -> bool:
        """A link or the hand of ``arm`` comes closer than ``margin`` [m] to a cable
        segment of ``scene`` (surface to surface)."""
        coll = self.w.collision
        robot, side = arm.split(".")
        bodies = (f"{robot}/{side.upper()}_", f"{robot}/{side}_hand")
        r = coll.cable_radius + margin
        for p0, p1 in scene.cable:
            for name in coll.segment_contacts(q, scene, p0, p1, radius=r):
                if name.startswith(bodies):
                    return True
        return False

    def why_collision(self, q, sample, g, pts, touching) -> str:
        contacts = self.w.collision.contacts(q, self.scene(sample, g, pts, touching), g.arm)
        return f"collision {contacts[0]}" if contacts else "collision"

    def free_arm(self, g: SliderGrasp) -> str | None:
        """The assistant's other arm when it holds the slider (None otherwise)."""
        if g.arm not in self.w.arms_of("assistant"):
            return None
        other = next(a for a in self.w.arms_of("assistant") if a != g.arm)
        return None if other == self.gadget.holding_arm() else other

    def kept(self, s_prev, sample, g, q_prev, touching) -> Check:
        """isReusable: the previous slider pose and arm configuration at this sample,
        the master's move from ``q_prev`` (the previous sample) to it included."""
        if s_prev is None:
            return Check(False, "no previous pose")
        arm = chain(self.w.kin, g)
        c = self.check(s_prev, sample, g, q_prev, q_arm=q_prev[arm.q_index], touching=touching)
        if c.ok and self.sweep_collides(q_prev, c.q, arm,
                                        self.scene(sample, g, c.cable, touching)):
            return Check(False, "the master's move to it collides")
        return c

    def no_jump(self, c: Check, steps: Sequence[AssistantSample]) -> Check:
        """``c`` unless its cable's length jumps from the last step's (winding)."""
        if c.ok and steps and self.cable_jump(steps[-1].cable, c.cable):
            return Check(False, "cable length jump (winding)")
        return c

    def q_from(self, step: AssistantSample, sample: Sample, g: SliderGrasp):
        q = sample.q.copy()
        q[chain(self.w.kin, g).q_index] = step.q_arm
        return q


def _tcp_pose(centre: NDArray[np.float64], up: float, yaw: float) -> Mat4:
    """The slider hand's TCP at the slider centre: x axis vertical (``up``), approach z
    horizontal at azimuth ``yaw`` [rad] (as :attr:`SliderGrasp.T_slider_tcp`)."""
    T = np.eye(4)
    x = np.array([0.0, 0.0, up])
    z = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, centre
    return T
