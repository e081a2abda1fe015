"""`tamp-tether export PLAN --bag out.mcap`: the plan as a ROS 2 bag, read back with
rosbags' own reader and by Foxglove's (mcap), and checked against the plan."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from tamp_tether.cli import main
from tamp_tether.export.planfile import plan_to_dict
from tamp_tether.export.rosbag import JOINT_STATE_RATE, TOPICS, cable_colour
from tamp_tether.timing.schedule import time_plan

TYPES = get_typestore(Stores.ROS2_HUMBLE)


@pytest.fixture(scope="module")
def bag(solutions, tmp_path_factory):
    """Task iii's four-arm plan file and its bag: (plan, {topic: [(t_ns, msg)]}, path)."""
    sol = solutions["iii"]
    root = tmp_path_factory.mktemp("bag")
    plan = json.loads(json.dumps(plan_to_dict(sol, time_plan(sol))))
    plan["status"] = "success"
    plan["run"] = {"wall_time": 0.0}
    (root / "iii.plan.json").write_text(json.dumps(plan))
    out = root / "iii.mcap"
    assert main(["export", str(root / "iii.plan.json"), "--bag", str(out)]) == 0
    msgs: dict[str, list] = {}
    with Reader(out) as r:
        kinds = {c.topic: c.msgtype for c in r.connections}
        for c, t, raw in r.messages():
            msgs.setdefault(c.topic, []).append((t, TYPES.deserialize_cdr(raw, c.msgtype)))
    assert kinds == TOPICS
    return plan, msgs, out


pytestmark = pytest.mark.tasks("iii")


def test_topics_counts_and_stamps_follow_the_plan(bag):
    plan, msgs, _ = bag
    duration = plan["metrics"]["execution_duration"]
    end = plan["trajectories"]["master"]["points"][-1]["time_from_start"]
    grid = [k / JOINT_STATE_RATE for k in range(int(np.floor(end * JOINT_STATE_RATE + 1e-9)) + 1)]
    if end - grid[-1] > 1e-6:
        grid.append(end)  # and the plan's last state
    n_states = len(grid)
    assert {t: len(m) for t, m in msgs.items()} == {
        "/robot_description": 1, "/tf_static": 1, "/master/joint_trajectory": 1,
        "/assistant/joint_trajectory": 1, "/joint_states": n_states,
        "/tf": len(plan["samples"]), "/tamp_tether/markers": len(plan["samples"])}
    for topic, ms in msgs.items():
        stamps = [t for t, _ in ms]
        assert stamps == sorted(stamps), topic
        assert stamps[0] >= 0 and stamps[-1] <= (duration + 1e-3) * 1e9, topic
    states = msgs["/joint_states"]
    assert [t for t, _ in states] == [round(t * 1e9) for t in grid]
    for t, m in states:  # the header says the time the bag records it at
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t


def test_trajectories_and_joint_states_are_the_plans(bag):
    plan, msgs, _ = bag
    for robot in ("master", "assistant"):
        (_, traj), = msgs[f"/{robot}/joint_trajectory"]
        tr = plan["trajectories"][robot]
        assert list(traj.joint_names) == tr["joint_names"]
        assert len(traj.points) == len(tr["points"])
        for got, want in zip(traj.points[::97], tr["points"][::97], strict=True):
            t = got.time_from_start.sec + got.time_from_start.nanosec * 1e-9
            assert t == pytest.approx(want["time_from_start"], abs=1e-9)
            assert np.allclose(got.positions, want["positions"])
            assert np.allclose(got.velocities, want["velocities"])
    tr = plan["trajectories"]["assistant"]
    times = np.array([p["time_from_start"] for p in tr["points"]])
    col = tr["joint_names"].index("LARM_JOINT1")
    q = np.array([p["positions"][col] for p in tr["points"]])
    for t, m in msgs["/joint_states"][::25]:
        names = list(m.name)
        assert len(names) == len(set(names)) == sum(len(r["joint_names"])
                                                    for r in plan["trajectories"].values())
        assert m.position[names.index("assistant/LARM_JOINT1")] == pytest.approx(
            np.interp(t * 1e-9, times, q), abs=1e-9)


def test_robot_description_places_the_links_where_the_world_model_does(bag, world):
    plan, msgs, _ = bag
    (_, desc), = msgs["/robot_description"]
    model = pin.buildModelFromXML(desc.data)
    data = model.createData()
    q_plan = np.asarray(plan["q_start"], float)
    rng = np.random.default_rng(3)
    q_plan = q_plan + rng.uniform(-0.3, 0.3, q_plan.shape)
    q = pin.neutral(model)
    for i, name in enumerate(plan["joint_names"]):
        q[model.joints[model.getJointId(name)].idx_q] = q_plan[i]
    pin.framesForwardKinematics(model, data, q)
    for arm in ("master.rarm", "assistant.larm"):
        joint = world.kin.arms[arm].joints[-1]  # "<robot>/<joint>"
        child = next(f for f in model.frames if f.parentJoint == model.getJointId(joint)
                     and f.type == pin.FrameType.BODY)
        T_bag = data.oMf[model.getFrameId(child.name)].homogeneous
        T_world = world.kin.frame_pose(q_plan, joint)
        assert np.allclose(T_bag, T_world, atol=1e-6), arm
    (_, static), = msgs["/tf_static"]
    assert {tf.child_frame_id for tf in static.transforms} == {
        f"{role}/{m.root_link}" for role, m in world.models.items()}


