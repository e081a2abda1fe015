"""A plan as a ROS 2 bag (MCAP storage), written with the pure-Python ``rosbags``
library: no ROS installation needed to write it; Foxglove opens it and
``ros2 bag play`` plays it.

Topics (standard ROS 2 Humble messages; times from the bag's start, t = 0 at the
plan's start; the world frame is ``world``; joint and link names of a robot are
prefixed with its role, ``master/LARM_JOINT0``, as in the plan file):

- ``/robot_description`` (``std_msgs/msg/String``, once): one URDF with both robots,
  their links and joints prefixed, fixed to ``world`` at their base poses;
- ``/tf_static`` (``tf2_msgs/msg/TFMessage``, once): ``world`` -> each robot's root link;
- ``/master/joint_trajectory``, ``/assistant/joint_trajectory``
  (``trajectory_msgs/msg/JointTrajectory``, once each): the plan's trajectories,
  with the robot's own joint names (what its controller takes);
- ``/joint_states`` (``sensor_msgs/msg/JointState``, 50 Hz, and the plan's last
  state): both robots;
- ``/tf`` (``tf2_msgs/msg/TFMessage``): ``world`` -> ``tool`` at every master sample;
- ``/tamp_tether/markers`` (``visualization_msgs/msg/MarkerArray``, every master
  sample): the tool's shapes, the slider, and the cable polyline coloured by the
  assistant's cable clearance there (:data:`CLEARANCE_COLOURS`).

A path ending in ``.mcap`` gets the bag as that one MCAP file (what Foxglove opens;
``ros2 bag play -s mcap FILE``); any other path gets a rosbag2 folder
(``metadata.yaml`` and the MCAP file; ``ros2 bag play FOLDER`` on every ROS 2
release). Either is written in a temporary folder next to it and renamed into place.
"""

from __future__ import annotations

import copy
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from tamp_tether.errors import ScenarioError
from tamp_tether.scenario.schema import Scenario
from tamp_tether.world.world import World, build_world

#: Rate of ``/joint_states`` [Hz].
JOINT_STATE_RATE = 50.0
#: Colour (r, g, b) of the cable by clearance [m]: below the first bound, between the
#: bounds, above the second; unknown (the master alone) is grey.
CLEARANCE_COLOURS = ((0.005, (1.0, 0.1, 0.1)), (0.015, (1.0, 0.6, 0.0)), (math.inf,
                                                                          (0.1, 0.8, 0.2)))
UNKNOWN_COLOUR = (0.6, 0.6, 0.6)
#: The topics and their message types, in the order they are added to the bag.
TOPICS = {
    "/robot_description": "std_msgs/msg/String",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/master/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/assistant/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tamp_tether/markers": "visualization_msgs/msg/MarkerArray",
}


def _ns(t: float) -> int:
    return round(t * 1e9)


def combined_urdf(scenario: Scenario, world: World) -> str:
    """Both robots in one URDF: every link and joint name prefixed ``<role>/``, each
    robot's root link fixed to a ``world`` link at its base pose; the top-level
    materials kept once by name (other top-level elements, e.g. transmissions, are
    left out)."""
    robot = ET.Element("robot", {"name": scenario.name})
    ET.SubElement(robot, "link", {"name": "world"})
    materials: set[str] = set()  # named once, at the top level (the links refer to them)
    for role, model in world.models.items():
        src = copy.deepcopy(model.urdf)
        names = {el.get("name") for el in src if el.tag in ("link", "joint")}
        for el in src:
            if el.tag == "material" and el.get("name") not in materials:
                materials.add(el.get("name") or "")
                robot.append(el)

        def pre(name: str | None, role: str = role, names: set = names) -> str | None:
            return f"{role}/{name}" if name in names else name

        for el in src:
            if el.tag not in ("link", "joint"):
                continue
            el.set("name", pre(el.get("name")) or "")
            for ref in ("parent", "child"):
                for sub in el.iter(ref):
                    sub.set("link", pre(sub.get("link")) or "")
            for sub in el.iter("mimic"):
                sub.set("joint", pre(sub.get("joint")) or "")
            robot.append(el)
        T = getattr(scenario.robots, role).base.matrix()
        fixed = ET.SubElement(robot, "joint", {"name": f"{role}/base_joint", "type": "fixed"})
        ET.SubElement(fixed, "parent", {"link": "world"})
        ET.SubElement(fixed, "child", {"link": f"{role}/{model.root_link}"})
        ET.SubElement(fixed, "origin", {"xyz": " ".join(f"{v:.9g}" for v in T[:3, 3]),
                                        "rpy": " ".join(f"{v:.9g}"
                                                        for v in pin.rpy.matrixToRpy(T[:3, :3]))})
    return ET.tostring(robot, encoding="unicode")


def cable_colour(clearance: float | None) -> tuple[float, float, float]:
    """The cable's colour at a sample with this clearance [m] (None: unknown)."""
    if clearance is None:
        return UNKNOWN_COLOUR
    return next(c for bound, c in CLEARANCE_COLOURS if clearance < bound)


