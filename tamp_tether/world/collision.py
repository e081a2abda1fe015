"""Collision geometry of the whole workcell (coal, through Pinocchio) and its queries.

Bodies: every robot link with geometry, the table, the obstacles, the tool, the
cable slider and up to two cable segments (capsules). Robots move with ``q``;
the tool, slider and cable are placed per query by a :class:`Scene`. Queries
are stateless from the caller's view: configuration and scene in, answer out.

Pairs never checked: links of one robot joined by a joint (directly or through
links without geometry) or disabled by its model's SRDF (``robots/<name>/*.srdf``,
read with Pinocchio's SRDF reader), bodies that are both fixed to the world,
the tool against the hands that hold it (and the table while it rests on it),
the slider against the hand that holds it, the cable against the slider, and
the cable's last segment (the one towards the source, which a free hand grabs;
the whole cable when it is one segment) against the hands declared touching
it. The planner's world counts a robot pair closer than its clearance margin
as a collision; :meth:`CollisionWorld.exact` (the validator's) counts contact only.
A cable leaving a hand (a suction cup's tube) is checked against that hand like
against anything else: the first few centimetres from its fitting are trimmed
by the caller, the rest must stay off the cup and the wrist.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections import OrderedDict
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tamp_tether.geometry import Mat4, segment_pose
from tamp_tether.world.bounds import ball, corners
from tamp_tether.world.kinematics import Kinematics
from tamp_tether.world.robot_model import adjacent_links
from tamp_tether.world.shapes import Solid

N_CABLE = 2  # cable segment slots: tool -> slider, slider -> source
#: Pair modes whose query data a collision world holds at once (the least recently used
#: is dropped beyond it, :meth:`CollisionWorld._keep`).
MAX_PAIR_MODES = 12


@dataclass(frozen=True)
class Attached:
    """A body carried rigidly by an arm: its pose in that arm's TCP frame.

    For a tool held with grasp ``T_tool_tcp`` use ``Attached(arm, inv(T_tool_tcp))``.
    """

    arm: str
    T_tcp_body: Mat4


Placement = Mat4 | Attached


@dataclass(frozen=True)
class Scene:
    """Where the movable non-robot bodies are, and who touches what.

    Build a new Scene when something moves; do not mutate the arrays of one
    already passed to a query (queries recognise a Scene they have just placed).

    Attributes:
        tool: T_world_tool, or the arm carrying it, or None (no tool in the scene).
        tool_holders: Arms whose hand touches the tool (the carrying arm is implied).
        tool_resting: The tool lies on the table (tool-table contact allowed).
        slider: T_world_slider, or the arm carrying it, or None.
        slider_holder: Arm touching a world-placed slider (the carrying arm is implied).
        cable: Cable segments as (p0, p1) capsule axes in the world [m]; the caller
            trims the ends where the cable is attached (tool, slider, source).
        cable_touching: Arms whose hand may touch the cable's last segment (the slider
            -> source one, where a free hand grabs it; the whole cable when it has one
            segment) and a probe.
        margin_arms: Arms whose links and hand must keep ``margin`` [m] from every
            robot body off that arm (closer counts as a collision).
        margin: See ``margin_arms``.
    """

    tool: Placement | None = None
    tool_holders: frozenset[str] = frozenset()
    tool_resting: bool = False
    slider: Placement | None = None
    slider_holder: str | None = None
    cable: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...] = ()
    cable_touching: frozenset[str] = frozenset()
    margin_arms: frozenset[str] = frozenset()
    margin: float = 0.0

    @property
    def all_tool_holders(self) -> frozenset[str]:
        if isinstance(self.tool, Attached):
            return self.tool_holders | {self.tool.arm}
        return self.tool_holders

    @property
    def all_slider_holder(self) -> str | None:
        return self.slider.arm if isinstance(self.slider, Attached) else self.slider_holder


@dataclass(frozen=True)
class Contact:
    """A colliding pair, by body name (``master/RARM_J3``, ``table``, ``cable/1``)."""

    body_a: str
    body_b: str

    def __str__(self) -> str:
        return f"{self.body_a} <-> {self.body_b}"


@dataclass(frozen=True)
class Clearance:
    """Smallest distance [m] between checked bodies, and the pair attaining it."""

    distance: float
    body_a: str
    body_b: str


#: The classes of checked pairs :meth:`CollisionWorld.close_pairs` names: two robots;
#: one robot's own links; a robot and the table or an obstacle; the tool or the slider
#: and anything but the cable; the cable and anything.
CLEARANCE_CLASSES = ("robot_robot", "robot_self", "robot_environment", "tool_slider", "cable")


@dataclass
class _Body:
    name: str
    kind: str  # robot | env | tool | slider | cable | probe
    robot: str = ""
    joint: int = 0
    arm_hand: str = ""  # arm name when this geometry belongs to that arm's hand
    geoms: list[int] = field(default_factory=list)


class CollisionWorld:
    """All collision bodies of the workcell.

    Args:
        kin: The combined kinematic model (robot geometry comes from its URDF).
        env: Fixed bodies in the world frame (table, obstacles).
        tool: Tool shapes in the tool frame.
        slider_size: Slider box edges [m].
        cable_radius: Cable radius [m].
        margins: Clearance margins [m] by pair class (``robot_robot``, ``robot_self``,
            ``robot_environment``): a pair of that class closer than its margin is a
            collision for every query. A pair already closer at the robots' home keeps
            that distance less 1 mm (:attr:`home_capped`). :meth:`exact` is the same
            world without margins (the validator's).
    """

    #: Pair classes a margin can be set for.
    MARGIN_CLASSES = ("robot_robot", "robot_self", "robot_environment")
    #: A margin capped at the home distance keeps this much less than that distance [m].
    HOME_SLACK = 0.001

    def __init__(self, kin: Kinematics, env: list[Solid], tool: list[Solid],
                 slider_size: tuple[float, float, float], cable_radius: float,
                 margins: dict[str, float] | None = None) -> None:
        self._args = (kin, env, tool, slider_size, cable_radius)
        self._exact: CollisionWorld | None = None
        self.margins = {c: float(m) for c, m in (margins or {}).items() if m > 0.0}
        unknown = set(self.margins) - set(self.MARGIN_CLASSES)
        if unknown:
            raise ValueError(f"margins for unknown pair classes: {sorted(unknown)}")
        self.kin = kin
        self.model = kin.model
        self._data = self.model.createData()
        gm = pin.buildGeomFromUrdfString(self.model, kin.urdf, pin.COLLISION)
        self.cable_radius = cable_radius
        self._bodies: list[_Body] = []
        self._geom_body: list[int] = []
        hand_of = {a.hand_link: a.name for a in kin.arms.values()}
        by_link: dict[str, int] = {}
        for gi, go in enumerate(gm.geometryObjects):
            link = self.model.frames[go.parentFrame].name
            if link not in by_link:
                robot = link.split("/", 1)[0]
                by_link[link] = len(self._bodies)
                self._bodies.append(_Body(link, "robot", robot, int(go.parentJoint),
                                          hand_of.get(link, "")))
            self._bodies[by_link[link]].geoms.append(gi)
            self._geom_body.append(by_link[link])

        def add(name: str, kind: str, geom: coal.CollisionGeometry, T: Mat4) -> int:
            go = pin.GeometryObject(name, 0, 0, pin.SE3(T), geom)
            gi = gm.addGeometryObject(go)
            if not self._bodies or self._bodies[-1].name != name:
                self._bodies.append(_Body(name, kind))
            self._bodies[-1].geoms.append(gi)
            self._geom_body.append(len(self._bodies) - 1)
            return gi

        for s in env:
            add(s.name, "env", s.geometry, s.T_parent_shape)
        self._tool_geoms = [add("tool", "tool", s.geometry, s.T_parent_shape) for s in tool]
        self._T_tool_shapes = [s.T_parent_shape for s in tool]
        self._slider_geom = add("slider", "slider", coal.Box(*slider_size), np.eye(4))
        self._cable_geoms = [add(f"cable/{k}", "cable", coal.Capsule(cable_radius, 0.1),
                                 np.eye(4)) for k in range(N_CABLE)]
        self._probe_geom = add("probe", "probe", coal.Capsule(cable_radius, 0.1), np.eye(4))
        for go in gm.geometryObjects:
            go.geometry.computeLocalAABB()  # shapes built in Python start without one
        self.geom_model = gm
        joint_arm = {self.model.getJointId(j): a.name for a in kin.arms.values()
                     for j in a.joints}
        #: per body, the arm it belongs to ("" for none)
        self._arm_of = [joint_arm.get(b.joint, "") if b.kind == "robot" else ""
                        for b in self._bodies]
        self._pairs = self._candidate_pairs()
        for a, b in self._pairs:
            gm.addCollisionPair(pin.CollisionPair(a, b))
        self._pair_bodies = [(self._geom_body[a], self._geom_body[b]) for a, b in self._pairs]
        #: per pair mode, its query data, the most recently used last (see _keep)
        self._datas: OrderedDict[tuple, pin.GeometryData] = OrderedDict()
        #: query data built and dropped again (see _keep)
        self.data_evictions = 0
        #: pair modes whose query data this world holds at once (:data:`MAX_PAIR_MODES`)
        self.max_pair_modes = MAX_PAIR_MODES
        #: per query data, its collision results as a Python list (see _results)
        self._result_lists: dict[int, tuple[pin.GeometryData, list]] = {}
        # per pair: its two geometries; per pair mode: its active pairs as an array
        self._geom_a = np.array([a for a, _ in self._pairs], dtype=np.int64)
        self._geom_b = np.array([b for _, b in self._pairs], dtype=np.int64)
        self._active_array: dict[tuple, NDArray[np.int64]] = {}
        self._local_boxes: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        # the geometries that never move in their joints (robots' links, the
        # environment): their indices, joints and placements there
        self._fixed_geoms: tuple | None = None
        self._placed: dict[int, object] = {}  # geometry index -> key of its current placement
        #: capsule geometry index -> [its GeometryObject, its coal.Capsule, half length, radius]
        self._capsules: dict[int, list] = {}
        self._last_scene: Scene | None = None  # the scene placed last (fast path)
        self._last_bp = None
        self._tcp_joint = {a.name: (int(self.model.frames[kin.frame_id(a.tcp_frame)].parentJoint),
                                    self.model.frames[kin.frame_id(a.tcp_frame)].placement.homogeneous)
                           for a in kin.arms.values()}
        self._broadphase: dict[tuple, pin.BroadPhaseManager_SSaPCollisionManager] = {}
        #: per pair mode met so far, its active pairs and their margins (small: kept
        #: when the mode's query data is dropped)
        self._mode_pairs: dict[tuple, tuple[NDArray[np.int64], NDArray[np.float64]]] = {}
        #: per pair index, its two geometries, the lower index first (where Pinocchio's
        #: upper-triangular pair maps hold the pair, whichever order it was added in)
        ends = np.array([(p.first, p.second) for p in self.geom_model.collisionPairs],
                        dtype=np.int64).reshape(-1, 2)
        self._pair_geoms = (ends.min(axis=1), ends.max(axis=1))
        #: (arms, body kinds) -> per pair index: a body of it moves with one of the arms
        #: or is of one of the kinds (:meth:`near`)
        self._moved_pairs: dict[tuple, NDArray[np.bool_]] = {}
        #: never-queried query data every pair mode's own is copied from (:meth:`_mode_data`)
        self._template: pin.GeometryData | None = None
        self._active: dict[tuple, list[int]] = {}  # pair mode -> indices of its active pairs
        #: (pair mode, arm) -> indices of the mode's active pairs with a body of the arm
        self._active_arm: dict[tuple, list[int]] = {}
        #: per pair index: its margin [m]; the pairs whose margin the home capped
        self._pair_margin, self.home_capped = self._margins_at_home()

    # --- pair selection -----------------------------------------------------
    def _candidate_pairs(self) -> list[tuple[int, int]]:
        """Every pair that can ever matter (static filters only)."""
        gm = self.geom_model
        n = len(gm.geometryObjects)
        bodies = [self._bodies[b] for b in self._geom_body]
        adjacent = adjacent_links(ET.fromstring(self.kin.urdf),
                                  {b.name for b in self._bodies if b.kind == "robot"})
        disabled = self._srdf_disabled()
        pairs = []
        for a in range(n):
            for b in range(a + 1, n):
                ba, bb = bodies[a], bodies[b]
                if ba is bb:
                    continue
                kinds = {ba.kind, bb.kind}
                if "probe" in kinds and kinds & {"cable", "slider"}:
                    continue
                if kinds == {"cable"}:
                    continue
                fixed_a = ba.kind == "env" or (ba.kind == "robot" and ba.joint == 0)
                fixed_b = bb.kind == "env" or (bb.kind == "robot" and bb.joint == 0)
                if fixed_a and fixed_b:
                    continue
                if ba.kind == bb.kind == "robot" and ba.robot == bb.robot and (
                        frozenset((ba.name, bb.name)) in adjacent or (a, b) in disabled):
                    continue
                pairs.append((a, b))
        return pairs

    def _srdf_disabled(self) -> set[tuple[int, int]]:
        """Geometry pairs each robot's SRDF disables, read by Pinocchio's SRDF reader
        (its link names prefixed with the robot's role, as in the combined model)."""
        gm = pin.buildGeomFromUrdfString(self.model, self.kin.urdf, pin.COLLISION)
        gm.addAllCollisionPairs()
        every = {(min(cp.first, cp.second), max(cp.first, cp.second))
                 for cp in gm.collisionPairs}
        for role, m in self.kin.robots.items():
            if not m.disabled_pairs:
                continue
            root = ET.Element("robot", name=f"{role}/{m.name}")
            for la, lb, reason in m.disabled_pairs:
                ET.SubElement(root, "disable_collisions", link1=f"{role}/{la}",
                              link2=f"{role}/{lb}", reason=reason)
            pin.removeCollisionPairsFromXML(self.model, gm, ET.tostring(root, "unicode"))
        kept = {(min(cp.first, cp.second), max(cp.first, cp.second))
                for cp in gm.collisionPairs}
        return every - kept

    def _new_data(self) -> pin.GeometryData:
        """Query data whose answers do not depend on the queries before: Pinocchio turns
        on coal's cached GJK guess (each pair's narrow phase starts from its last
        answer), which changed distances in their last bits with the call history (a
        cylinder's, in every one of 200 tries); off, every query starts afresh."""
        gd = pin.GeometryData(self.geom_model)
        with warnings.catch_warnings():  # the flag is deprecated in coal, not removed
            warnings.simplefilter("ignore", DeprecationWarning)
            for req in (*gd.collisionRequests, *gd.distanceRequests):
                req.enable_cached_gjk_guess = False
        return gd

    def _mode_data(self) -> pin.GeometryData:
        """New query data for a pair mode: :meth:`_new_data` with every collision
        request reporting contacts (see :meth:`_data_for`), all pairs active, no margin.
        Once this world has dropped a mode's data (it rebuilds), a copy of one never
        queried, kept for that: setting the 3 600 request flags one by one in Python
        took three times as long as the copy. A world that never drops one (the
        validator's, the exact one) holds no such template."""
        if self._template is not None:
            return self._template.copy()
        gd = self._new_data()
        for req in gd.collisionRequests:
            # With enable_contact off, coal 3.0.2's narrow phase was seen to miss a
            # box-box overlap depending on the pair's previous query (a stale
            # early-exit); with contacts on, every re-check agreed with a fresh query.
            req.enable_contact = True
        if self.data_evictions > 0:
            self._template, gd = gd, gd.copy()
        return gd

    def exact(self) -> CollisionWorld:
        """This world without clearance margins (built once): contact is distance 0."""
        if not self.margins:
            return self
        if self._exact is None:
            self._exact = CollisionWorld(*self._args)
        return self._exact

    def _margins_at_home(self) -> tuple[NDArray[np.float64], list[tuple[str, str, float]]]:
        """Per candidate pair its margin: its class's, capped at its distance at the
        robots' home less :data:`HOME_SLACK` (so that the home, where every plan starts,
        stays free); and those capped pairs as (body, body, margin)."""
        out = np.zeros(len(self._pairs))
        capped: list[tuple[str, str, float]] = []
        if not self.margins:
            return out, capped
        gd = self._new_data()
        pin.updateGeometryPlacements(self.model, self._data, self.geom_model, gd, self.kin.home)
        for k, (ia, ib) in enumerate(self._pair_bodies):
            m = self.margins.get(self._class_of(ia, ib), 0.0)
            if m <= 0.0:
                continue
            d = float(pin.computeDistance(self.geom_model, gd, k).min_distance)
            if d < m + self.HOME_SLACK:
                m = max(0.0, d - self.HOME_SLACK)
                capped.append((self._bodies[ia].name, self._bodies[ib].name, m))
            out[k] = m
        return out, sorted(set(capped))

    def static_contacts(self, tolerance: float = 1e-3) -> list[Contact]:
        """Bodies fixed in the world that interpenetrate by more than ``tolerance`` [m]
        (resting on each other is fine); such pairs are never checked per query."""
        fixed = [gi for gi, b in enumerate(self._geom_body)
                 if self._bodies[b].kind == "env"
                 or (self._bodies[b].kind == "robot" and self._bodies[b].joint == 0)]
        pin.updateGeometryPlacements(self.model, self._data, self.geom_model,
                                     self._data_for(("static",)), self.kin.home)
        gd = self._data_for(("static",))
        out = []
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        for i, a in enumerate(fixed):
            for b in fixed[i + 1:]:
                ba, bb = self._bodies[self._geom_body[a]], self._bodies[self._geom_body[b]]
                if ba is bb or (ba.kind == bb.kind == "robot" and ba.robot == bb.robot):
                    continue
                res.clear()
                ga, gb = self.geom_model.geometryObjects[a], self.geom_model.geometryObjects[b]
                Ta, Tb = gd.oMg[a], gd.oMg[b]
                d = coal.distance(ga.geometry, coal.Transform3s(Ta.rotation, Ta.translation),
                                  gb.geometry, coal.Transform3s(Tb.rotation, Tb.translation),
                                  req, res)
                if d < -tolerance:
                    out.append(Contact(ba.name, bb.name))
        return out

    def body_balls(self) -> dict[str, tuple[int, NDArray[np.float64], float]]:
        """Per robot body: its parent joint, and a ball holding all its shapes: centre in
        that joint's frame and radius [m]."""
        objs = self.geom_model.geometryObjects
        out: dict[str, tuple[int, NDArray[np.float64], float]] = {}
        for b in self._bodies:
            if b.kind == "robot":
                pts = np.concatenate([corners(objs[g].geometry, objs[g].placement.homogeneous)
                                      for g in b.geoms])
                out[b.name] = (b.joint, *ball(pts))
        return out

    def tool_radius(self, T_frame_tool: Mat4) -> float:
        """Radius [m] of a ball about a frame's origin holding the tool, the tool at
        ``T_frame_tool`` in that frame (e.g. a grasp's TCP -> tool)."""
        objs = self.geom_model.geometryObjects
        pts = np.concatenate([corners(objs[g].geometry, T_frame_tool @ T)
                              for g, T in zip(self._tool_geoms, self._T_tool_shapes, strict=True)])
        return float(np.max(np.linalg.norm(pts, axis=1)))

    def tcp_joint(self, arm: str) -> tuple[int, Mat4]:
        """The joint that carries ``arm``'s TCP and the TCP's pose in that joint's frame."""
        return self._tcp_joint[arm]

    # --- per-scene pair activation -------------------------------------------
    def _mode(self, scene: Scene, probe: bool = False) -> tuple:
        return (scene.tool is not None, scene.all_tool_holders, scene.tool_resting,
                scene.slider is not None, scene.all_slider_holder, len(scene.cable),
                scene.cable_touching, probe,
                (scene.margin_arms, scene.margin) if scene.margin > 0 else None)

    def _keep(self, mode: tuple, gd: pin.GeometryData) -> None:
        """Hold ``gd`` as the query data of ``mode``, dropping the least recently used
        mode's data (and its broad phase) beyond ``max_pair_modes``: each holds
        every pair's requests, results and narrow-phase solvers (5.4 MB with the
        four-arm cell's 1 206 pairs), and a long plan meets a hundred modes. A mode
        met again is built again; its answers do not depend on the queries before
        (:meth:`_new_data`), so neither do the plans. The template the modes' data is
        copied from (:meth:`_mode_data`) counts as one of the ``max_pair_modes``."""
        self._datas[mode] = gd  # a new mode: the most recently used
        held = max(1, self.max_pair_modes - (self._template is not None))
        while len(self._datas) > held:
            self._evict_oldest()

    def _evict_oldest(self) -> None:
        """Drop the least recently used mode's query data and its broad phase."""
        old, old_gd = self._datas.popitem(last=False)
        bp = self._broadphase.pop(old, None)
        if bp is not None and bp is self._last_bp:
            self._last_scene, self._last_bp = None, None
        self._result_lists.pop(id(old_gd), None)
        self.data_evictions += 1

    def drop_query_data(self) -> None:
        """Drop every pair mode's query data and broad phase, and the template they are
        copied from, here and in the exact world (:meth:`exact`): the memory of a world
        whose queries are done for now (about 5.4 MB a mode, up to ``max_pair_modes``
        of them). A later query builds again what it needs; its answers do not depend
        on the queries before (:meth:`_new_data`), so nothing it answers changes."""
        for cw in (self, self._exact):
            if cw is None:
                continue
            while cw._datas:
                cw._evict_oldest()
            cw._template = None

    def _data_for(self, mode: tuple) -> pin.GeometryData:
        gd = self._datas.get(mode)
        if gd is not None:
            self._datas.move_to_end(mode)
            return gd
        gd = self._mode_data()
        if mode == ("static",):
            self._keep(mode, gd)
            return gd
        # coal reports a pair colliding closer than its margin; the broad phase built
        # on this data inflates the pair's boxes to match
        self._set_pairs(gd, *self._mode_arrays(mode))
        self._keep(mode, gd)
        return gd

    def _mode_arrays(self, mode: tuple) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """A pair mode's active pairs (indices) and their coal security margins [m]
        (0 where the mode asks none)."""
        arrays = self._mode_pairs.get(mode)
        if arrays is None:  # a mode met again (its data dropped) reuses its pairs
            pairs = self._pairs_of(mode)
            arrays = self._mode_pairs[mode] = (
                np.array([k for k, _ in pairs], dtype=np.int64),
                np.array([m if m > 0.0 else 0.0 for _, m in pairs], dtype=float))
        return arrays

    def _set_pairs(self, gd: pin.GeometryData, active: NDArray[np.int64],
                   margins: NDArray[np.float64]) -> None:
        """Make exactly the pairs ``active`` active in ``gd``, with these security
        margins (every other pair's 0): two calls into Pinocchio with pair maps, where
        a Python loop over the 1 206 pairs took 2-5 ms a mode (and a long plan builds
        hundreds of modes' data)."""
        first, second = self._pair_geoms
        n = self.geom_model.ngeoms
        on = np.zeros((n, n), dtype=bool)
        on[first[active], second[active]] = True
        m = np.zeros((n, n))
        m[first[active], second[active]] = margins
        gd.setActiveCollisionPairs(self.geom_model, on, True)
        gd.setSecurityMargins(self.geom_model, m, True, False)

    def _pairs_of(self, mode: tuple) -> list[tuple[int, float]]:
        """The active pairs of a pair mode and their margins [m]."""
        (tool_on, holders, resting, slider_on, slider_holder, n_cable, touching, probe,
         margin) = mode
        out = []
        for k, (ia, ib) in enumerate(self._pair_bodies):
            ba, bb = self._bodies[ia], self._bodies[ib]
            if self._pair_active(ba, bb, tool_on, holders, resting, slider_on, slider_holder,
                                 n_cable, touching, probe):
                m = self._pair_margin[k]  # the planner's clearance margin of the pair
                if margin and ba.kind == bb.kind == "robot":
                    arms, m_scene = margin
                    a, b = self._arm_of[ia], self._arm_of[ib]
                    if a != b and (a in arms or b in arms):
                        m = max(m, m_scene)
                out.append((k, float(m)))
        return out

    @staticmethod
    def _pair_active(ba: _Body, bb: _Body, tool_on, holders, resting, slider_on, slider_holder,
                     n_cable, touching, probe) -> bool:
        kinds = {ba.kind, bb.kind}
        if probe:
            if "probe" not in kinds:
                return False
        elif "probe" in kinds:
            return False
        if "tool" in kinds and not tool_on:
            return False
        if "slider" in kinds and not slider_on:
            return False
        for b, o in ((ba, bb), (bb, ba)):
            if b.kind == "cable" and int(b.name.split("/")[1]) >= n_cable:
                return False
            if b.kind == "tool":
                if o.arm_hand and o.arm_hand in holders:
                    return False
                if resting and o.kind == "env" and o.name == "table":
                    return False
            if b.kind == "slider" and o.arm_hand and o.arm_hand == slider_holder:
                return False
            if o.arm_hand and o.arm_hand in touching and (
                    b.kind == "probe" or (b.kind == "cable"
                                          and int(b.name.split("/")[1]) == n_cable - 1)):
                return False
        return not ("cable" in kinds and "slider" in kinds)

    # --- placing the scene ------------------------------------------------------
    def _place(self, q: NDArray[np.float64], scene: Scene, gd: pin.GeometryData) -> None:
        self._place_movable(scene)
        pin.updateGeometryPlacements(self.model, self._data, self.geom_model, gd, q)

    def _place_movable(self, scene: Scene, only: set[int] | None = None) -> None:
        """Place the scene's movable bodies (``only``: those of these geometries)."""
        if scene.tool is not None:
            for gi, T in zip(self._tool_geoms, self._T_tool_shapes, strict=True):
                if only is None or gi in only:
                    self._put(gi, scene.tool, T)
        if scene.slider is not None and (only is None or self._slider_geom in only):
            self._put(self._slider_geom, scene.slider, None)
        for gi, (p0, p1) in zip(self._cable_geoms, scene.cable, strict=False):
            if only is None or gi in only:
                self._set_capsule(gi, p0, p1, self.cable_radius)
        # A Scene is frozen: the same object means the same placements (its arrays
        # must not be mutated after it is built); a scene placed in part is no scene.
        self._last_scene, self._last_bp = (scene if only is None else None), None

    def _put(self, gi: int, where: Placement, T_body_shape: Mat4 | None) -> None:
        """Place geometry gi (a shape of a movable body) in the geometry model.

        World-placed bodies hang from the universe joint; carried bodies from the
        carrying arm's last joint, so Pinocchio moves them with q. The model is
        only written when the placement changed.
        """
        if isinstance(where, Attached):
            key: object = (where.arm, where.T_tcp_body.tobytes())
        else:
            key = where.tobytes()
        if self._placed.get(gi) == key:
            return
        go = self.geom_model.geometryObjects[gi]
        joint, T = self._shape_frame(where, T_body_shape)
        go.parentJoint = joint
        go.placement = pin.SE3(T)
        self._placed[gi] = key

    def _shape_frame(self, where: Placement, T_body_shape: Mat4 | None) -> tuple[int, Mat4]:
        """The joint a movable body's shape placed at ``where`` hangs from, and its
        placement in that joint's frame."""
        if isinstance(where, Attached):
            joint, T_joint_tcp = self._tcp_joint[where.arm]
            T = T_joint_tcp @ where.T_tcp_body
        else:
            joint, T = 0, where
        return joint, T if T_body_shape is None else T @ T_body_shape

    def _set_capsule(self, gi: int, p0, p1, radius: float) -> None:
        """Place capsule gi on the axis p0 -> p1 (only written when it moved)."""
        key = (np.asarray(p0, float).tobytes(), np.asarray(p1, float).tobytes(), radius)
        if self._placed.get(gi) == key:
            return
        T, half = segment_pose(p0, p1)
        held = self._capsules.get(gi)
        if held is None:  # the wrappers (reading them costs more than the move)
            go = self.geom_model.geometryObjects[gi]
            cap = go.geometry
            held = self._capsules[gi] = [go, cap, cap.halfLength, cap.radius]
        go, cap, was_half, was_radius = held
        if was_half != half or was_radius != radius:
            cap.halfLength = half
            cap.radius = radius
            cap.computeLocalAABB()
            held[2], held[3] = half, radius
        go.placement = pin.SE3(T)
        self._placed[gi] = key

    # --- queries ------------------------------------------------------------------
    def in_collision(self, q: NDArray[np.float64], scene: Scene = Scene()) -> bool:
        """True if any checked pair collides.

        Broad phase (simple sweep-and-prune: 15 us here against 22 us for coal's
        dynamic AABB tree and 56 us for its interval tree, same answers over the
        tests' samples) and narrow phase run in one Pinocchio call
        that also does the forward kinematics; movable bodies are re-placed only when
        the scene moved them.
        """
        return bool(pin.computeCollisions(self.model, self._data, self._broad(scene), q, True))

    def near(self, q: NDArray[np.float64], scene: Scene, margin: float,
             arm: str | tuple[str, ...]) -> bool:
        """True if a checked pair collides, or a pair with a body that ``arm`` moves (its
        links and hand, the tool or slider it carries) is closer than ``margin`` [m]:
        the scene's pairs, those with coal's security margin set to ``margin`` (at
        least), in a pair mode of their own whose broad phase is inflated to match.
        About as fast as :meth:`in_collision`. ``arm`` may be several arms: one query
        that answers as the queries of each would together (a pair's margin is the
        larger of the two where a body of any of them is in it, and a pair under a
        margin collides under any larger one)."""
        self._broad(scene)  # places the scene's movable bodies
        base = self._mode(scene)
        arms = (arm,) if isinstance(arm, str) else tuple(arm)
        carried = tuple(isinstance(p, Attached) and p.arm in arms
                        for p in (scene.tool, scene.slider))
        kinds = {"tool"} if carried[0] else set()
        kinds |= {"slider"} if carried[1] else set()

        def pair_margins(ks, own):  # asked only when the mode's data is built
            which = (arms, frozenset(kinds))
            moved = self._moved_pairs.get(which)
            if moved is None:
                moved = self._moved_pairs[which] = np.array(
                    [any(self._arm_of[i] in arms or self._bodies[i].kind in kinds
                         for i in pair) for pair in self._pair_bodies], dtype=bool)
            return np.where(moved[ks], np.maximum(margin, own), own)

        key = ("near", margin, arms[0] if len(arms) == 1 else arms, carried)
        bp, _ = self._margin_broadphase(base, key, pair_margins)
        return bool(pin.computeCollisions(self.model, self._data, bp, q, True))

    def _margin_broadphase(self, base: tuple, key: tuple, pair_margins
                           ) -> tuple[pin.BroadPhaseManager_SSaPCollisionManager,
                                      pin.GeometryData]:
        """The broad phase (and its data) of pair mode ``base`` with its active pairs'
        coal security margins at ``pair_margins(their indices, their margins in base)``:
        a pair mode of its own, (*base, key), whose broad phase inflates the boxes to
        match."""
        mode = (*base, key)
        bp = self._broadphase.get(mode)
        if bp is not None:
            self._datas.move_to_end(mode)
        else:
            gd = self._mode_data()
            self._data_for(base)  # the base mode's data used last, as its queries do
            active, own = self._mode_arrays(base)
            self._set_pairs(gd, active, pair_margins(active, own))
            bp = pin.BroadPhaseManager_SSaPCollisionManager(self.model, self.geom_model, gd)
            self._keep(mode, gd)
            self._broadphase[mode] = bp
        return bp, self._datas[mode]

    def close_pairs(self, q: NDArray[np.float64], scene: Scene, within: float
                    ) -> list[tuple[str, Clearance]]:
        """Every checked pair of the scene closer than ``within`` [m] (in contact
        included: distance <= 0), as (class, its clearance); classes as
        :data:`CLEARANCE_CLASSES`.

        First the scene's pairs with coal's security margin at ``within``, in a pair
        mode of their own whose broad phase is inflated to match, stopping at the
        first close pair: as fast as :meth:`in_collision` when there is none. Else
        the pairs whose world bounding boxes come closer than ``within`` (a lower
        bound on their distance, all pairs at once) are measured exactly."""
        self._broad(scene)  # places the scene's movable bodies
        base = self._mode(scene)
        bp, gd = self._margin_broadphase(base, ("within", within),
                                         lambda ks, own: np.full(len(ks), within))
        out: list[tuple[str, Clearance]] = []
        if not pin.computeCollisions(self.model, self._data, bp, q, True):
            return out
        # gd is placed by that call
        pairs = self._active_pair_array(base)
        for k in pairs[self._box_gaps(gd, pairs) < within].tolist():
            d = float(pin.computeDistance(self.geom_model, gd, k).min_distance)
            if d < within:
                ba, bb = self._pair_bodies[k]
                out.append((self._class_of(ba, bb),
                            Clearance(d, self._bodies[ba].name, self._bodies[bb].name)))
        return out

    # --- per-pair queries (the validator's certified clearance) ---------------------
    def body_kinds(self) -> list[tuple[str, str]]:
        """(name, kind) of every collision body, by body index."""
        return [(b.name, b.kind) for b in self._bodies]

    def pair_table(self) -> tuple[NDArray[np.int64], NDArray[np.int64], list[str]]:
        """For every candidate pair (by pair index): its two bodies' indices and its
        class (:data:`CLEARANCE_CLASSES`)."""
        a = np.array([x for x, _ in self._pair_bodies], dtype=np.int64)
        b = np.array([y for _, y in self._pair_bodies], dtype=np.int64)
        return a, b, [self._class_of(x, y) for x, y in self._pair_bodies]

    def checked_pairs(self, scene: Scene) -> NDArray[np.int64]:
        """The pair indices the scene checks."""
        return self._active_pair_array(self._mode(scene))

    def pair_gaps(self, q: NDArray[np.float64], scene: Scene,
                  pairs: NDArray[np.int64] | None = None
                  ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """The scene's checked pairs (pair indices; ``pairs``: only those, which must be
        among them) and per pair a lower bound [m] on its distance at q: the gap between
        its two shapes' world bounding boxes (0 where they overlap)."""
        mode = self._mode(scene)
        gd = self._data_for(mode)
        self._place(q, scene, gd)
        if pairs is None:
            pairs = self._active_pair_array(mode)
        return pairs, self._box_gaps(gd, pairs)

    def _box_gaps(self, gd: pin.GeometryData, pairs: NDArray[np.int64]) -> NDArray[np.float64]:
        """Per pair (placed in ``gd``): the distance [m] between its two shapes' world
        bounding boxes (0 where they overlap), a lower bound on the pair's distance."""
        ia, ib = self._geom_a[pairs], self._geom_b[pairs]
        geoms = None
        if len(pairs) < len(self._pair_bodies) // 4:  # a few pairs: box only their shapes
            geoms, inverse = np.unique(np.concatenate([ia, ib]), return_inverse=True)
            ia, ib = inverse[:len(pairs)], inverse[len(pairs):]
        lo, hi = self._world_boxes(gd, geoms)
        gap = np.maximum(0.0, np.maximum(lo[ib] - hi[ia], lo[ia] - hi[ib]))
        return np.sqrt(np.einsum("ij,ij->i", gap, gap))

    def world_boxes_many(self, frames: NDArray[np.float64], scenes: list[Scene]
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The world bounding boxes of every geometry in K scenes at once, each with its
        joints' placements ``frames[k]`` (by joint id, as
        :meth:`tamp_tether.world.bounds.ChainBounds.frames` at its q): lower and upper
        corners (K, geometries, 3), as :meth:`pair_gaps` boxes them (a capsule of the
        cable: the box of its axis grown by its radius, no larger; a body not in a
        scene: an empty box). For :meth:`box_gaps`."""
        K, G = len(scenes), self.geom_model.ngeoms
        c_local, half = self._local_box_arrays()
        objs = self.geom_model.geometryObjects
        lo = np.full((K, G, 3), np.inf)
        hi = np.full((K, G, 3), -np.inf)

        def boxes(gs, W):
            lo[:, gs], hi[:, gs] = _turned_boxes(W[..., :3, :3], W[..., :3, 3], c_local[gs],
                                                 half[gs])

        if self._fixed_geoms is None:
            moving = {*self._tool_geoms, self._slider_geom, *self._cable_geoms,
                      self._probe_geom}
            fixed = np.array([g for g in range(G) if g not in moving], dtype=np.int64)
            self._fixed_geoms = (fixed, np.array([objs[int(g)].parentJoint for g in fixed]),
                                 np.array([objs[int(g)].placement.homogeneous for g in fixed]))
        fixed, parents, M = self._fixed_geoms
        boxes(fixed, frames[:, parents] @ M)
        ks = np.arange(K)
        movable = [(self._slider_geom, [(sc.slider, None) for sc in scenes])]
        movable += [(g, [(sc.tool, T) for sc in scenes])
                    for g, T in zip(self._tool_geoms, self._T_tool_shapes, strict=True)]
        for g, placed in movable:
            if any(w is None for w, _ in placed):
                continue  # (a scene without it has no pair with it)
            joints, M = self._shape_frames([w for w, _ in placed], placed[0][1])
            boxes(np.array([g]), (frames[ks, joints] @ M)[:, None])
        for k, g in enumerate(self._cable_geoms):
            if any(k >= len(sc.cable) for sc in scenes):
                continue
            ends = np.array([[np.asarray(e, float) for e in sc.cable[k]] for sc in scenes])
            lo[:, g] = ends.min(axis=1) - self.cable_radius
            hi[:, g] = ends.max(axis=1) + self.cable_radius
        return lo, hi

    def _shape_frames(self, wheres: list[Placement], T_body_shape: Mat4 | None
                      ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """:meth:`_shape_frame` of one shape of a movable body placed at each of
        ``wheres``: the joints (K,) and the placements in them (K, 4, 4)."""
        K = len(wheres)
        joints = np.zeros(K, dtype=np.int64)
        M = np.empty((K, 4, 4))
        by_arm: dict[str, list[int]] = {}
        world = []
        for k, w in enumerate(wheres):
            if isinstance(w, Attached):
                by_arm.setdefault(w.arm, []).append(k)
            else:
                world.append(k)
        if world:
            M[world] = np.array([wheres[k] for k in world])
        for arm, ks in by_arm.items():
            joints[ks], T_joint_tcp = self._tcp_joint[arm]
            M[ks] = T_joint_tcp @ np.array([wheres[k].T_tcp_body for k in ks])
        return joints, (M if T_body_shape is None else M @ T_body_shape)

    def box_gaps(self, lo: NDArray[np.float64], hi: NDArray[np.float64],
                 pairs: NDArray[np.int64]) -> NDArray[np.float64]:
        """Per pair of ``pairs``: the gap [m] between its two shapes' world boxes
        (``lo``, ``hi``: one scene's, from :meth:`world_boxes_many`; 0 where they
        overlap), a lower bound on the pair's distance."""
        ia, ib = self._geom_a[pairs], self._geom_b[pairs]
        gap = np.maximum(0.0, np.maximum(lo[ib] - hi[ia], lo[ia] - hi[ib]))
        return np.sqrt(np.einsum("ij,ij->i", gap, gap))

    def _local_box_arrays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per geometry: its local bounding box's centre and half extents."""
        if self._local_boxes is None:
            boxes = [o.geometry.aabb_local for o in self.geom_model.geometryObjects]
            lo = np.array([np.asarray(bx.min_) for bx in boxes])
            hi = np.array([np.asarray(bx.max_) for bx in boxes])
            self._local_boxes = ((lo + hi) / 2, (hi - lo) / 2)
        return self._local_boxes

    def pair_distances(self, q: NDArray[np.float64], scene: Scene,
                       pairs: NDArray[np.int64], placed: bool = False) -> NDArray[np.float64]:
        """The exact distances [m] of the pairs ``pairs`` (pair indices) at q (<= 0 in
        contact; ``placed``: the scene was placed at q by the call just before, e.g.
        :meth:`pair_gaps`)."""
        mode = self._mode(scene)
        gd = self._data_for(mode)
        if not placed:  # (the movable bodies of these pairs only)
            self._place_movable(scene, {*self._geom_a[pairs].tolist(),
                                        *self._geom_b[pairs].tolist()})
            pin.updateGeometryPlacements(self.model, self._data, self.geom_model, gd, q)
        return np.array([pin.computeDistance(self.geom_model, gd, int(k)).min_distance
                         for k in pairs], dtype=float)

    def _active_pair_array(self, mode: tuple) -> NDArray[np.int64]:
        arr = self._active_array.get(mode)
        if arr is None:
            arr = np.array(self._active_pairs(mode), dtype=np.int64)
            self._active_array[mode] = arr
        return arr

    def _world_boxes(self, gd: pin.GeometryData, geoms: NDArray[np.int64] | None = None
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per geometry (``geoms``: those only, in that order), placed in ``gd``: the
        lower and upper corners [m] of a world axis-aligned box holding it (its local
        bounding box turned; the cable's capsules, which change, read anew)."""
        objs = self.geom_model.geometryObjects
        c_local, half = self._local_box_arrays()
        half = half.copy()
        for gi in (*self._cable_geoms, self._probe_geom):
            cap = objs[gi].geometry
            half[gi] = (cap.radius, cap.radius, cap.halfLength + cap.radius)
        if geoms is None:
            M = list(gd.oMg)
        else:
            oMg = gd.oMg
            M = [oMg[int(g)] for g in geoms]
            c_local, half = c_local[geoms], half[geoms]
        return _turned_boxes(np.array([m.rotation for m in M]),
                             np.array([m.translation for m in M]), c_local, half)

    def _class_of(self, ia: int, ib: int) -> str:
        a, b = self._bodies[ia], self._bodies[ib]
        kinds = {a.kind, b.kind}
        if "cable" in kinds or "probe" in kinds:
            return "cable"
        if kinds & {"tool", "slider"}:
            return "tool_slider"
        if kinds == {"robot"}:
            return "robot_self" if a.robot == b.robot else "robot_robot"
        return "robot_environment"

    def _broad(self, scene: Scene) -> pin.BroadPhaseManager_SSaPCollisionManager:
        """The broad-phase manager of the scene's pair mode, movable bodies placed."""
        if scene is not self._last_scene or self._last_bp is None:
            mode = self._mode(scene)
            gd = self._data_for(mode)  # the most recently used now
            bp = self._broadphase.get(mode)
            if bp is None:
                bp = pin.BroadPhaseManager_SSaPCollisionManager(self.model, self.geom_model, gd)
                self._broadphase[mode] = bp
            self._place_movable(scene)
            self._last_bp = bp
        return self._last_bp

    def contacts(self, q: NDArray[np.float64], scene: Scene = Scene(),
                 arm: str | None = None) -> list[Contact]:
        """Every colliding pair, by body name, in pair order (empty when collision-free).
        ``arm``: the pairs with a body of that arm (its links and hand) when any of
        them collides, else every colliding pair (for naming what an arm that just
        moved hits: the scan is a fifth as long).

        The broad phase visits every pair whose bounding boxes overlap (so every
        colliding pair) and runs the narrow phase on it; pairs it did not visit keep
        their last result, so each pair it leaves marked is tested again alone
        (1.0 ms a call here, against 2.7 ms for the narrow phase over all pairs).
        """
        mode = self._mode(scene)
        gd = self._data_for(mode)
        if not pin.computeCollisions(self.model, self._data, self._broad(scene), q, False):
            return []
        if arm is not None:
            found = self._marked(gd, self._arm_pairs(mode, arm))
            if found:
                return found
        return self._marked(gd, self._active_pairs(mode))

    def _results(self, gd: pin.GeometryData) -> list:
        """``gd.collisionResults`` as a Python list of its elements (live views of the
        vector that every query refills, not copies): reading a flag from it costs a
        quarter of indexing the wrapped vector (0.20 against 0.78 ms over 1 016 pairs)."""
        hit = self._result_lists.get(id(gd))
        if hit is None or hit[0] is not gd:
            hit = (gd, list(gd.collisionResults))
            self._result_lists[id(gd)] = hit
        return hit[1]

    def _marked(self, gd: pin.GeometryData, pairs: list[int]) -> list[Contact]:
        """The pairs among ``pairs`` the last broad phase marked that collide."""
        seen: dict[tuple[str, str], None] = {}
        results = self._results(gd)
        for k in pairs:
            if results[k].isCollision() and pin.computeCollision(self.geom_model, gd, k):
                ia, ib = self._pair_bodies[k]
                seen[(self._bodies[ia].name, self._bodies[ib].name)] = None
        return [Contact(a, b) for a, b in seen]

    def _arm_pairs(self, mode: tuple, arm: str) -> list[int]:
        """Indices of a pair mode's active pairs with a body of ``arm``."""
        key = (mode, arm)
        out = self._active_arm.get(key)
        if out is None:
            out = [k for k in self._active_pairs(mode)
                   if arm in (self._arm_of[self._pair_bodies[k][0]],
                              self._arm_of[self._pair_bodies[k][1]])]
            self._active_arm[key] = out
        return out

    def _active_pairs(self, mode: tuple) -> list[int]:
        """Indices of the pairs checked in a pair mode."""
        active = self._active.get(mode)
        if active is None:
            active = [k for k, a in enumerate(self._data_for(mode).activeCollisionPairs) if a]
            self._active[mode] = active
        return active

    def clearance(self, q: NDArray[np.float64], scene: Scene = Scene()) -> Clearance:
        """Smallest distance between checked pairs (negative or 0 when in contact)."""
        mode = self._mode(scene)
        gd = self._data_for(mode)
        self._place(q, scene, gd)
        return self._min_distance(mode, gd)

    def segment_clearance(self, q: NDArray[np.float64], scene: Scene, p0, p1,
                          radius: float | None = None) -> Clearance:
        """Distance [m] from a capsule (axis p0 -> p1, given radius, default the cable's)
        to every body a cable segment is checked against in this scene."""
        mode = self._mode(scene, probe=True)
        gd = self._data_for(mode)
        self._set_capsule(self._probe_geom, p0, p1,
                          self.cable_radius if radius is None else radius)
        self._place(q, scene, gd)
        return self._min_distance(mode, gd)

    def segment_contacts(self, q: NDArray[np.float64], scene: Scene, p0, p1,
                         radius: float | None = None) -> list[str]:
        """Names of the bodies a capsule (axis p0 -> p1) collides with, checked as in
        :meth:`segment_clearance`."""
        mode = self._mode(scene, probe=True)
        gd = self._data_for(mode)
        self._set_capsule(self._probe_geom, p0, p1,
                          self.cable_radius if radius is None else radius)
        self._place(q, scene, gd)
        pin.computeCollisions(self.geom_model, gd, False)
        out: dict[str, None] = {}
        results = self._results(gd)
        for k in self._active_pairs(mode):
            if results[k].isCollision():
                ia, ib = self._pair_bodies[k]
                other = ib if self._bodies[ia].kind == "probe" else ia
                out[self._bodies[other].name] = None
        return list(out)

    def _min_distance(self, mode: tuple, gd: pin.GeometryData) -> Clearance:
        """The closest of the pair mode's active pairs (its data ``gd``, placed)."""
        k = pin.computeDistances(self.geom_model, gd)
        if not self._active_pairs(mode):
            return Clearance(float("inf"), "", "")
        ia, ib = self._pair_bodies[k]
        d = gd.distanceResults[k].min_distance
        return Clearance(float(d), self._bodies[ia].name, self._bodies[ib].name)

    # --- introspection ----------------------------------------------------------------
    @property
    def body_names(self) -> list[str]:
        return [b.name for b in self._bodies]

    def n_active_pairs(self, scene: Scene = Scene()) -> int:
        return int(sum(self._data_for(self._mode(scene)).activeCollisionPairs))


def _turned_boxes(R, t, c_local, half):
    """Lower and upper corners of the world axis-aligned boxes holding local boxes
    (centres ``c_local``, half extents ``half``) placed by rotations ``R`` and
    translations ``t`` (any leading dimensions, broadcast)."""
    centre = (R @ c_local[..., None])[..., 0] + t
    reach = (np.abs(R) @ half[..., None])[..., 0]
    return centre - reach, centre + reach