def test_tool_frame_markers_and_cable_colour_follow_the_samples(bag):
    plan, msgs, _ = bag
    clearance = {s["master_sample"]: s["clearance"] for s in plan["assistant"]["samples"]
                 if not s["transition"]}
    for k in range(0, len(plan["samples"]), 53):
        s = plan["samples"][k]
        _, tf = msgs["/tf"][k]
        (tr,) = tf.transforms
        assert (tr.header.frame_id, tr.child_frame_id) == ("world", "tool")
        p = tr.transform.translation
        assert np.allclose([p.x, p.y, p.z], np.asarray(s["T_world_tool"])[:3, 3])
        q = tr.transform.rotation
        R = pin.Quaternion(q.w, q.x, q.y, q.z).toRotationMatrix()
        assert np.allclose(R, np.asarray(s["T_world_tool"])[:3, :3], atol=1e-6)  # 6 decimals
        _, arr = msgs["/tamp_tether/markers"][k]
        cable = next(m for m in arr.markers if m.ns == "cable")
        assert np.allclose([[v.x, v.y, v.z] for v in cable.points], s["cable"])
        c = cable.color
        assert (c.r, c.g, c.b) == pytest.approx(cable_colour(clearance.get(s["index"])))
        assert {m.ns for m in arr.markers} >= {"tool", "cable", "slider"}


def test_a_bag_needs_a_writable_place_and_leaves_nothing_behind(bag, tmp_path, capsys):
    plan_file = Path(bag[2]).with_suffix(".plan.json")
    capsys.readouterr()
    assert main(["export", str(plan_file), "--bag", str(tmp_path / "no" / "x.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--bag" in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_folder_gets_a_rosbag2_folder_with_the_same_messages(bag, tmp_path):
    _plan, msgs, path = bag
    plan_file = Path(path).with_suffix(".plan.json")
    folder = tmp_path / "iii_bag"
    for _ in range(2):  # a second export replaces the first
        assert main(["export", str(plan_file), "--bag", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["bag.mcap", "metadata.yaml"]
    with Reader(folder) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts == {t: len(m) for t, m in msgs.items()}
    assert [p.name for p in tmp_path.iterdir()] == ["iii_bag"]  # no temporary folder
    other = tmp_path / "notes"
    other.mkdir()
    assert main(["export", str(plan_file), "--bag", str(other)]) == 2  # not a bag: kept
    assert other.is_dir() and not list(other.iterdir())


def test_the_robot_description_keeps_top_level_materials_once(scenario):
    import xml.etree.ElementTree as ET

    from tamp_tether.export.rosbag import combined_urdf
    from tamp_tether.world import build_world

    world = build_world(scenario)  # its own: the URDF trees get a material here
    for model in world.models.values():
        mat = ET.Element("material", {"name": "grey"})
        ET.SubElement(mat, "color", {"rgba": "0.5 0.5 0.5 1"})
        model.urdf.insert(0, mat)
    text = combined_urdf(scenario, world)
    assert text.count('<material name="grey"') == 1
    model = pin.buildModelFromXML(text)
    assert model.nq == len(world.kin.joint_names)


def test_an_independent_mcap_reader_decodes_every_message_from_the_files_own_schemas(bag):
    """Foxglove's own MCAP library (not rosbags, which wrote the file) reads the bag:
    an indexed file with a summary, every channel a ROS 2 message type whose schema
    (ros2msg text) is in the file, and every message decodes from that schema alone
    (as Foxglove decodes it, with no ROS installation) to what rosbags reads."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, msgs, out = bag
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == sum(len(m) for m in msgs.values())
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TOPICS)
        for topic, ch in channels.items():
            schema = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr" and schema.encoding == "ros2msg"
            assert schema.name == TOPICS[topic] and schema.data, topic
        decoded: dict[str, list] = {}
        for _, channel, message, ros in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((message.log_time, ros))
    assert {t: len(m) for t, m in decoded.items()} == {t: len(m) for t, m in msgs.items()}
    for topic in ("/master/joint_trajectory", "/assistant/joint_trajectory"):
        (_, a), = decoded[topic]
        (_, b), = msgs[topic]
        assert list(a.joint_names) == list(b.joint_names)
        assert len(a.points) == len(b.points)
        np.testing.assert_allclose(a.points[-1].positions, b.points[-1].positions)
    for (ta, a), (tb, b) in zip(decoded["/joint_states"], msgs["/joint_states"], strict=True):
        assert ta == tb and list(a.name) == list(b.name)
        np.testing.assert_allclose(a.position, b.position)
    (_, desc), = decoded["/robot_description"]
    assert desc.data == msgs["/robot_description"][0][1].data
