"""Layout previews: the task camera's view and a top view in one PNG, plus the JSON behind it."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hitl_study.atomic import write_json_atomic
from hitl_study.sim.camera import Camera, CameraConfig
from hitl_study.sim.scene import TaskScene

TOP_VIEW = CameraConfig(width=480, height=480, eye=(0.45, 0.0, 1.6), target=(0.45, 0.0, 0.0),
                        up=(1.0, 0.0, 0.0), fx=700.0)


def preview_data(scene: TaskScene) -> dict:
    """What a preview shows, as plain JSON-ready data.

    Returns
    -------
    dict
        Keys: task, params (the task's parameters as given), seed, region, region_bounds (lo, hi, exclude_lo, exclude_hi), layout (as placed),
        settled (object poses after settling), plan (phase name, object, target_position,
        target_quaternion, gripper), status (success, required_reset).
    """
    reg = scene.task.regions[scene.region]
    settled = {}
    for obj in scene.task.object_names():
        pos, quat = scene.world.object_pose(obj)
        settled[obj] = {"position": pos.round(4).tolist(), "quaternion": quat.round(4).tolist()}
    status = scene.status()
    return {
        "task": scene.task_name,
        "params": dict(scene.task_params),
        "seed": scene.seed,
        "region": scene.region,
        "region_bounds": {"lo": reg.lo, "hi": reg.hi, "exclude_lo": reg.exclude_lo,
                          "exclude_hi": reg.exclude_hi},
        "layout": scene.layout(),
        "settled": settled,
        "plan": [
            {"phase": ph.name, "object": ph.object,
             "target_position": np.round(ph.target_position, 4).tolist(),
             "target_quaternion": None if ph.target_quaternion is None
             else np.round(ph.target_quaternion, 4).tolist(),
             "gripper": ph.gripper}
            for ph in scene.plan()
        ],
        "status": {"success": status.success, "required_reset": status.required_reset},
    }


def render_preview(task: str, out: Path, seed: int = 0, region: str = "id",
                   task_params: dict | None = None) -> dict:
    """Render the camera view and a top view of one layout into ``out`` (PNG) and ``out``.json.

    Parameters
    ----------
    task : str
        Registered task name.
    out : Path
        PNG path; the JSON goes next to it with the suffix ``.json``.
    seed : int
        Layout seed.
    region : {"id", "ood"}
    task_params : dict, optional
        The task's parameters (``{"objects": "tape_box"}`` for a ``pick_place`` variant).

    Returns
    -------
    dict
        :func:`preview_data` plus ``png`` and ``json`` paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    camera = CameraConfig(width=640, height=480)
    with TaskScene(task, seed=seed, region=region, camera=camera, task_params=task_params) as scene:
        view = scene.frame().rgb
        top = Camera(scene.world.client, TOP_VIEW).render().rgb
        data = preview_data(scene)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    axes[0].imshow(view)
    variant = "".join(f", {k}={v}" for k, v in (task_params or {}).items())
    axes[0].set_title(f"camera view: {task}{variant}, seed {seed}, region {region}")
    axes[1].imshow(top)
    axes[1].set_title("top view (up = +x, away from the robot)")
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    # through a temporary name: a killed preview leaves the previous image or none
    partial = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(partial, dpi=90, format="png")
        os.replace(partial, out)
    finally:
        plt.close(fig)
        partial.unlink(missing_ok=True)
    json_path = out.with_suffix(".json")
    data["png"], data["json"] = str(out), str(json_path)
    write_json_atomic(json_path, data)
    return data
