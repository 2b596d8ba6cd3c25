import numpy as np
import pytest
from scipy.spatial import cKDTree

from hitl_study.perception import (
    alignment_error, centroids, constraint_vector, crop_box, farthest_point_sample,
    farthest_point_sample_numpy, hgd_downsample, voxel_downsample,
)


def coverage(points, sample):
    """Largest distance from a point to its nearest sample (what FPS minimises, greedily)."""
    return cKDTree(sample[:, :3]).query(points[:, :3])[0].max()


def test_crop_box_keeps_inside_points_with_their_columns():
    pts = np.array([[0.0, 0.0, 0.0, 1], [0.5, 0.5, 0.5, 2], [1.5, 0.2, 0.2, 3], [0.2, -0.1, 0.2, 4]])
    out = crop_box(pts, (0, 0, 0), (1, 1, 1))
    assert out[:, 3].tolist() == [1, 2]


def test_voxel_downsample_averages_each_voxel():
    g = np.arange(0, 0.01, 0.001) + 0.0005  # 10 x 10 x 10 points inside one 1 cm cube
    pts = np.stack(np.meshgrid(g, g, g), -1).reshape(-1, 3)
    out = voxel_downsample(pts, 0.005)
    assert len(out) == 8
    assert np.allclose(np.sort(out[:, 0]), [0.0025] * 4 + [0.0075] * 4)
    with pytest.raises(ValueError):
        voxel_downsample(pts, 0.0)


def test_fpsample_matches_numpy_reference_coverage():
    pts = np.random.default_rng(0).uniform(size=(5000, 3))
    fast = farthest_point_sample(pts, 128, seed=1)
    ref = farthest_point_sample_numpy(pts, 128, seed=1)
    assert fast.shape == ref.shape == (128, 3)
    assert len(np.unique(fast, axis=0)) == 128
    # greedy FPS is a 2-approximation of the optimal cover; both should be close to each other
    assert coverage(pts, fast) == pytest.approx(coverage(pts, ref), rel=0.15)
    random = pts[np.random.default_rng(1).choice(len(pts), 128, replace=False)]
    assert coverage(pts, fast) < 0.8 * coverage(pts, random)


def test_fps_returns_all_points_of_a_small_cloud():
    pts = np.random.default_rng(0).uniform(size=(10, 6))
    assert np.array_equal(farthest_point_sample(pts, 64), pts)


def test_hgd_downsample_voxelises_large_clouds_then_samples():
    rng = np.random.default_rng(2)
    big = rng.uniform(0, 0.3, size=(30_000, 3))
    out = hgd_downsample(big, n=1024)
    assert out.shape == (1024, 3)
    # voxel means are not input points: the voxel step ran
    assert not np.isin(out[:, 0], big[:, 0]).all()
    small = rng.uniform(0, 0.3, size=(5_000, 3))
    out_small = hgd_downsample(small, n=256)
    assert np.isin(out_small[:, 0], small[:, 0]).all()


def test_centroids_per_label():
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 4, 0.0]])
    out = centroids(pts, np.array([1, 1, 2]), {"a": 1, "b": 2, "c": 3})
    assert np.allclose(out["a"], [1, 0, 0]) and np.allclose(out["b"], [0, 4, 0])
    assert np.isnan(out["c"]).all()


def test_alignment_error_geometry():
    forearm, ee = np.array([0, 0, 0.2]), np.array([0, 0, 0.1])
    assert alignment_error(forearm, ee, [0, 0, 0.0]) == pytest.approx(0.0)  # object straight ahead
    assert alignment_error(forearm, ee, [0, 0, 0.3]) == pytest.approx(2.0)  # straight behind
    assert alignment_error(forearm, ee, [0.5, 0, 0.1]) == pytest.approx(np.sqrt(2))  # sideways


def test_constraint_vector_layout():
    g, f = np.array([0.5, 0, 0.1]), np.array([0.5, 0, 0.2])
    objs = {"a": [0.5, 0, 0.0], "b": [0.7, 0, 0.1]}
    vec = constraint_vector(g, f, objs)
    assert vec.shape == (8,)
    assert np.allclose(vec[:6], [0, 0, -0.1, 0.2, 0, 0])
    assert np.allclose(vec[6:], [0.0, np.sqrt(2)])
