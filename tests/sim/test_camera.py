import numpy as np
import pybullet as p
import pytest

from hitl_study.errors import UserInputError
from hitl_study.sim import shapes
from hitl_study.sim.camera import Camera, CameraConfig
from hitl_study.sim.scene import TaskScene
from hitl_study.sim.tasks import unstack as us
from hitl_study.types import TwistCommand

BOX = (0.10, 0.06, 0.04)
TOP = CameraConfig(width=320, height=240, eye=(0.5, 0.3, 1.0), target=(0.5, 0.3, 0.0), up=(1, 0, 0))


def box_cloud(world, config):
    body = shapes.box(world.client, BOX, 0.0, (0.2, 0.8, 0.2, 1))
    world.add_object("test box", body)
    world.set_object_pose("test box", [0.5, 0.3, BOX[2] / 2])
    cam = Camera(world.client, config)
    cloud = cam.point_cloud(cam.render())
    return cloud.select(cloud.body == body), cam


@pytest.mark.parametrize("noise", [0.0, 0.002])
def test_box_of_known_size_gives_that_extent(world, noise):
    config = CameraConfig(**{**TOP.__dict__, "depth_noise_per_m2": noise})
    pts, _ = box_cloud(world, config)
    xyz = pts.xyz
    assert len(xyz) > 500
    extent = xyz.max(axis=0) - xyz.min(axis=0)
    pixel = 1.0 / config.focal[0]  # metres per pixel at 1 m
    assert extent[0] == pytest.approx(BOX[0], abs=3 * pixel)
    assert extent[1] == pytest.approx(BOX[1], abs=3 * pixel)
    assert np.median(xyz[:, 2]) == pytest.approx(BOX[2], abs=0.002 + 3 * noise)


def test_oblique_view_points_lie_on_the_box(world):
    pts, cam = box_cloud(world, CameraConfig(eye=(1.0, -0.1, 0.6), target=(0.5, 0.3, 0.0)))
    lo = np.array([0.5 - BOX[0] / 2, 0.3 - BOX[1] / 2, 0.0]) - 0.004
    hi = np.array([0.5 + BOX[0] / 2, 0.3 + BOX[1] / 2, BOX[2]]) + 0.004
    assert len(pts) > 200
    assert np.all((pts.xyz >= lo) & (pts.xyz <= hi))
    # the camera-frame cloud is the same points in the camera's axes
    cam_cloud = cam.point_cloud(cam.render(), in_base=False)
    back = cam_cloud.xyz @ cam.rotation.T + cam.position
    assert np.allclose(back, cam.point_cloud(cam.render()).xyz, atol=1e-9)


def test_segmentation_by_prompt_returns_only_that_object():
    with TaskScene("unstack", seed=1) as scene:
        w = scene.world
        for cube in us.CUBES:
            pts = scene.segment(cube)
            centre = w.object_pose(cube)[0]
            assert len(pts) > 50
            # all within the cube's circumscribed sphere (+ a pixel)
            assert np.linalg.norm(pts - centre, axis=1).max() < np.sqrt(3) * us.CUBE / 2 + 0.006
        sets = [set(map(tuple, scene.segment(c).round(6))) for c in (*us.CUBES, "plate", "gripper")]
        for i in range(len(sets)):
            for j in range(i):
                assert not sets[i] & sets[j]
        with pytest.raises(UserInputError):
            scene.segment("unicorn")


def test_robot_part_centroids_sit_on_the_tool_axis():
    with TaskScene("screwdriver", seed=1) as scene:
        r = scene.world.robot
        c = scene.centroids(["gripper", "forearm marker"])
        tcp = r.ee_pose()[0]
        marker = r.link_position(r.marker_link)
        assert np.linalg.norm(c["gripper"] - tcp) < 0.08
        assert np.linalg.norm(c["forearm marker"] - marker) < 0.06
        # the marker lies behind the gripper along the pointing direction
        axis = (tcp - marker) / np.linalg.norm(tcp - marker)
        assert np.dot(c["gripper"] - c["forearm marker"], axis) > 0.03


def test_camera_renders_only_when_asked():
    with TaskScene("shape_match", seed=0) as scene:
        for _ in range(10):
            scene.step(TwistCommand.zero())
        assert scene.camera.renders == 0
        scene.point_cloud()
        scene.segment("cross")
        assert scene.camera.renders == 1  # one render per tick, shared
        scene.step(TwistCommand.zero())
        scene.segment("cross")
        assert scene.camera.renders == 2


