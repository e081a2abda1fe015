import json
from dataclasses import replace

import coal
import numpy as np
import pytest

from conftest import WORKCELL, write_box_stl
from tamp_tether.geometry import rpy_matrix
from tamp_tether.scenario import load_scenario
from tamp_tether.task.grasp_cache import cached_grasps, grasp_key
from tamp_tether.task.grasps import GraspOptions, hand_solids, sample_grasps
from tamp_tether.task.placements import (
    handover_poses,
    handover_positions,
    stable_faces,
    table_placements,
)
from tamp_tether.world import build_world


def test_screwdriver_rests_on_its_four_long_faces(world, scenario):
    faces = stable_faces(world.tool, scenario.planner.regrasp)
    normals = sorted(tuple(np.round(f.normal, 6)) for f in faces)
    assert normals == sorted([(0, 0, -1), (0, 0, 1), (0, 1, 0), (0, -1, 0)])
    for f in faces:
        np.testing.assert_allclose(f.R_rest @ f.normal, [0, 0, -1], atol=1e-9)


def test_placements_touch_the_table_and_keep_the_com_over_the_face(world, scenario):
    for p in table_placements(world, scenario.planner.regrasp):
        T = p.T_world_tool
        pts = (T[:3, :3] @ world.tool.hull_points.T).T + T[:3, 3]
        assert pts[:, 2].min() == pytest.approx(world.table.top, abs=1e-9)
        com = T[:3, :3] @ world.tool.com + T[:3, 3]
        low = pts[pts[:, 2] < world.table.top + 1e-6]
        assert low[:, 0].min() < com[0] < low[:, 0].max()
        assert low[:, 1].min() < com[1] < low[:, 1].max()


def test_standing_on_an_end_is_rejected_by_the_tip_angle(world, scenario):
    from dataclasses import replace

    loose = replace(scenario.planner.regrasp, min_tip_angle=0.0)
    assert len(stable_faces(world.tool, loose)) == 5  # + the cable end (the bit end is not flat)
    assert len(stable_faces(world.tool, scenario.planner.regrasp)) == 4


def test_handover_poses_are_in_the_air_with_the_exit_leaning_to_the_assistant(world):
    spec = world.scenario.planner.regrasp
    poses = handover_poses(world, spec)
    assert len(poses) == len(handover_positions(world, spec)) * len(spec.handover_exit_leans) * \
        len(spec.handover_spins)
    assert all(p.kind == "air" and p.T_world_tool[2, 3] > 1.0 for p in poses)
    toward = world.toward_assistant()
    q = world.home
    leans = set()
    for p in poses:
        z = world.attach_frame(q, p.T_world_tool)[:3, 2]
        # the exit turns from the vertical towards the assistant only, never sideways
        assert abs(z @ np.cross((0.0, 0.0, 1.0), toward)) < 1e-9 and z @ toward > -1e-9
        leans.add(round(float(np.degrees(np.arccos(np.clip(z[2], -1, 1)))), 6))
    assert leans == {round(float(np.degrees(a)), 6) for a in spec.handover_exit_leans}


def test_given_handover_orientations_replace_the_leans(world):
    spec = replace(world.scenario.planner.regrasp, handover_orientations=((0.0, 0.0, 0.5),))
    poses = handover_poses(world, spec)
    assert len(poses) == len(handover_positions(world, spec))
    assert np.allclose(poses[0].T_world_tool[:3, :3], rpy_matrix((0.0, 0.0, 0.5)))


def test_grasps_are_antipodal_and_collision_free(world):
    grasps = sample_grasps(world, "master.rarm")
    assert len(grasps) >= 50
    hand = hand_solids(world, "master.rarm")
    body = world.tool.solids[0]
    req = coal.CollisionRequest()
    for g in grasps:
        assert g.width <= 0.085 - 0.01 + 1e-9
        y = g.T_tool_tcp[:3, 1]  # jaw axis along a box axis of the body
        assert np.isclose(np.max(np.abs(y)), 1.0)
        for geom, T_tcp_g in hand:
            T = g.T_tool_tcp @ T_tcp_g
            for s in world.tool.solids:
                res = coal.CollisionResult()
                assert not coal.collide(geom, coal.Transform3s(T[:3, :3], T[:3, 3]), s.geometry,
                                        coal.Transform3s(s.T_parent_shape[:3, :3],
                                                         s.T_parent_shape[:3, 3]), req, res)
    assert all(g.shape == body.name for g in grasps)  # the bit is marked not graspable


