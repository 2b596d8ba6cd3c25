"""Speed figures of the simulation: control ticks per second, with and without the camera, FPS, and
the observation (cloud + labels) side by side on the old path (the full arm meshes, every body
drawn) and the new (the decimated arm, the bodies below the observation's floor left out)."""

from __future__ import annotations

import time

import numpy as np
from rich.progress import Progress

from hitl_study.perception import farthest_point_sample, farthest_point_sample_numpy
from hitl_study.sim import meshes
from hitl_study.sim.camera import STUDY_CAMERA, CameraConfig
from hitl_study.sim.scene import TaskScene
from hitl_study.types import TwistCommand

OBSERVATION_GOAL_RATIO = 3.0  # the goal: the observation at least 3x faster than the full meshes


def _wiggle(k: int) -> TwistCommand:
    # a slowly varying twist so the IK and contacts do real work
    s, c = np.sin(k / 20.0), np.cos(k / 25.0)
    return TwistCommand(linear=np.array([0.03 * s, 0.03 * c, 0.02 * s]),
                        angular=np.array([0.1 * c, 0.1 * s, 0.2 * c]))


def control_rate(ticks: int, camera: CameraConfig | None = None, camera_hz: float = 0.0,
                 task: str = "unstack") -> dict:
    """Control ticks per second of one scene, optionally rendering a point cloud at ``camera_hz``.

    Returns
    -------
    dict
        ticks, wall_s, ticks_per_s, real_time_factor (simulated s per wall s), and with a camera
        width, height, camera_hz, mean_points.
    """
    with TaskScene(task, seed=0, camera=camera) as scene:
        every = int(round(scene.world.control_hz / camera_hz)) if camera_hz else 0
        points = []
        start = time.perf_counter()
        for k in range(ticks):
            scene.step(_wiggle(k))
            if every and k % every == 0:
                points.append(len(scene.point_cloud()))
        wall = time.perf_counter() - start
        out = {"ticks": ticks, "wall_s": round(wall, 4), "ticks_per_s": round(ticks / wall, 1),
               "real_time_factor": round(ticks / scene.world.control_hz / wall, 2)}
        if camera is not None:
            out.update(width=camera.width, height=camera.height, camera_hz=camera_hz,
                       mean_points=int(np.mean(points)) if points else 0)
        return out


#: the paths timed side by side: the arm's meshes, and whether the bodies below the observation's
#: floor are left out of the image (``Camera.render(hidden=...)``); the first is the old path
OBSERVATION_PATHS = {"full": ("full", False), "decimated": ("decimated", False),
                     "decimated_left_out": ("decimated", True)}
#: the HITL-D observation's floor: its crop box starts 5 mm above the table top
#: (policy/configuration.py ``crop_min``; the policy layer is above this one)
OBSERVATION_FLOOR_Z = 0.005


def _observe(scene: TaskScene, left_out: bool) -> int:
    """One observation as the policies take it: the base-frame cloud and a label per point."""
    hidden = scene.bodies_below(OBSERVATION_FLOOR_Z) if left_out else []
    cloud = scene.camera.point_cloud(scene.camera.render(hidden), in_base=True)
    scene.prompt_labels(cloud, scene.prompts())  # label i: the last prompt i whose points it is on
    return len(cloud)


def _arm_triangles(scene: TaskScene) -> int:
    """Triangles of the arm's visual meshes as loaded in ``scene`` (its STL files' headers)."""
    import pybullet as p

    rows = p.getVisualShapeData(scene.world.robot.body, physicsClientId=scene.world.client)
    return sum(meshes.triangle_count(row[4].decode()) for row in rows
               if row[4].decode().lower().endswith(".stl"))


