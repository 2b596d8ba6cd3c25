"""Recording demonstrations for the diffusion policies (``hitl-study record-demos``).

Rendering every control tick is too slow here (~26 ms at 160x120), so an episode is recorded in
two passes over the same deterministic simulation: pass 1 runs it without the camera to learn
its length T, ``frames`` evenly spaced ticks are chosen, and pass 2 replays it (same layout and
demonstrator seeds, or the same logged pad readings) rendering only at those ticks. The replay
must reproduce pass 1's end-effector positions exactly; otherwise recording fails loudly.

The dataset is the zarr format of :mod:`hitl_study.policy.dataset` (docs/policy.md): camera-frame
xyz+rgb of every point that is not the table, padded with NaN rows to the largest frame's count,
per-point labels of the robot, gripper, forearm marker and task objects, centroids per prompt
(camera frame), step times, end-effector pose, gripper opening and joint positions, with
``camera_to_base`` and the provenance. The table's points (~85 % of a frame) are left out: both
policies drop them anyway (HITL-D's crop starts above the table top, HITL-HGD keeps segments only),
and at 320x240 they would make a frame 1.8 MB.

Episodes differ by their layout seed and by the demonstrator's seed (its draw and its noise);
``layout=`` keeps one layout (the study's is 0) and varies only the demonstrator.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from hitl_study.control.scene_observation import (
    camera_to_base,
    centroids_from_masks,
    policy_prompts,
    prompt_key,
    prompt_masks,
)
from hitl_study.devices.base import InputDevice
from hitl_study.errors import UserInputError
from hitl_study.operators.demonstrator import record_episode
from hitl_study.policy.dataset import DemonstrationEpisode, write_demonstrations
from hitl_study.policy.keys import ROBOT_PROMPT
from hitl_study.sim.camera import STUDY_CAMERA, CameraConfig
from hitl_study.sim.meshes import DEFAULT_ARM_MESHES
from hitl_study.sim.scene import TaskScene
# the gamepad source; drive_with_device is also imported from here, as before it moved
from hitl_study.workflows.gamepad_driving import drive_with_device, open_gamepad

SOURCES = ("simulated", "gamepad")
DEFAULT_FRAMES = {"hitl_d": 256, "hitl_hgd": 1024}
# The study camera's view at 320x240, the HITL-D policy's ``camera_size``: at 160x120 the
# screwdriver shows 72 points and the cubes ~55 each, too few for 100 of 2048 sampled points
# (docs/policy.md); 320x240 renders in about the same time here (29 vs 31 ms).
RECORD_CAMERA = dataclasses.replace(STUDY_CAMERA, width=320, height=240)
ATTEMPTS_PER_EPISODE = 10
TABLE_PROMPT = "table"
# the robot first: its gripper and forearm-marker rows are then relabelled with their own prompts
LABEL_PROMPTS_BEFORE = (ROBOT_PROMPT,)


@dataclass
class RecordedEpisode:
    """What one kept episode was: layout ``seed``, ``demonstrator_seed``, ``ticks`` (T of pass 1)
    and the stored ``frames`` (tick indices)."""

    seed: int
    demonstrator_seed: int | None
    ticks: int
    frames: list[int]
    time_s: float
    success: bool = True


@dataclass
class RecordingResult:
    """Result of :func:`record_demonstrations`.

    Attributes
    ----------
    path : Path
        The dataset written.
    episodes : list of RecordedEpisode
        Kept (successful) episodes.
    rejected : list of dict
        Tried seeds that failed: ``seed`` and ``reason``.
    wall_s : float
    """

    path: Path
    episodes: list[RecordedEpisode] = field(default_factory=list)
    rejected: list[dict] = field(default_factory=list)
    wall_s: float = 0.0


def choose_frames(ticks: int, frames: int) -> np.ndarray:
    """``frames`` evenly spaced tick indices of a ``ticks``-long episode, first and last included
    (all ticks when the episode is shorter)."""
    if ticks <= frames:
        return np.arange(ticks)
    return np.unique(np.round(np.linspace(0, ticks - 1, frames)).astype(int))


class _Capture:
    """``on_step`` callback of pass 2: renders and stores the chosen ticks (the table's rows left out)."""

    def __init__(self, scene: TaskScene, ticks: np.ndarray) -> None:
        self.scene = scene
        self.chosen = set(int(t) for t in ticks)
        self.prompts = policy_prompts(scene)
        self.label_prompts = [*LABEL_PROMPTS_BEFORE, *self.prompts]
        self.tick = 0
        self.positions: list[np.ndarray] = []
        self.rows: dict[str, list] = {k: [] for k in ("cloud", "labels", "time", "pos", "quat", "grip",
                                                       "joints")}
        self.centroids: dict[str, list] = {prompt_key(p): [] for p in self.prompts}
        self.on_frame: Callable[[], None] | None = None

    def __call__(self, scene: TaskScene, step) -> None:  # noqa: ANN001 - a DemoStep
        self.positions.append(np.asarray(step.ee_position, dtype=float))
        if self.tick in self.chosen:
            self._store(step)
        self.tick += 1

    def _store(self, step) -> None:  # noqa: ANN001 - a DemoStep
        cloud = self.scene.point_cloud(in_base=False)
        masks = prompt_masks(self.scene, cloud, self.label_prompts)
        for key, centroid in centroids_from_masks(cloud, {p: masks[p] for p in self.prompts}).items():
            self.centroids[key].append(centroid)
        labels = np.zeros(len(cloud), dtype=np.int16)
        for label, prompt in enumerate(self.label_prompts, start=1):
            labels[masks[prompt]] = label
        keep = ~self.scene.prompt_mask(cloud, TABLE_PROMPT)
        state = self.scene.robot_state()
        r = self.rows
        r["cloud"].append(np.concatenate([cloud.xyz, cloud.rgb], axis=1)[keep].astype(np.float32))
        r["labels"].append(labels[keep])
        r["time"].append(step.t_s)
        r["pos"].append(step.ee_position)
        r["quat"].append(step.ee_quaternion)
        r["grip"].append(step.gripper_opening)
        r["joints"].append(state.joint_positions)
        if self.on_frame is not None:
            self.on_frame()

    @property
    def max_rows(self) -> int:
        return max((len(c) for c in self.rows["cloud"]), default=0)

    def episode(self, n_rows: int) -> DemonstrationEpisode:
        """The stored frames, each padded with NaN rows (label 0) to ``n_rows``."""
        r = self.rows
        cloud = np.full((len(r["cloud"]), n_rows, 6), np.nan, dtype=np.float32)
        labels = np.zeros((len(r["cloud"]), n_rows), dtype=np.int16)
        for i, (c, lab) in enumerate(zip(r["cloud"], r["labels"])):
            cloud[i, :len(c)], labels[i, :len(c)] = c, lab
        return DemonstrationEpisode(
            point_cloud=cloud, ee_position=np.asarray(r["pos"], dtype=np.float32),
            ee_quaternion=np.asarray(r["quat"], dtype=np.float32),
            gripper=np.asarray(r["grip"], dtype=np.float32),
            joint_positions=np.asarray(r["joints"], dtype=np.float32),
            centroids={k: np.asarray(v, dtype=np.float32) for k, v in self.centroids.items()},
            point_labels=labels, time_s=np.asarray(r["time"], dtype=np.float32))


def dataset_attrs(scene: TaskScene) -> dict:
    """``task_objects``, ``point_label_prompts`` and ``camera_to_base`` of frames stored by :class:`_Capture`
    (keyword arguments of :func:`~hitl_study.policy.dataset.write_demonstrations`)."""
    labels = [*LABEL_PROMPTS_BEFORE, *policy_prompts(scene)]
    return {"task_objects": tuple(prompt_key(p) for p in scene.task.object_names()),
            "point_label_prompts": {i: prompt_key(p) for i, p in enumerate(labels, start=1)},
            "camera_to_base": camera_to_base(scene)}


def check_replay(first: np.ndarray, replay: np.ndarray, seed: int) -> None:
    """Raise ``RuntimeError`` unless pass 2 reproduced pass 1's end-effector positions exactly."""
    if first.shape != replay.shape or not np.array_equal(first, replay):
        n = min(len(first), len(replay))
        diff = np.abs(first[:n] - replay[:n]).max() if n else float("nan")
        raise RuntimeError(
            f"replay of seed {seed} diverged from pass 1 ({len(first)} vs {len(replay)} ticks, "
            f"max |dp| {diff:.3g} m): the simulation is not deterministic, nothing was written")


# ----------------------------------------------------------------------------- both sources
def _simulated_pass2(scene: TaskScene, seed: int, demonstrator_seed: int, first, frames: int,
                     timeout_s: float, progress: Progress, job) -> tuple[_Capture, RecordedEpisode]:
    """Replay a pass-1 episode rendering only its chosen frames; check it is the same episode."""
    ticks = choose_frames(len(first.steps), frames)
    capture = _Capture(scene, ticks)
    progress.update(job, total=len(ticks), completed=0, description=f"seed {seed}: frames")
    capture.on_frame = lambda: progress.advance(job)
    replay = record_episode(scene, seed, demonstrator_seed, timeout_s, on_step=capture)
    check_replay(np.asarray([s.ee_position for s in first.steps], dtype=float),
                 np.asarray(capture.positions), seed)
    if replay.success != first.success:
        raise RuntimeError(f"replay of seed {seed} ended differently from pass 1")
    return capture, RecordedEpisode(seed, demonstrator_seed, len(first.steps), ticks.tolist(), first.time_s,
                                    first.success)


def _gamepad_episode(scene: TaskScene, seed: int, frames: int, timeout_s: float, progress: Progress,
                     job, device: InputDevice, realtime: bool
                     ) -> tuple[_Capture | None, RecordedEpisode | None, str]:
    progress.update(job, description=f"seed {seed}: your turn (full 6-DoF)")
    readings, success, positions = drive_with_device(scene, seed, device, timeout_s, realtime)
    if not success:
        return None, None, "not completed"
    ticks = choose_frames(len(readings), frames)
    capture = _Capture(scene, ticks)
    progress.update(job, total=len(ticks), completed=0, description=f"seed {seed}: frames")
    capture.on_frame = lambda: progress.advance(job)
    _, replay_success, _ = drive_with_device(scene, seed, iter(readings), timeout_s, on_step=capture)
    check_replay(np.asarray(positions), np.asarray(capture.positions), seed)
    if not replay_success:
        raise RuntimeError(f"replay of seed {seed} did not succeed although pass 1 did")
    return capture, RecordedEpisode(seed, None, len(readings), ticks.tolist(),
                                              len(readings) / scene.world.control_hz), ""


@dataclass
class _Plan:
    """The arguments of :func:`record_demonstrations` (see there), checked when made.

    ``out`` becomes a Path and ``max_attempts`` its default where not given.
    """

    task: str
    out: str | Path
    episodes: int
    seed: int
    frames: int
    source: str
    max_attempts: int | None
    timeout_s: float
    camera: CameraConfig
    realtime: bool
    keep_failed: bool
    overwrite: bool
    layouts: list[int] | None
    show_progress: bool
    region: str = "id"
    task_params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        source, episodes, frames, layouts = self.source, self.episodes, self.frames, self.layouts
        if source not in SOURCES:
            raise UserInputError(f"--input {source!r}: expected one of {', '.join(SOURCES)}")
        if episodes < 1 or frames < 2:
            raise UserInputError(f"--episodes {episodes} / --frames {frames}: expected >= 1 and >= 2")
        if layouts is not None and len(layouts) != episodes:
            raise UserInputError(f"layouts {list(layouts)}: expected one layout per episode ({episodes})")
        self.out = Path(self.out)
        if self.out.exists() and not self.overwrite:
            raise UserInputError(f"{self.out} exists; pass --overwrite to replace it")
        self.max_attempts = self.max_attempts or ATTEMPTS_PER_EPISODE * episodes


class _Session:
    """One recording under way: its scene and progress bars, the episodes kept and the failures.

    ``failed`` holds (ticks, seed, pass-1 episode, layout) of the simulated failures, from which
    :meth:`fill_with_failed` takes the longest.
    """

    def __init__(self, plan: _Plan, scene: TaskScene, progress: Progress, device: InputDevice | None) -> None:
        self.plan, self.scene, self.progress, self.device = plan, scene, progress, device
        self.result = RecordingResult(plan.out)
        self.kept: list[_Capture] = []
        self.failed: list[tuple] = []
        self.overall = progress.add_task(f"{plan.task}: episodes", total=plan.episodes)
        self.job = progress.add_task("", total=None)

    def _keep(self, data: _Capture, info: RecordedEpisode) -> None:
        self.kept.append(data)
        self.result.episodes.append(info)
        self.progress.advance(self.overall)

    def attempt(self, seed: int) -> None:
        """Record seed ``seed`` (both passes where pass 1 succeeds); a failure is listed as rejected."""
        plan, scene, progress, job = self.plan, self.scene, self.progress, self.job
        layout = seed if plan.layouts is None else int(plan.layouts[len(self.kept)])
        progress.update(job, total=None, completed=0, description=f"seed {seed}: pass 1")
        if plan.source == "simulated":
            first = record_episode(scene, layout, seed, plan.timeout_s)
            if first.success:
                data, info = _simulated_pass2(scene, layout, seed, first, plan.frames, plan.timeout_s, progress, job)
            else:
                data, info, reason = None, None, first.required_reset or "timeout"
                self.failed.append((len(first.steps), seed, first, layout))
        else:
            data, info, reason = _gamepad_episode(scene, seed, plan.frames, plan.timeout_s, progress, job,
                                                  self.device, plan.realtime)
        if data is None:
            self.result.rejected.append({"seed": seed, "reason": reason})
            return
        self._keep(data, info)

    def fill_with_failed(self) -> None:
        """Make up the missing episodes from the longest failed simulated attempts.

        Their clean prefixes are kept: the orientations are still the demonstrator's up to where
        it got stuck.
        """
        plan, failed = self.plan, self.failed
        if plan.layouts is not None:  # the episodes still missing are on the layout being tried
            failed = [f for f in failed if f[3] == int(plan.layouts[len(self.kept)])]
        for _, s, first, lay in sorted(failed, key=lambda f: -f[0])[:plan.episodes - len(self.kept)]:
            self._keep(*_simulated_pass2(self.scene, lay, s, first, plan.frames, plan.timeout_s, self.progress,
                                         self.job))


def _record_episodes(plan: _Plan, device: InputDevice | None) -> tuple[RecordingResult, list[_Capture], dict, float]:
    """Try seeds until ``plan.episodes`` are kept (filling up with failures where asked).

    The scene, and a gamepad, are closed however it ends.

    Returns
    -------
    result : RecordingResult
        Its ``wall_s`` not yet set.
    kept : list of _Capture
    attrs : dict
        :func:`dataset_attrs` of the scene.
    control_hz : float
    """
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    scene = TaskScene(plan.task, seed=plan.seed, camera=plan.camera, region=plan.region,
                      task_params=plan.task_params)
    try:
        with Progress(*columns, disable=not plan.show_progress) as progress:
            session = _Session(plan, scene, progress, device)
            for attempt in range(plan.max_attempts):
                if len(session.kept) == plan.episodes:
                    break
                session.attempt(plan.seed + attempt)
            if len(session.kept) < plan.episodes and plan.keep_failed:
                session.fill_with_failed()
        attrs = dataset_attrs(scene)
        control_hz = float(scene.world.control_hz)
    finally:
        scene.close()
        if plan.source == "gamepad" and device is not None:
            device.stop()
    return session.result, session.kept, attrs, control_hz


def _write_dataset(plan: _Plan, result: RecordingResult, kept: list[_Capture], attrs: dict,
                   control_hz: float) -> RecordingResult:
    """Write the kept episodes with their provenance; refuse, writing nothing, when too few succeeded.

    Returns ``result``.
    """
    if len(kept) < plan.episodes:
        raise UserInputError(
            f"{plan.task}: only {len(kept)} of {plan.episodes} episodes succeeded in {plan.max_attempts} seeds "
            f"({plan.seed}..{plan.seed + plan.max_attempts - 1}); raise --episodes' cap or try another --seed")
    layouts = plan.layouts
    provenance = {
        "task": plan.task, "task_params": dict(plan.task_params), "region": plan.region,
        "seed": plan.seed, "source": plan.source, "frames": plan.frames,
        "seeds": [e.seed for e in result.episodes],  # layout seeds
        "failed_kept": [e.seed for e in result.episodes if not e.success],
        "demonstrator_seeds": [e.demonstrator_seed for e in result.episodes],
        "ticks": [e.ticks for e in result.episodes], "rejected": result.rejected,
        "camera": {"width": plan.camera.width, "height": plan.camera.height},
        "arm_meshes": DEFAULT_ARM_MESHES,  # the arm the frames were rendered with (TaskScene's default)
        "control_hz": control_hz, "layouts": None if layouts is None else [int(v) for v in layouts],
        "table_rows": "left out",
    }
    n_rows = max(1, max(c.max_rows for c in kept))
    write_demonstrations(plan.out, (c.episode(n_rows) for c in kept), provenance, overwrite=plan.overwrite,
                         **attrs)
    return result


def record_demonstrations(task: str, out: str | Path, episodes: int = 3, *, seed: int = 0,
                          frames: int = DEFAULT_FRAMES["hitl_d"], source: str = "simulated",
                          max_attempts: int | None = None, timeout_s: float = 120.0,
                          camera: CameraConfig = RECORD_CAMERA, device: InputDevice | None = None,
                          realtime: bool = True, keep_failed: bool = False, overwrite: bool = False,
                          layouts: list[int] | None = None, show_progress: bool = True,
                          region: str = "id", task_params: dict | None = None) -> RecordingResult:
    """Record ``episodes`` successful demonstrations of ``task`` into a zarr dataset.

    Parameters
    ----------
    task : str
        Registered task name; ``task_params`` are its parameters (``{"objects": "tape_box"}``).
    out : str or Path
        Dataset directory (``.zarr``).
    episodes : int
        Successful episodes wanted.
    seed : int
        First seed; ``seed, seed + 1, ...`` are tried until ``episodes`` succeed or ``max_attempts``
        were tried, each the layout seed (unless ``layouts`` is given) and the demonstrator's seed.
    frames : int
        Stored steps per episode, evenly spaced (256 HITL-D, 1024 HGD as the thesis).
    source : {"simulated", "gamepad"}
        The scripted demonstrator, or a person on the Xbox 360 pad (``six_dof`` controller).
    max_attempts : int, optional
        Default ``10 * episodes``.
    timeout_s : float
        Per episode.
    camera : CameraConfig
        Recording camera (default the study view at 320x240, ~63k points of which ~10k are not
        the table). A policy's ``camera_size`` must match it (checked when training).
    device : InputDevice, optional
        The pad for ``source="gamepad"`` (default: the connected Xbox 360 pad).
    realtime : bool
        Gamepad: pace the first pass to the wall clock.
    keep_failed : bool
        Simulated: when fewer than ``episodes`` succeed within ``max_attempts``, fill up with the
        longest failed attempts (up to their first required reset); provenance lists them.
    overwrite : bool
    layouts : list of int, optional
        The layout of each episode (``episodes`` entries; the study's layout is 0); the seeds then
        vary only the scripted demonstrator (its draw and its noise): different expert draws.
    show_progress : bool
    region : {"id", "ood"}
    task_params : dict, optional

    Returns
    -------
    RecordingResult

    Raises
    ------
    UserInputError
        Unknown source, bad counts, no joystick, or fewer successful episodes than asked within
        ``max_attempts`` (nothing is written then).
    RuntimeError
        A replay diverged from its first pass.
    """
    plan = _Plan(task, out, episodes, seed, frames, source, max_attempts, timeout_s, camera, realtime, keep_failed,
                 overwrite, layouts, show_progress, region, dict(task_params or {}))
    device = open_gamepad() if source == "gamepad" and device is None else device
    start = time.perf_counter()
    result = _write_dataset(plan, *_record_episodes(plan, device))
    result.wall_s = time.perf_counter() - start
    return result
