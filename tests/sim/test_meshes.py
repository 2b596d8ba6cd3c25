"""Decimated arm meshes: far fewer triangles, camera points within 3 mm of the full surface, the
objects' points unchanged, the collision geometry untouched."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from hitl_study.errors import UserInputError
from hitl_study.sim import assets, meshes
from hitl_study.sim.camera import CameraConfig, PointCloud
from hitl_study.sim.scene import TaskScene

pytest.importorskip("rtree")  # trimesh's point-to-mesh query
import trimesh  # noqa: E402

TOLERANCE_M = 0.003
CAMERA = CameraConfig(width=320, height=240)  # denser than the study's 160 x 120: more arm points
OTHER_POSE_DEG = (30.0, 40.0, -150.0, -100.0, 30.0, 60.0, 0.0)  # other sides of the arm
CASES = [("unstack", None), ("screwdriver", None), ("shape_match", None), ("screwdriver", OTHER_POSE_DEG)]


def _scenes(task: str, pose) -> tuple[TaskScene, TaskScene]:
    """The same layout drawn with the full and with the decimated arm, both in ``pose`` (deg) if given."""
    pair = tuple(TaskScene(task, seed=0, camera=CAMERA, arm_meshes=kind) for kind in ("full", "decimated"))
    if pose is not None:
        for scene in pair:
            scene.world.robot.reset_home(pose)
    return pair


def _surface_points(scene: TaskScene) -> PointCloud:
    """The camera's points where TinyRenderer sampled them: pixel (u, v) at (u, v + 1) from the top left.

    ``Camera.point_cloud`` back-projects pixel centres (u + 0.5, v + 0.5), half a pixel off
    TinyRenderer's sampling positions: that puts its points up to 2.6 mm off even the full mesh's
    surface at this camera (measured), which would hide the meshes' own deviation. Back-projected
    here from where the renderer sampled, the full mesh's points lie within 0.15 mm of it.
    """
    camera = scene.camera
    c, frame = camera.config, scene.frame()
    fx, fy = c.focal
    valid = np.isfinite(frame.depth)
    v, u = np.nonzero(valid)
    z = frame.depth[valid]
    xyz = np.column_stack([(u - c.width / 2) * z / fx, (v + 1 - c.height / 2) * z / fy, z])
    return PointCloud(xyz @ camera.rotation.T + camera.position, frame.rgb[valid] / 255.0,
                      frame.body[valid], frame.link[valid])


def _full_meshes(scene: TaskScene) -> dict[int, "trimesh.Trimesh"]:
    """Link index -> that link's full visual mesh (rtb-data's file), in the link's URDF frame."""
    robot = scene.world.robot
    out = {}
    for row in p.getVisualShapeData(robot.body, physicsClientId=scene.world.client):
        filename = row[4].decode()
        if filename.lower().endswith(".stl"):
            out[row[1]] = meshes.load_mesh(Path(filename))
    return out


def _surface_distance(scene: TaskScene, cloud, full: dict) -> np.ndarray:
    """Distance of each of ``cloud``'s arm-mesh points to its link's full mesh, posed as now."""
    robot = scene.world.robot
    out = []
    for link, mesh in full.items():
        pts = cloud.xyz[(cloud.body == robot.body) & (cloud.link == link)]
        if not len(pts):
            continue
        if link == -1:  # the base link's frame is the world's (the arm is loaded at the origin)
            pos, quat = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
        else:
            state = p.getLinkState(robot.body, link, computeForwardKinematics=True,
                                   physicsClientId=scene.world.client)
            pos, quat = state[4], state[5]
        rot = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        local = (pts - np.asarray(pos)) @ rot  # world -> link frame
        out.append(trimesh.proximity.closest_point(mesh, local)[1])
    return np.concatenate(out)


@pytest.mark.parametrize(("task", "pose"), CASES)
def test_arm_points_lie_within_3mm_of_the_full_mesh(task, pose):
    full_scene, dec_scene = _scenes(task, pose)
    try:
        full = _full_meshes(full_scene)
        assert len(full) == len(assets.MESH_FILES)
        reference = _surface_distance(full_scene, _surface_points(full_scene), full)
        deviation = _surface_distance(dec_scene, _surface_points(dec_scene), full)
    finally:
        full_scene.close()
        dec_scene.close()
    assert len(deviation) > 2000
    assert reference.max() < 0.0005  # the full path's own points: the check itself is exact
    print(f"{task} {pose}: {len(deviation)} arm points, max {deviation.max() * 1e3:.2f} mm, "
          f"p99 {np.percentile(deviation, 99) * 1e3:.2f} mm")
    assert deviation.max() <= TOLERANCE_M