def observation_compare(frames: int = 60, task: str = "screwdriver",
                        camera: CameraConfig = STUDY_CAMERA) -> dict:
    """Per-frame observation time (render, cloud, labels) on the paths of :data:`OBSERVATION_PATHS`.

    The scenes take the same commands and are observed in turn, in an order that rotates every
    frame, after every second tick, so load on the machine falls on all alike.

    Returns
    -------
    dict
        task, width, height, frames, floor_z; per path (``full``, ``decimated``,
        ``decimated_left_out``): arm_triangles, median_ms, mean_ms, min_ms, mean_points;
        ``speedup`` (full median / decimated_left_out median: the old path over the new),
        ``speedup_meshes`` (full / decimated), ``goal_speedup`` and ``meets_goal``.
    """
    scenes = {name: TaskScene(task, seed=0, camera=camera, arm_meshes=arm)
              for name, (arm, _) in OBSERVATION_PATHS.items()}
    names = list(scenes)
    times: dict[str, list[float]] = {name: [] for name in scenes}
    points: dict[str, list[int]] = {name: [] for name in scenes}
    try:
        for k in range(frames + 1):
            for name in names[k % len(names):] + names[:k % len(names)]:
                for j in range(2):
                    scenes[name].step(_wiggle(2 * k + j))
                start = time.perf_counter()
                n = _observe(scenes[name], OBSERVATION_PATHS[name][1])
                if k:  # the first is a warm-up
                    times[name].append(time.perf_counter() - start)
                    points[name].append(n)
        out: dict = {"task": task, "width": camera.width, "height": camera.height, "frames": frames,
                     "floor_z": OBSERVATION_FLOOR_Z}
        for name, scene in scenes.items():
            ms = np.asarray(times[name]) * 1e3
            out[name] = {"arm_triangles": _arm_triangles(scene), "median_ms": round(float(np.median(ms)), 2),
                         "mean_ms": round(float(ms.mean()), 2), "min_ms": round(float(ms.min()), 2),
                         "mean_points": int(np.mean(points[name]))}
    finally:
        for scene in scenes.values():
            scene.close()
    ratio = out["full"]["median_ms"] / out["decimated_left_out"]["median_ms"]
    out.update(speedup=round(ratio, 2),
               speedup_meshes=round(out["full"]["median_ms"] / out["decimated"]["median_ms"], 2),
               goal_speedup=OBSERVATION_GOAL_RATIO, meets_goal=bool(ratio >= OBSERVATION_GOAL_RATIO))
    return out


def fps_compare(n_points: int = 50_000, n_samples: int = 1024, repeats: int = 3) -> dict:
    """fpsample (bucket KD-line) against the NumPy reference on the same random cloud.

    Returns
    -------
    dict
        n_points, n_samples, fpsample_ms (best of ``repeats``), numpy_ms (one run), speedup.
    """
    pts = np.random.default_rng(0).uniform(0, 0.5, size=(n_points, 3))
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        farthest_point_sample(pts, n_samples)
        best = min(best, time.perf_counter() - t)
    t = time.perf_counter()
    farthest_point_sample_numpy(pts, n_samples)
    ref = time.perf_counter() - t
    return {"n_points": n_points, "n_samples": n_samples, "fpsample_ms": round(best * 1e3, 2),
            "numpy_ms": round(ref * 1e3, 1), "speedup": round(ref / best, 1)}


def run_benchmarks(quick: bool = False) -> dict:
    """All simulation figures (goals: >= 50x real time headless, >= 3x with a 10 Hz point cloud,
    the observation >= 3x faster on the new path than on the old).

    Returns
    -------
    dict
        headless, camera_320x240_10hz, camera_160x120_10hz (see :func:`control_rate`),
        observation_full_vs_decimated (see :func:`observation_compare`) and fps_50k_to_1024 (see
        :func:`fps_compare`), plus goals.
    """
    ticks = 150 if quick else 900
    cam_ticks = 60 if quick else 300
    results: dict = {"goals": {"headless_real_time_factor": 50, "camera_real_time_factor": 3,
                               "observation_speedup": OBSERVATION_GOAL_RATIO}}
    with Progress(transient=True) as progress:
        job = progress.add_task("sim bench", total=5)
        results["headless"] = control_rate(ticks)
        progress.advance(job)
        for w, h in ((320, 240), (160, 120)):
            results[f"camera_{w}x{h}_10hz"] = control_rate(
                cam_ticks, CameraConfig(width=w, height=h), camera_hz=10.0)
            progress.advance(job)
        results["observation_full_vs_decimated"] = observation_compare(frames=20 if quick else 120)
        progress.advance(job)
        results["fps_50k_to_1024"] = fps_compare(repeats=1 if quick else 3)
        progress.advance(job)
    return results
