"""Point-cloud operations of the DP3-family policies: crop, voxel grid, farthest point sampling.

Points are ``(N, D)`` arrays whose first three columns are xyz (metres); extra columns (rgb) ride
along. Functions return new arrays and never modify their input.
"""

from __future__ import annotations

import fpsample
import numpy as np


def _as_points(points) -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise ValueError(f"points must be an (N, >=3) array, got shape {arr.shape}")
    return arr


def crop_box(points, lo, hi) -> np.ndarray:
    """Keep the points whose xyz lie inside an axis-aligned box (inclusive).

    Parameters
    ----------
    points : array, (N, D)
    lo, hi : 3 floats
        Box corners, same frame as the points.

    Returns
    -------
    ndarray, (M, D)
    """
    arr = _as_points(points)
    xyz = arr[:, :3]
    keep = np.all((xyz >= np.asarray(lo)) & (xyz <= np.asarray(hi)), axis=1)
    return arr[keep]


def voxel_downsample(points, voxel: float) -> np.ndarray:
    """One point per occupied voxel: the mean of the points in it (all columns).

    Parameters
    ----------
    points : array, (N, D)
    voxel : float
        Edge of the cubic voxels, m.

    Returns
    -------
    ndarray, (V, D)
        V = number of occupied voxels, ordered by voxel index.
    """
    if voxel <= 0:
        raise ValueError(f"voxel size must be > 0, got {voxel}")
    arr = _as_points(points)
    if len(arr) == 0:
        return arr.copy()
    keys = np.floor(arr[:, :3] / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), arr.shape[1]))
    np.add.at(sums, inverse, arr)
    return sums / counts[:, None]


def farthest_point_sample(points, n: int, seed: int = 0) -> np.ndarray:
    """Farthest point sampling with fpsample's bucket KD-line algorithm (QuickFPS).

    Parameters
    ----------
    points : array, (N, D)
        Sampling uses xyz only.
    n : int
        Points to keep; all points are returned (in order) when N <= n.
    seed : int
        Picks the start point.

    Returns
    -------
    ndarray, (min(n, N), D)

    References
    ----------
    Han et al., "QuickFPS: Architecture and algorithm co-design for farthest point sampling in
    large-scale point clouds", IEEE TCAD 2023.
    """
    arr = _as_points(points)
    if len(arr) <= n:
        return arr.copy()
    start = int(np.random.default_rng(seed).integers(len(arr)))
    h = 3 if len(arr) < 5_000 else 5 if len(arr) < 50_000 else 7
    idx = fpsample.bucket_fps_kdline_sampling(np.ascontiguousarray(arr[:, :3]), n, h=h,
                                              start_idx=start)
    return arr[np.asarray(idx, dtype=np.int64)]


def farthest_point_sample_numpy(points, n: int, seed: int = 0) -> np.ndarray:
    """Plain NumPy farthest point sampling: the benchmark's reference, not for production use.

    Same start point as :func:`farthest_point_sample` for the same seed.

    Returns
    -------
    ndarray, (min(n, N), D)
    """
    arr = _as_points(points)
    if len(arr) <= n:
        return arr.copy()
    xyz = arr[:, :3]
    idx = np.empty(n, dtype=np.int64)
    idx[0] = int(np.random.default_rng(seed).integers(len(arr)))
    dist = np.sum((xyz - xyz[idx[0]]) ** 2, axis=1)
    for k in range(1, n):
        idx[k] = int(np.argmax(dist))
        dist = np.minimum(dist, np.sum((xyz - xyz[idx[k]]) ** 2, axis=1))
    return arr[idx]


def hgd_downsample(points, n: int = 1024, voxel: float = 0.005, large: int = 20_000,
                   min_voxels: int = 15_000, shrink: float = 0.9, seed: int = 0) -> np.ndarray:
    """HITL-HGD down-sampling: a voxel grid for large clouds, then farthest point sampling.

    Parameters
    ----------
    points : array, (N, D)
    n : int
        Points returned (fewer only if the cloud has fewer).
    voxel : float
        Starting voxel edge, m.
    large : int
        Clouds with more points than this are voxelised first.
    min_voxels : int
        The voxel edge shrinks by ``shrink`` until at least this many voxels are occupied.
    shrink : float
        Factor in (0, 1).
    seed : int
        FPS start point.

    Returns
    -------
    ndarray, (min(n, N), D)

    Notes
    -----
    The thesis (docs/policy.md): voxel 5 mm, shrunk x0.9 until >= 15k voxels when > 20k points, then FPS.
    The shrinking stops once the voxels are smaller than a micrometre (a degenerate cloud).
    """
    if not 0 < shrink < 1:
        raise ValueError(f"shrink must be in (0, 1), got {shrink}")
    arr = _as_points(points)
    if len(arr) > large:
        size = voxel
        down = voxel_downsample(arr, size)
        while len(down) < min(min_voxels, len(arr)) and size > 1e-6:
            size *= shrink
            down = voxel_downsample(arr, size)
        arr = down
    return farthest_point_sample(arr, n, seed=seed)


def centroids(points, labels, names: dict[str, object] | None = None) -> dict:
    """Mean xyz of the points of each label.

    Parameters
    ----------
    points : array, (N, D)
    labels : array, (N,)
        One label per point.
    names : dict, optional
        Output key -> label; default every distinct label keyed by itself.

    Returns
    -------
    dict
        key -> ndarray (3,); NaNs for a label without points.
    """
    arr = _as_points(points)
    labels = np.asarray(labels)
    names = names if names is not None else {lab: lab for lab in np.unique(labels).tolist()}
    out = {}
    for key, lab in names.items():
        sel = arr[labels == lab, :3]
        out[key] = sel.mean(axis=0) if len(sel) else np.full(3, np.nan)
    return out