@pytest.mark.parametrize(("task", "pose"), CASES)
def test_object_points_are_identical(task, pose):
    full_scene, dec_scene = _scenes(task, pose)
    try:
        clouds = [scene.point_cloud() for scene in (full_scene, dec_scene)]
        masks = [scene.prompt_mask(cloud, name) for scene, cloud in zip((full_scene, dec_scene), clouds)
                 for name in scene.task.object_names()]
    finally:
        full_scene.close()
        dec_scene.close()
    n = len(masks) // 2
    for full_mask, dec_mask in zip(masks[:n], masks[n:]):
        a, b = clouds[0].select(full_mask), clouds[1].select(dec_mask)
        assert len(a) > 20
        for field in ("xyz", "rgb", "body", "link"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field


def test_collision_geometry_is_the_full_mesh_and_visuals_are_fewer_triangles():
    scenes = [TaskScene("unstack", seed=0, arm_meshes=kind) for kind in ("full", "decimated")]
    try:
        collision = [[p.getCollisionShapeData(s.world.robot.body, link, physicsClientId=s.world.client)
                      for link in range(-1, p.getNumJoints(s.world.robot.body, physicsClientId=s.world.client))]
                     for s in scenes]
        visual = [p.getVisualShapeData(s.world.robot.body, physicsClientId=s.world.client) for s in scenes]
    finally:
        for s in scenes:
            s.close()
    assert collision[0] == collision[1]
    files = [[Path(row[4].decode()) for row in rows if row[4].decode().lower().endswith(".stl")]
             for rows in visual]
    assert len(files[0]) == len(files[1]) == len(assets.MESH_FILES)
    assert all(f.parent == meshes.cache_dir() for f in files[1])
    before = sum(meshes.triangle_count(f) for f in files[0])
    after = sum(meshes.triangle_count(f) for f in files[1])
    assert before == 86_948
    assert after < 0.2 * before


def test_decimated_meshes_are_cached_by_source_hash(tmp_path, monkeypatch):
    monkeypatch.setenv(meshes.CACHE_ENV, str(tmp_path))
    source = assets.gen3_dir() / "meshes" / assets.MESH_FILES["ForeArm_Link"]
    first = meshes.decimated_mesh_path(source)
    assert first.parent == tmp_path / "meshes" and first.exists()
    stamp = first.stat().st_mtime_ns
    assert meshes.decimated_mesh_path(source) == first and first.stat().st_mtime_ns == stamp
    copy = tmp_path / "forearm_link.STL"
    copy.write_bytes(source.read_bytes()[:-50] + source.read_bytes()[-50:])  # same bytes, same key
    assert meshes.decimated_mesh_path(copy) == first
    changed = tmp_path / "changed.STL"
    data = bytearray(source.read_bytes())
    data[96] ^= 1  # the lowest bit of the first vertex's x
    changed.write_bytes(bytes(data))
    assert meshes.decimated_mesh_path(changed).name.split("-")[1] != first.name.split("-")[1]


def test_unknown_arm_meshes_is_refused():
    with pytest.raises(UserInputError, match="arm_meshes"):
        TaskScene("unstack", arm_meshes="coarse")


def test_bench_reports_the_paths_side_by_side():
    from hitl_study.policy.presets import make_config
    from hitl_study.sim.bench import OBSERVATION_FLOOR_Z, observation_compare

    # the bench's new path leaves out what HITL-D's crop box discards
    assert OBSERVATION_FLOOR_Z == make_config("hitl_d").crop_min[2]
    out = observation_compare(frames=4)
    assert out["full"]["arm_triangles"] == 86_948
    assert out["decimated"]["arm_triangles"] < 0.2 * 86_948
    assert out["decimated_left_out"]["arm_triangles"] == out["decimated"]["arm_triangles"]
    assert out["full"]["mean_points"] > 10_000 and out["decimated"]["mean_points"] > 10_000
    # the table is ~3/4 of the picture and is left out
    assert out["decimated_left_out"]["mean_points"] < 0.5 * out["decimated"]["mean_points"]
    ratio = out["full"]["median_ms"] / out["decimated_left_out"]["median_ms"]
    assert out["speedup"] == pytest.approx(ratio, abs=0.01)
    assert out["speedup"] > 1.0  # only the direction is safe under a loaded machine
    assert out["meets_goal"] == (out["speedup"] >= out["goal_speedup"])


def test_a_read_only_cache_falls_back_to_the_temporary_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(meshes.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(meshes.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    (tmp_path / "cache").write_text("a file where the folder would go")
    source = assets.gen3_dir() / "meshes" / assets.MESH_FILES["Bracelet_Link"]
    path = meshes.decimated_mesh_path(source)
    assert path.parent == tmp_path / "tmp" / "hitl_study_meshes"
    assert meshes.triangle_count(path) < meshes.triangle_count(source)
    stamp = path.stat().st_mtime_ns
    assert meshes.decimated_mesh_path(source) == path and path.stat().st_mtime_ns == stamp  # not made again