def test_suction_grasps_push_against_flat_faces(tmp_path):
    p = tmp_path / "suction.yaml"
    p.write_text(f"extends: {WORKCELL}\nrobots:\n  master: {{end_effector: suction}}\n")
    w = build_world(load_scenario(p))
    grasps = sample_grasps(w, "master.rarm", GraspOptions(approach_steps=4, positions=2))
    assert grasps and all(g.width == 0.0 for g in grasps)
    for g in grasps:
        z = g.T_tool_tcp[:3, 2]
        assert np.isclose(np.max(np.abs(z)), 1.0)  # along a face normal of the box


def test_grasp_cache_round_trip_and_key(world, tmp_path, monkeypatch):
    monkeypatch.setenv("TAMP_TETHER_CACHE", str(tmp_path))
    first = cached_grasps(world, "master.rarm")
    files = list((tmp_path / "grasps").glob("*.json"))
    assert len(files) == 1
    data = json.loads(files[0].read_text())
    assert data["format"] == "tamp-tether-grasps/1" and len(data["grasps"]) == len(first)
    again = cached_grasps(world, "master.rarm")
    assert all(np.allclose(a.T_tool_tcp, b.T_tool_tcp) for a, b in zip(first, again, strict=True))
    assert grasp_key(world, "master.rarm", GraspOptions()) != grasp_key(
        world, "master.rarm", GraspOptions(positions=3))


def test_corrupt_cache_entry_is_recomputed(world, tmp_path, monkeypatch):
    monkeypatch.setenv("TAMP_TETHER_CACHE", str(tmp_path))
    key = grasp_key(world, "master.rarm", GraspOptions())
    (tmp_path / "grasps").mkdir()
    (tmp_path / "grasps" / f"{key}.json").write_text("{not json")
    assert len(cached_grasps(world, "master.rarm")) == len(sample_grasps(world, "master.rarm"))


def test_mesh_tool_gets_antipodal_grasps_like_the_same_box(tmp_path):
    h = (0.09, 0.025, 0.02)
    write_box_stl(tmp_path / "box.stl", h)
    p = tmp_path / "mesh.yaml"
    p.write_text(f"extends: {WORKCELL}\ntool:\n  shapes:\n"
                 "    - {name: body, shape: mesh, file: box.stl}\n")
    w = build_world(load_scenario(p))
    grasps = sample_grasps(w, "master.rarm")
    assert len(grasps) > 20
    widths = sorted({round(g.width, 4) for g in grasps})
    assert widths == [0.04, 0.05]  # across z and across y; x (0.18 m) exceeds the jaw
    for g in grasps:  # the jaw axis is normal to the faces it squeezes
        y = g.T_tool_tcp[:3, 1]
        assert np.isclose(np.max(np.abs(y)), 1.0, atol=1e-6)


def test_grasp_cache_key_follows_the_mesh_contents_and_the_jaw(tmp_path):
    """The same mesh file name with other contents, or a gripper that opens less, are
    other grasps: their keys differ (the cache must not hand back stale grasps)."""
    keys = []
    for k, half in enumerate(((0.09, 0.025, 0.02), (0.09, 0.03, 0.02))):
        d = tmp_path / f"v{k}"
        d.mkdir()
        write_box_stl(d / "box.stl", half)
        (d / "mesh.yaml").write_text(f"extends: {WORKCELL}\ntool:\n  shapes:\n"
                                     "    - {name: body, shape: mesh, file: box.stl}\n")
        w = build_world(load_scenario(d / "mesh.yaml"))
        keys.append(grasp_key(w, "master.rarm", GraspOptions()))
    assert keys[0] != keys[1]
    robot = w.kin.arms["master.rarm"].robot
    model = w.models[robot]
    narrow = {**model.ee_params, "jaw_max": model.ee_params["jaw_max"] / 2}
    w.models[robot] = replace(model, ee_params=narrow)
    assert grasp_key(w, "master.rarm", GraspOptions()) != keys[1]
    assert len(sample_grasps(w, "master.rarm")) != len(
        sample_grasps(build_world(load_scenario(tmp_path / "v1" / "mesh.yaml")), "master.rarm"))