class _Messages:
    """Builders of the ROS messages, on one typestore."""

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.t = self.ts.types

    def ser(self, msg: Any, topic: str) -> bytes:
        return bytes(self.ts.serialize_cdr(msg, TOPICS[topic]))

    def time(self, t: float):
        ns = _ns(t)
        return self.t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def duration(self, t: float):
        ns = _ns(t)
        return self.t["builtin_interfaces/msg/Duration"](sec=ns // 10**9, nanosec=ns % 10**9)

    def header(self, t: float, frame: str):
        return self.t["std_msgs/msg/Header"](stamp=self.time(t), frame_id=frame)

    def pose(self, T: np.ndarray):
        x, y, z, w = pin.Quaternion(T[:3, :3]).coeffs()
        p = T[:3, 3]
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]),
                                                       z=float(p[2])),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))

    def transform(self, t: float, parent: str, child: str, T: np.ndarray):
        x, y, z, w = pin.Quaternion(T[:3, :3]).coeffs()
        p = T[:3, 3]
        tf = self.t["geometry_msgs/msg/Transform"](
            translation=self.t["geometry_msgs/msg/Vector3"](x=float(p[0]), y=float(p[1]),
                                                            z=float(p[2])),
            rotation=self.t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))
        return self.t["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child, transform=tf)

    def tf(self, transforms: list):
        return self.t["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def trajectory(self, tr: dict[str, Any]):
        point = self.t["trajectory_msgs/msg/JointTrajectoryPoint"]
        empty = np.zeros(0, float)
        return self.t["trajectory_msgs/msg/JointTrajectory"](
            header=self.header(0.0, ""), joint_names=list(tr["joint_names"]),
            points=[point(positions=np.asarray(p["positions"], float),
                          velocities=np.asarray(p["velocities"], float),
                          accelerations=np.asarray(p["accelerations"], float), effort=empty,
                          time_from_start=self.duration(p["time_from_start"]))
                    for p in tr["points"]])

    def joint_state(self, t: float, names: list[str], q: np.ndarray, qd: np.ndarray):
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(t, ""), name=names, position=np.asarray(q, float),
            velocity=np.asarray(qd, float), effort=np.zeros(0, float))

    def marker(self, t: float, ns: str, mid: int, kind: int, T: np.ndarray,
               scale: Sequence[float], rgb: Sequence[float], points=(), colours=(),
               mesh: str = ""):
        M = self.t["visualization_msgs/msg/Marker"]
        col = self.t["std_msgs/msg/ColorRGBA"]
        pt = self.t["geometry_msgs/msg/Point"]
        return M(header=self.header(t, "world"), ns=ns, id=mid, type=kind, action=M.ADD,
                 pose=self.pose(T),
                 scale=self.t["geometry_msgs/msg/Vector3"](x=float(scale[0]),
                                                           y=float(scale[1]),
                                                           z=float(scale[2])),
                 color=col(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=1.0),
                 lifetime=self.duration(0.0), frame_locked=False,
                 points=[pt(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points],
                 colors=[col(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=1.0)
                         for c in colours],
                 texture_resource="", texture=self.t["sensor_msgs/msg/CompressedImage"](
                     header=self.header(0.0, ""), format="", data=np.zeros(0, np.uint8)),
                 uv_coordinates=[], text="", mesh_resource=mesh,
                 mesh_file=self.t["visualization_msgs/msg/MeshFile"](
                     filename="", data=np.zeros(0, np.uint8)),
                 mesh_use_embedded_materials=False)


def _tool_markers(m: _Messages, scenario: Scenario, t: float, T_tool: np.ndarray) -> list:
    M = m.t["visualization_msgs/msg/Marker"]
    out = []
    for i, s in enumerate(scenario.tool.shapes):
        T = T_tool @ s.pose.matrix()
        if s.shape == "box":
            out.append(m.marker(t, "tool", i, M.CUBE, T, s.size, (0.2, 0.4, 0.9)))
        elif s.shape in ("cylinder", "capsule"):
            d = 2 * s.radius
            out.append(m.marker(t, "tool", i, M.CYLINDER, T, (d, d, s.length), (0.7, 0.7, 0.7)))
        elif s.shape == "sphere":
            d = 2 * s.radius
            out.append(m.marker(t, "tool", i, M.SPHERE, T, (d, d, d), (0.7, 0.7, 0.7)))
        else:  # a mesh file
            out.append(m.marker(t, "tool", i, M.MESH_RESOURCE, T, (s.scale,) * 3,
                                (0.2, 0.4, 0.9), mesh=Path(s.file or "").resolve().as_uri()))
    return out


#: What a bag's path must be (:func:`bag_path_ok`).
BAG_PATH = "a .mcap file, or a folder that is new or holds an earlier bag (metadata.yaml)"


def bag_path_ok(out: Path) -> bool:
    """``out`` may be written as a bag: a ``.mcap`` file, or a folder that does not exist
    yet or holds an earlier bag (which is replaced)."""
    return out.suffix == ".mcap" or not out.exists() or (out / "metadata.yaml").is_file()


def write_bag(scenario: Scenario, plan: dict[str, Any], path: str | Path,
              world: World | None = None) -> Path:
    """Write the plan (a plan file's checked content with trajectories) as a ROS 2 bag
    at ``path`` (one MCAP file, or a rosbag2 folder when ``path`` does not end in
    ``.mcap``); returns the path.

    Raises:
        ScenarioError: the plan has no timed trajectories.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    if not plan.get("trajectories"):
        raise ScenarioError("plan", "trajectories", "timed trajectories", "none")
    out = Path(path)
    if not bag_path_ok(out):
        raise ScenarioError(str(out), "--bag", BAG_PATH, "another file or folder")
    world = world or build_world(scenario)
    m = _Messages()
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        bag = tmp / "bag"
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {topic: w.add_connection(topic, kind, typestore=m.ts)
                     for topic, kind in TOPICS.items()}

            def put(topic: str, t: float, msg: Any) -> None:
                w.write(conns[topic], _ns(t), m.ser(msg, topic))

            _write_all(put, m, scenario, world, plan)
        if out.suffix == ".mcap":
            mcaps = sorted(bag.glob("*.mcap"))
            assert len(mcaps) == 1, mcaps
            mcaps[0].replace(out)
        else:  # a rosbag2 folder: the earlier one moved aside first, then the new one in
            if out.exists():
                out.replace(tmp / "earlier")
            bag.replace(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def _write_all(put, m: _Messages, scenario: Scenario, world: World, plan: dict) -> None:
    String = m.t["std_msgs/msg/String"]
    put("/robot_description", 0.0, String(data=combined_urdf(scenario, world)))
    put("/tf_static", 0.0, m.tf([
        m.transform(0.0, "world", f"{role}/{model.root_link}",
                    getattr(scenario.robots, role).base.matrix())
        for role, model in world.models.items()]))
    for robot, tr in plan["trajectories"].items():
        topic = f"/{robot}/joint_trajectory"
        if topic in TOPICS:
            put(topic, 0.0, m.trajectory(tr))
    # /joint_states: both robots on the plan's clock, resampled at JOINT_STATE_RATE
    names, qs, qds = [], [], []
    times = None
    for robot, tr in plan["trajectories"].items():
        t = np.array([p["time_from_start"] for p in tr["points"]])
        times = t if times is None else times
        names += [f"{robot}/{n}" for n in tr["joint_names"]]
        qs.append(np.array([p["positions"] for p in tr["points"]]))
        qds.append(np.array([p["velocities"] for p in tr["points"]]))
    assert times is not None
    q, qd = np.hstack(qs), np.hstack(qds)
    grid = np.arange(0.0, float(times[-1]) + 1e-9, 1.0 / JOINT_STATE_RATE)
    if float(times[-1]) - grid[-1] > 1e-6:  # the plan's last state too
        grid = np.append(grid, float(times[-1]))
    q_grid = np.column_stack([np.interp(grid, times, q[:, j]) for j in range(q.shape[1])])
    qd_grid = np.column_stack([np.interp(grid, times, qd[:, j]) for j in range(qd.shape[1])])
    for t, qt, qdt in zip(grid, q_grid, qd_grid, strict=True):
        put("/joint_states", float(t), m.joint_state(float(t), names, qt, qdt))
    # per master sample: the tool's frame and the markers
    M = m.t["visualization_msgs/msg/Marker"]
    assistant = plan.get("assistant") or {}
    clearance = {s["master_sample"]: s["clearance"] for s in assistant.get("samples", [])
                 if not s["transition"]}
    slider_at = {s["master_sample"]: s["slider"] for s in assistant.get("samples", [])
                 if not s["transition"]}
    size = scenario.cable.slider.size
    b = scenario.cable.slider.offset
    radius = scenario.cable.radius
    last = -1.0
    for s in plan["samples"]:
        t = float(s["time"])
        if t <= last:  # samples at one instant (the master waits): the last one shows
            t = last + 1e-6
        last = t
        T_tool = np.asarray(s["T_world_tool"], float)
        put("/tf", t, m.tf([m.transform(t, "world", "tool", T_tool)]))
        markers = _tool_markers(m, scenario, t, T_tool)
        c = clearance.get(s["index"])
        rgb = cable_colour(c)
        pts = np.asarray(s["cable"], float)
        markers.append(m.marker(t, "cable", 0, M.LINE_STRIP, np.eye(4), (2 * radius, 0, 0),
                                rgb, points=pts, colours=[rgb] * len(pts)))
        slider = s.get("slider", slider_at.get(s["index"]))  # (older plans: no "slider")
        if slider is not None:
            T = np.eye(4)
            T[:3, 3] = np.asarray(slider, float) + np.array([0.0, 0.0, b / 2])
            markers.append(m.marker(t, "slider", 0, M.CUBE, T, size, (0.9, 0.8, 0.1)))
        put("/tamp_tether/markers", t, m.t["visualization_msgs/msg/MarkerArray"](
            markers=markers))