def test_crop_on_the_scene_cloud():
    with TaskScene("unstack", seed=0) as scene:
        lo, hi = (0.3, -0.3, 0.005), (0.7, 0.3, 0.3)
        cloud = scene.point_cloud(crop=(lo, hi))
        assert len(cloud) > 100
        assert np.all((cloud.xyz >= lo) & (cloud.xyz <= hi))
        assert cloud.rgb.shape == cloud.xyz.shape and cloud.rgb.max() <= 1.0


def test_bad_camera_config_is_refused():
    with pytest.raises(ValueError):
        CameraConfig(width=4)
    with pytest.raises(ValueError):
        CameraConfig(near=2.0, far=1.0)


def _reference_cloud(cam, frame, in_base):
    """The back-projection as first written (boolean masks, per-pixel arithmetic): the reference
    the faster one must equal bit for bit (the policies were trained on these clouds)."""
    c = cam.config
    fx, fy = c.focal
    valid = np.isfinite(frame.depth)
    v, u = np.nonzero(valid)
    z = frame.depth[valid]
    xyz = np.column_stack([(u + 0.5 - c.width / 2) * z / fx, (v + 0.5 - c.height / 2) * z / fy, z])
    if in_base:
        xyz = xyz @ cam.rotation.T + cam.position
    return xyz, frame.rgb[valid].astype(float) / 255.0, frame.body[valid], frame.link[valid]


def _same(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("config", [CameraConfig(width=160, height=120),
                                    CameraConfig(width=96, height=64, depth_noise_per_m2=0.002)])
def test_point_cloud_and_labels_equal_the_reference_bit_for_bit(config):
    with TaskScene("unstack", seed=2, camera=config) as scene:
        for k in range(3):
            scene.step(TwistCommand(linear=np.array([0.0, 0.03, -0.02]), angular=np.array([0.1, 0.0, 0.2])))
        frame = scene.camera.render()
        assert frame.rgb.shape == (config.height, config.width, 3) and frame.rgb.flags["C_CONTIGUOUS"]
        assert frame.body.dtype == frame.link.dtype == np.int64
        for in_base in (True, False):
            cloud = scene.camera.point_cloud(frame, in_base=in_base)
            for got, expected in zip((cloud.xyz, cloud.rgb, cloud.body, cloud.link),
                                     _reference_cloud(scene.camera, frame, in_base)):
                assert _same(got, expected)
        cloud = scene.camera.point_cloud(frame)
        prompts = scene.prompts()
        labels = np.zeros(len(cloud), dtype=np.int64)
        masks = scene.prompt_masks(cloud, prompts)
        for i, prompt in enumerate(prompts, start=1):
            expected = np.zeros(len(cloud), dtype=bool)
            for target in scene.world.prompts[prompt]:
                hit = cloud.body == target.body
                if target.links is not None:
                    hit &= np.isin(cloud.link, target.links)
                expected |= hit
            assert _same(masks[prompt], expected) and _same(scene.prompt_mask(cloud, prompt), expected)
            labels[expected] = i
        assert _same(scene.prompt_labels(cloud, prompts), labels)
        # a cloud with labels the renderer never gives takes the comparisons, with the same answer
        odd = cloud.select(np.arange(len(cloud)) < 50)
        odd = type(odd)(odd.xyz, odd.rgb, odd.body - 100, odd.link, odd.frame)
        assert not scene.prompt_labels(odd, prompts).any()


def test_a_body_left_out_of_an_image_shows_what_is_behind_it_and_keeps_its_colour():
    with TaskScene("screwdriver", seed=0) as scene:
        client, table = scene.world.client, scene.world.table
        before = p.getVisualShapeData(table, physicsClientId=client)
        full = scene.camera.render()
        without = scene.camera.render(hidden=[table])
        assert p.getVisualShapeData(table, physicsClientId=client) == before
        on_table = full.body == table
        assert on_table.mean() > 0.5  # the table is most of the picture
        assert not (without.body == table).any()
        # where the table was drawn nothing is behind it; every other pixel is unchanged
        assert np.isinf(without.depth[on_table]).all()
        assert np.array_equal(without.depth[~on_table], full.depth[~on_table])
        assert np.array_equal(without.rgb[~on_table], full.rgb[~on_table])
        assert np.array_equal(scene.camera.render().depth, full.depth)


def test_bodies_below_a_height_are_the_table_and_what_lies_flat_under_it():
    with TaskScene("screwdriver", seed=0) as scene:
        assert scene.bodies_below(0.005) == [scene.world.table]
        assert scene.bodies_below(-0.5) == []
        # everything on the table is lower than 30 cm, the arm is not
        low = set(scene.bodies_below(0.3))
        assert set(scene.world.objects.values()) | {scene.world.table} == low
        # from a camera not above the height nothing may be left out
        assert scene.bodies_below(float(scene.camera.position[2]) + 0.01) == []
