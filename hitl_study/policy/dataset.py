"""The demonstration dataset: a zarr v3 group of per-step arrays with episode ends and provenance.

Layout (documented for recorders in ``docs/policy.md``)::

    demos.zarr/
      zarr.json                 attrs: format, format_version, provenance, prompts, task_objects,
                                       point_label_prompts, camera_to_base, checksums (array path ->
                                       SHA-256 of its values, verified on load)
      data/point_cloud          (T, N, 6) float32  xyz (m) + rgb (0..1), camera frame; NaN rows = no point
      data/point_labels         (T, N)    int16    optional: segmentation label per point (0 = none)
      data/ee_position          (T, 3)    float32  end-effector position, base frame, m
      data/ee_quaternion        (T, 4)    float32  end-effector orientation, base frame, (x, y, z, w)
      data/gripper              (T,)      float32  opening, 0 closed .. 1 open
      data/joint_positions      (T, 7)    float32  rad
      data/centroids/<prompt>   (T, 3)    float32  segmented centroid per prompt, camera frame; NaN = unseen
      data/time_s               (T,)      float32  optional: time of the step in its episode, s
      meta/episode_ends         (E,)      int64    cumulative: episode e is steps [ends[e-1], ends[e])

The layout follows Diffusion Policy's ``ReplayBuffer`` (``data/`` + ``meta/episode_ends``).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
import re
import shutil
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zarr

from hitl_study import __version__
from hitl_study.errors import UserInputError
from hitl_study.policy import keys as K
from hitl_study.policy.dataset_integrity import ArrayDigests, verify_checksums

FORMAT_NAME = "hitl_study.demonstrations"
FORMAT_VERSION = 2  # 2: per-array SHA-256 in the ``checksums`` attribute, verified on load
_PROMPT_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_STEP_ARRAYS = {  # name -> (per-step shape given N, dtype)
    K.EE_POSITION: ((3,), "float32"),
    K.EE_QUATERNION: ((4,), "float32"),
    K.GRIPPER: ((), "float32"),
    K.JOINT_POSITIONS: ((7,), "float32"),
}


@dataclass
class DemonstrationEpisode:
    """One episode's per-step arrays (T steps), as the recorder hands them to the writer.

    Attributes
    ----------
    point_cloud : ndarray, (T, N, 6)
        xyz (m) + rgb (0..1) in the camera frame; rows with NaN xyz are padding.
    ee_position : ndarray, (T, 3)
        Base frame, m.
    ee_quaternion : ndarray, (T, 4)
        Base frame, scalar last (x, y, z, w).
    gripper : ndarray, (T,)
        Opening 0 (closed) .. 1 (open).
    joint_positions : ndarray, (T, 7)
        rad.
    centroids : dict of str -> ndarray (T, 3)
        Segmented centroid per prompt, camera frame (NaN when the prompt was not seen).
    point_labels : ndarray, (T, N) int, optional
        Segmentation label of each point row (see the ``point_label_prompts`` attribute).
    time_s : ndarray, (T,), optional
        Time of each step since the episode began, s (needed for a label lead).
    """

    point_cloud: np.ndarray
    ee_position: np.ndarray
    ee_quaternion: np.ndarray
    gripper: np.ndarray
    joint_positions: np.ndarray
    centroids: dict[str, np.ndarray] = field(default_factory=dict)
    point_labels: np.ndarray | None = None
    time_s: np.ndarray | None = None

    def __len__(self) -> int:
        return int(np.shape(self.ee_position)[0])

    def validate(self, index: int = 0) -> None:
        """Raise ``UserInputError`` naming the array whose shape does not fit T steps."""
        t = len(self)
        cloud = np.shape(self.point_cloud)
        if len(cloud) != 3 or cloud[0] != t or cloud[2] != 6:
            raise UserInputError(f"episode {index}: point_cloud must be ({t}, N, 6), got {cloud}")
        for name, (shape, _) in _STEP_ARRAYS.items():
            got = np.shape(getattr(self, name))
            if got != (t, *shape):
                raise UserInputError(f"episode {index}: {name} must be {(t, *shape)}, got {got}")
        for prompt, array in self.centroids.items():
            if np.shape(array) != (t, 3):
                raise UserInputError(f"episode {index}: centroids[{prompt!r}] must be ({t}, 3)")
        if self.point_labels is not None and np.shape(self.point_labels) != cloud[:2]:
            raise UserInputError(f"episode {index}: point_labels must be {cloud[:2]}")
        if self.time_s is not None and np.shape(self.time_s) != (t,):
            raise UserInputError(f"episode {index}: time_s must be ({t},)")


def _check_prompt(prompt: str) -> str:
    if not isinstance(prompt, str) or not _PROMPT_RE.match(prompt):
        raise UserInputError(f"prompt name {prompt!r} must use letters, digits, '_', '-', '.' only")
    return prompt


def write_demonstrations(
    path: str | Path,
    episodes: Iterable[DemonstrationEpisode],
    provenance: dict,
    *,
    task_objects: tuple[str, ...] = (),
    point_label_prompts: dict[int, str] | None = None,
    camera_to_base: np.ndarray | None = None,
    overwrite: bool = False,
) -> Path:
    """Write episodes (streamed one at a time) as a demonstration zarr group.

    Parameters
    ----------
    path : str or Path
        The ``.zarr`` directory to create.
    episodes : iterable of DemonstrationEpisode
        All with the same N and the same centroid prompts; may be a generator.
    provenance : dict
        JSON-able recording facts: at least ``task``, ``seed`` and ``source`` (e.g. ``"scripted"``,
        ``"gamepad"``, ``"synthetic"``); ``package_version`` and ``created_at`` are added.
    task_objects : tuple of str
        Which prompts are task objects (HITL-HGD's state), in order.
    point_label_prompts : dict int -> str, optional
        Meaning of the ``point_labels`` values (0 is reserved for "no label").
    camera_to_base : ndarray (4, 4), optional
        Homogeneous camera pose in the base frame; identity when the points are already in base.
    overwrite : bool
        Replace an existing dataset.

    Returns
    -------
    Path
    """
    path = Path(path)
    missing = [k for k in ("task", "seed", "source") if k not in provenance]
    if missing:
        raise UserInputError(f"provenance lacks {missing}", key="provenance")
    if path.exists() and not overwrite:
        raise UserInputError("already exists (pass overwrite=True to replace it)", path=path)
    pose = np.eye(4) if camera_to_base is None else np.asarray(camera_to_base, dtype=float)
    if pose.shape != (4, 4):
        raise UserInputError("camera_to_base must be a 4x4 matrix")
    # built beside the target and renamed into place: a failed or killed write leaves no dataset
    # that looks complete, and an overwritten one stays until the new one is whole
    temp = path.with_name(f".{path.name}.writing-{os.getpid()}")
    shutil.rmtree(temp, ignore_errors=True)
    try:
        _write_group(temp, episodes, provenance, task_objects, point_label_prompts, pose)
        _move_into_place(temp, path, overwrite)
    finally:
        shutil.rmtree(temp, ignore_errors=True)
    return path


def _write_group(path: Path, episodes: Iterable[DemonstrationEpisode], provenance: dict,
                 task_objects: tuple[str, ...], point_label_prompts: dict[int, str] | None,
                 pose: np.ndarray) -> None:
    """Write the whole group at ``path``; the attributes (format, checksums) come last."""
    root = zarr.open_group(str(path), mode="w")
    digests = ArrayDigests()
    ends: list[int] = []
    arrays: dict[str, zarr.Array] = {}
    prompts: tuple[str, ...] | None = None
    for index, episode in enumerate(episodes):
        episode.validate(index)
        names = tuple(_check_prompt(p) for p in episode.centroids)
        if prompts is None:
            prompts = names
            arrays = _create_arrays(root, episode, prompts)
        elif set(names) != set(prompts):
            raise UserInputError(f"episode {index}: centroid prompts {sorted(names)} differ from {sorted(prompts)}")
        elif (episode.point_labels is None) != (K.POINT_LABELS not in arrays):
            raise UserInputError(f"episode {index}: point_labels given for some episodes only")
        elif (episode.time_s is None) != (K.TIME_S not in arrays):
            raise UserInputError(f"episode {index}: time_s given for some episodes only")
        n = arrays[K.POINT_CLOUD].shape[1]
        if episode.point_cloud.shape[1] != n:
            raise UserInputError(f"episode {index}: {episode.point_cloud.shape[1]} points per step, expected {n}")
        for name, array in arrays.items():
            if name.startswith(K.CENTROIDS + "/"):
                value = episode.centroids[name.split("/", 1)[1]]
            else:
                value = getattr(episode, name)
            block = np.asarray(value, dtype=array.dtype)
            array.append(block)
            digests.update(f"{K.DATA_GROUP}/{name}", block)
        ends.append((ends[-1] if ends else 0) + len(episode))
    if prompts is None:
        raise UserInputError("no episodes to write")
    missing_objects = [o for o in task_objects if o not in prompts]
    if missing_objects:
        raise UserInputError(f"task objects {missing_objects} have no centroids")
    ends_array = np.asarray(ends, dtype=np.int64)
    root.create_array(f"{K.META_GROUP}/{K.EPISODE_ENDS}", data=ends_array)
    digests.update(f"{K.META_GROUP}/{K.EPISODE_ENDS}", ends_array)
    root.attrs.update({
        K.ATTR_FORMAT: FORMAT_NAME,
        K.ATTR_FORMAT_VERSION: FORMAT_VERSION,
        K.ATTR_PROVENANCE: {**provenance, "package_version": __version__,
                            "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")},
        K.ATTR_PROMPTS: list(prompts),
        K.ATTR_TASK_OBJECTS: list(task_objects),
        K.ATTR_POINT_LABEL_PROMPTS: {str(k): v for k, v in (point_label_prompts or {}).items()},
        K.ATTR_CAMERA_TO_BASE: pose.tolist(),
        K.ATTR_CHECKSUMS: digests.hexdigests(),
    })


def _move_into_place(temp: Path, path: Path, overwrite: bool) -> None:
    if not path.exists():
        os.rename(temp, path)
        return
    if not overwrite:
        raise UserInputError("already exists (pass overwrite=True to replace it)", path=path)
    old = path.with_name(f".{path.name}.replaced-{os.getpid()}")
    os.rename(path, old)
    os.rename(temp, path)
    shutil.rmtree(old)


def _create_arrays(root: zarr.Group, episode: DemonstrationEpisode, prompts) -> dict[str, zarr.Array]:
    n = episode.point_cloud.shape[1]
    data = f"{K.DATA_GROUP}/"
    arrays = {K.POINT_CLOUD: root.create_array(data + K.POINT_CLOUD, shape=(0, n, 6), chunks=(1, n, 6),
                                               dtype="float32")}
    if episode.point_labels is not None:
        arrays[K.POINT_LABELS] = root.create_array(data + K.POINT_LABELS, shape=(0, n), chunks=(1, n),
                                                   dtype="int16")
    if episode.time_s is not None:
        arrays[K.TIME_S] = root.create_array(data + K.TIME_S, shape=(0,), chunks=(1024,), dtype="float32")
    for name, (shape, dtype) in _STEP_ARRAYS.items():
        arrays[name] = root.create_array(data + name, shape=(0, *shape), chunks=(1024, *shape), dtype=dtype)
    for prompt in prompts:
        key = f"{K.CENTROIDS}/{prompt}"
        arrays[key] = root.create_array(data + key, shape=(0, 3), chunks=(1024, 3), dtype="float32")
    return arrays


@dataclass
class Demonstrations:
    """A demonstration dataset opened for reading (arrays stay on disk until indexed).

    Attributes
    ----------
    path : Path
    root : zarr.Group
    episode_ends : ndarray (E,) int64
    attrs : dict
        The group attributes (provenance, prompts, task_objects, point_label_prompts, camera_to_base).
    """

    path: Path
    root: zarr.Group
    episode_ends: np.ndarray
    attrs: dict

    @property
    def n_steps(self) -> int:
        return int(self.episode_ends[-1]) if len(self.episode_ends) else 0

    @property
    def n_episodes(self) -> int:
        return len(self.episode_ends)

    @property
    def prompts(self) -> list[str]:
        return list(self.attrs.get(K.ATTR_PROMPTS, []))

    @property
    def task_objects(self) -> list[str]:
        return list(self.attrs.get(K.ATTR_TASK_OBJECTS, []))

    @property
    def camera_to_base(self) -> np.ndarray:
        return np.asarray(self.attrs.get(K.ATTR_CAMERA_TO_BASE, np.eye(4).tolist()), dtype=float)

    @property
    def point_label_prompts(self) -> dict[int, str]:
        return {int(k): v for k, v in self.attrs.get(K.ATTR_POINT_LABEL_PROMPTS, {}).items()}

    def array(self, name: str) -> zarr.Array:
        """A ``data/`` array by name (``"centroids/gripper"`` for a centroid)."""
        try:
            return self.root[f"{K.DATA_GROUP}/{name}"]
        except KeyError:
            raise UserInputError(f"has no array data/{name}", path=self.path) from None

    def has(self, name: str) -> bool:
        return f"{K.DATA_GROUP}/{name}" in self.root

    def episode_slice(self, episode: int) -> slice:
        """Steps of ``episode`` as a slice of the step axis."""
        start = 0 if episode == 0 else int(self.episode_ends[episode - 1])
        return slice(start, int(self.episode_ends[episode]))

    def steps(self, indices: np.ndarray) -> dict:
        """Per-step arrays at ``indices`` (sorted global step numbers).

        Returns
        -------
        dict
            ``point_cloud``, ``ee_position``, ``ee_quaternion``, ``gripper``, ``joint_positions``,
            ``centroids`` (prompt -> (k, 3)) and, when recorded, ``point_labels``.
        """
        idx = np.asarray(indices, dtype=np.int64)
        out = {name: np.asarray(self.array(name)[idx]) for name in (K.POINT_CLOUD, *_STEP_ARRAYS)}
        out[K.CENTROIDS] = {p: np.asarray(self.array(f"{K.CENTROIDS}/{p}")[idx]) for p in self.prompts}
        if self.has(K.POINT_LABELS):
            out[K.POINT_LABELS] = np.asarray(self.array(K.POINT_LABELS)[idx])
        return out

    def content_hash(self) -> str:
        """SHA-256 over every file of the store (names and bytes): the checkpoint's demos hash."""
        digest = hashlib.sha256()
        for file in sorted(p for p in self.path.rglob("*") if p.is_file()):
            digest.update(str(file.relative_to(self.path)).encode())
            digest.update(file.read_bytes())
        return digest.hexdigest()


def load_demonstrations(path: str | Path, *, verify: bool = True) -> Demonstrations:
    """Open a demonstration dataset written by :func:`write_demonstrations`.

    Parameters
    ----------
    path : str or Path
    verify : bool
        Recompute every array's SHA-256 and compare it with the one stored at writing (format
        version 2; version 1 datasets have none and get the layout checks only).

    Raises
    ------
    UserInputError
        Not a directory, not a zarr group, not this format, a newer format version, arrays of the
        wrong dtype or shape, missing or inconsistent ``episode_ends``, or an array that fails its
        checksum (a deleted or damaged chunk).
    """
    path = Path(path)
    if not path.is_dir():
        raise UserInputError("no such demonstration directory", path=path)
    try:
        root = zarr.open_group(str(path), mode="r")
        attrs = dict(root.attrs)
    except (FileNotFoundError, ValueError, TypeError, KeyError, zarr.errors.BaseZarrError):
        raise UserInputError("not a zarr group (expected a demonstration dataset)", path=path) from None
    if attrs.get(K.ATTR_FORMAT) != FORMAT_NAME:
        raise UserInputError(f"not a demonstration dataset (format {str(attrs.get(K.ATTR_FORMAT))[:60]!r})",
                             path=path)
    version = attrs.get(K.ATTR_FORMAT_VERSION)
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise UserInputError(f"format_version {str(version)[:40]!r}: expected a positive integer", path=path)
    if version > FORMAT_VERSION:
        raise UserInputError(f"format version {version} is newer than {FORMAT_VERSION}", path=path)
    if verify and version >= 2:
        verify_checksums(root, path, attrs.get(K.ATTR_CHECKSUMS))
    ends = _episode_ends(root, path)
    _check_layout(root, path, attrs, int(ends[-1]))
    return Demonstrations(path=path, root=root, episode_ends=ends, attrs=attrs)


def _episode_ends(root: zarr.Group, path: Path) -> np.ndarray:
    name = f"{K.META_GROUP}/{K.EPISODE_ENDS}"
    if name not in root or not isinstance(root[name], zarr.Array):
        raise UserInputError(f"has no array {name}", path=path)
    array = root[name]
    if array.ndim != 1 or array.dtype.kind not in "iu" or array.shape[0] == 0:
        raise UserInputError(f"{name} must be a non-empty 1-D integer array, got {array.dtype} "
                             f"{array.shape}", path=path)
    ends = np.asarray(array[:], dtype=np.int64)
    if ends[0] <= 0 or np.any(np.diff(ends) <= 0):
        raise UserInputError(f"{name} must be positive and strictly increasing", path=path)
    return ends


def _check_layout(root: zarr.Group, path: Path, attrs: dict, steps: int) -> None:
    """Every ``data/`` array has the documented dtype and per-step shape, and ``steps`` rows."""
    expected = {name: (shape, dtype) for name, (shape, dtype) in _STEP_ARRAYS.items()}
    expected[K.POINT_CLOUD] = (None, "float32")
    for prompt in attrs.get(K.ATTR_PROMPTS, []):
        expected[f"{K.CENTROIDS}/{prompt}"] = ((3,), "float32")
    optional = {K.POINT_LABELS: (None, "int16"), K.TIME_S: ((), "float32")}
    for name, (shape, dtype) in {**expected, **optional}.items():
        key = f"{K.DATA_GROUP}/{name}"
        if key not in root:
            if name in optional:
                continue
            raise UserInputError(f"has no array {key}", path=path)
        array = root[key]
        if not isinstance(array, zarr.Array) or array.dtype != np.dtype(dtype):
            raise UserInputError(f"{key} must be {dtype}, got {getattr(array, 'dtype', 'a group')}", path=path)
        if array.shape[0] != steps:
            raise UserInputError(f"{key} has {array.shape[0]} steps, episode_ends says {steps}", path=path)
        if shape is not None and array.shape[1:] != shape:
            raise UserInputError(f"{key} must be {(steps, *shape)}, got {array.shape}", path=path)
    cloud = root[f"{K.DATA_GROUP}/{K.POINT_CLOUD}"]
    if cloud.ndim != 3 or cloud.shape[2] != 6:
        raise UserInputError(f"{K.DATA_GROUP}/{K.POINT_CLOUD} must be (T, N, 6), got {cloud.shape}", path=path)
    labels = f"{K.DATA_GROUP}/{K.POINT_LABELS}"
    if labels in root and root[labels].shape != cloud.shape[:2]:
        raise UserInputError(f"{labels} must be {cloud.shape[:2]}, got {root[labels].shape}", path=path)


def subsample_indices(episode_ends: np.ndarray, per_episode: int,
                      episodes: Iterable[int] | None = None) -> np.ndarray:
    """Evenly spaced global step indices, ``per_episode`` from each episode (all of a shorter one).

    Parameters
    ----------
    episode_ends : ndarray (E,)
        Cumulative ends, as stored.
    per_episode : int
        256 for HITL-D, 1024 for HITL-HGD (the thesis).
    episodes : iterable of int, optional
        Which episodes (default all).

    Returns
    -------
    ndarray (K,) int64
        Sorted; the first and last step of each episode are always included.
    """
    ends = np.asarray(episode_ends, dtype=np.int64)
    chosen = range(len(ends)) if episodes is None else episodes
    out = []
    for e in chosen:
        start = 0 if e == 0 else int(ends[e - 1])
        length = int(ends[e]) - start
        if length <= per_episode:
            out.append(np.arange(start, start + length))
        else:
            out.append(start + np.unique(np.round(np.linspace(0, length - 1, per_episode)).astype(np.int64)))
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)
