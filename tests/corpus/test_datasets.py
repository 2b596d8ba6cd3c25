"""Malformed demonstration datasets (zarr), through ``train``, which loads them first.

Damage on disk (a deleted, damaged or swapped chunk, a missing array) is caught by the per-array
SHA-256; a dataset whose checksums were recomputed after a bad edit (wrong dtype, wrong shape,
inconsistent ``episode_ends``) is caught by the layout checks. Each is one line with exit status 2.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

from hitl_study.policy import keys as K
from hitl_study.policy.dataset_integrity import array_sha256
from hitl_study.policy.synthetic import make_synthetic_demonstrations
from tests.corpus.harness import assert_refused

STEPS = 8  # 2 episodes x 4 steps
POINTS = 16


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.zarr"
    return make_synthetic_demonstrations(path, n_episodes=2, steps_per_episode=4, points_per_step=POINTS, seed=0)


def _group(path: Path) -> zarr.Group:
    return zarr.open_group(str(path), mode="r+")


def _set_attr(key: str, value: object):
    def edit(path: Path) -> None:
        _group(path).attrs.update({key: value})
    return edit


def _edit_checksums(change):
    def edit(path: Path) -> None:
        root = _group(path)
        sums = dict(root.attrs[K.ATTR_CHECKSUMS])
        root.attrs.update({K.ATTR_CHECKSUMS: change(sums)})
    return edit


def _replace(name: str, values):
    """Rewrite array ``name`` with ``values`` and re-sign it: only the layout checks can object."""
    def edit(path: Path) -> None:
        root = _group(path)
        old = np.asarray(root[name][...])
        new = np.asarray(values(old))
        del root[name]
        array = root.create_array(name, data=new)
        sums = dict(root.attrs[K.ATTR_CHECKSUMS])
        sums[name] = array_sha256(array)
        root.attrs.update({K.ATTR_CHECKSUMS: sums})
    return edit


def _remove(name: str, resign: bool):
    def edit(path: Path) -> None:
        root = _group(path)
        del root[name]
        if resign:
            sums = dict(root.attrs[K.ATTR_CHECKSUMS])
            sums.pop(name)
            root.attrs.update({K.ATTR_CHECKSUMS: sums})
    return edit


def _delete_file(relative: str):
    return lambda path: (path / relative).unlink()


def _damage_file(relative: str, how: str):
    def edit(path: Path) -> None:
        file = path / relative
        data = file.read_bytes()
        if how == "garbage":
            file.write_bytes(b"\x00garbage" * (len(data) // 8 + 1))
        elif how == "truncate":
            file.write_bytes(data[: len(data) // 2])
        else:  # flip one byte in the middle
            middle = len(data) // 2
            file.write_bytes(data[:middle] + bytes([data[middle] ^ 0xFF]) + data[middle + 1:])
    return edit


def _swap_chunks(a: str, b: str):
    def edit(path: Path) -> None:
        first, second = (path / a).read_bytes(), (path / b).read_bytes()
        (path / a).write_bytes(second)
        (path / b).write_bytes(first)
    return edit


def _as_version_1(then=None):
    """An older dataset (format version 1, no checksums): still checked for its layout."""
    def edit(path: Path) -> None:
        if then is not None:
            then(path)
        root = _group(path)
        root.attrs.update({K.ATTR_FORMAT_VERSION: 1})
        del root.attrs[K.ATTR_CHECKSUMS]
    return edit


def _zarr_json(text: str):
    return lambda path: (path / "zarr.json").write_text(text)


def _root_is_an_array(path: Path) -> None:
    shutil.rmtree(path)
    zarr.create_array(str(path), data=np.zeros(3))


ENDS = f"{K.META_GROUP}/{K.EPISODE_ENDS}"
CASES = {  # name -> (edit of a copy of a good dataset, what the line must say)
    "deleted_gripper_chunk": (_delete_file("data/gripper/c/0"), "data/gripper fails its SHA-256"),
    "deleted_point_cloud_chunk": (_delete_file("data/point_cloud/c/3/0/0"), "data/point_cloud fails"),
    "deleted_episode_ends_chunk": (_delete_file("meta/episode_ends/c/0"), "meta/episode_ends fails"),
    "deleted_centroid_chunk": (_delete_file("data/centroids/red_box/c/0/0"), "centroids/red_box fails"),
    "garbage_chunk": (_damage_file("data/ee_position/c/0/0", "garbage"), "data/ee_position cannot be read"),
    "truncated_chunk": (_damage_file("data/point_cloud/c/2/0/0", "truncate"), "data/point_cloud"),
    "flipped_byte_chunk": (_damage_file("data/joint_positions/c/0/0", "flip"), "data/joint_positions"),
    "swapped_chunks": (_swap_chunks("data/point_cloud/c/0/0/0", "data/point_cloud/c/5/0/0"),
                       "data/point_cloud fails"),
    "missing_episode_ends": (_remove(ENDS, resign=False), "meta/episode_ends is missing"),
    "missing_episode_ends_resigned": (_remove(ENDS, resign=True), "has no array meta/episode_ends"),
    "missing_meta_group": (lambda p: shutil.rmtree(p / "meta"), "meta/episode_ends is missing"),
    "missing_gripper": (_remove("data/gripper", resign=False), "data/gripper is missing"),
    "missing_gripper_resigned": (_remove("data/gripper", resign=True), "has no array data/gripper"),
    "missing_centroid_resigned": (_remove("data/centroids/red_box", resign=True), "centroids/red_box"),
    "extra_array": (lambda p: _group(p).create_array("data/extra", data=np.zeros(STEPS)), "data/extra has no checksum"),
    "checksum_changed": (_edit_checksums(lambda s: {**s, "data/gripper": "0" * 64}), "data/gripper fails"),
    "checksums_removed": (_edit_checksums(lambda s: None), "no per-array checksums"),
    "checksums_a_list": (_edit_checksums(lambda s: list(s)), "no per-array checksums"),
    "checksum_not_text": (_edit_checksums(lambda s: {**s, "data/gripper": 5}), "no per-array checksums"),
    "gripper_float64": (_replace("data/gripper", lambda a: a.astype(np.float64)), "data/gripper must be float32"),
    "position_int": (_replace("data/ee_position", lambda a: a.astype(np.int32)), "must be float32"),
    "position_two_columns": (_replace("data/ee_position", lambda a: a[:, :2]), "data/ee_position must be"),
    "quaternion_short": (_replace("data/ee_quaternion", lambda a: a[:-1]), "has 7 steps"),
    "cloud_five_channels": (_replace("data/point_cloud", lambda a: a[..., :5]), "(T, N, 6)"),
    "cloud_two_dims": (_replace("data/point_cloud", lambda a: a[..., 0]), "(T, N, 6)"),
    "labels_wrong_points": (_replace("data/point_labels", lambda a: a[:, :-1]), "data/point_labels must be"),
    "labels_float": (_replace("data/point_labels", lambda a: a.astype(np.float32)), "must be int16"),
    "ends_float": (_replace(ENDS, lambda a: a.astype(np.float64)), "integer array"),
    "ends_empty": (_replace(ENDS, lambda a: a[:0]), "non-empty"),
    "ends_two_dims": (_replace(ENDS, lambda a: a[None, :]), "1-D"),
    "ends_decreasing": (_replace(ENDS, lambda a: a[::-1]), "strictly increasing"),
    "ends_zero_first": (_replace(ENDS, lambda a: np.array([0, STEPS])), "positive"),
    "ends_past_the_data": (_replace(ENDS, lambda a: np.array([4, 12])), "episode_ends says 12"),
    "ends_short_of_the_data": (_replace(ENDS, lambda a: np.array([4, 6])), "episode_ends says 6"),
    "v1_missing_episode_ends": (_as_version_1(_remove(ENDS, resign=False)), "has no array meta/episode_ends"),
    "v1_gripper_float64": (_as_version_1(_replace("data/gripper", lambda a: a.astype(np.float64))),
                           "must be float32"),
    "format_other": (_set_attr(K.ATTR_FORMAT, "someone.else"), "not a demonstration dataset"),
    "format_missing": (lambda p: _group(p).attrs.__delitem__(K.ATTR_FORMAT), "not a demonstration dataset"),
    "format_version_newer": (_set_attr(K.ATTR_FORMAT_VERSION, 99), "newer"),
    "format_version_text": (_set_attr(K.ATTR_FORMAT_VERSION, "two"), "format_version"),
    "format_version_bool": (_set_attr(K.ATTR_FORMAT_VERSION, True), "format_version"),
    "format_version_zero": (_set_attr(K.ATTR_FORMAT_VERSION, 0), "format_version"),
    "zarr_json_not_json": (_zarr_json("{not json"), "not a zarr group"),
    "zarr_json_empty": (_zarr_json(""), "not a zarr group"),
    "zarr_json_a_list": (_zarr_json("[1, 2]"), "not a zarr group"),
    "zarr_json_wrong_node": (_zarr_json(json.dumps({"zarr_format": 3, "node_type": "table"})), "not a zarr group"),
    "zarr_json_removed": (lambda p: (p / "zarr.json").unlink(), "not a zarr group"),
    "root_is_an_array": (_root_is_an_array, "not a zarr group"),
    "empty_directory": (lambda p: [shutil.rmtree(p), p.mkdir()], "not a zarr group"),
}


def _train(demos: Path, tmp_path: Path) -> list:
    return ["train", "hitl_d", "--demos", demos, "--out", tmp_path / "policy.pt", "--steps", "1"]


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_damaged_dataset_is_refused_before_training(case, template, tmp_path, capsys):
    demos = tmp_path / "demos.zarr"
    shutil.copytree(template, demos)
    edit, says = CASES[case]
    edit(demos)
    line = assert_refused(_train(demos, tmp_path), capsys, mentions=(says,))
    assert str(demos) in line
    assert not (tmp_path / "policy.pt").exists()


@pytest.mark.parametrize("case", ["missing", "a_file", "a_text_file_in_a_dir"])
def test_not_a_dataset_at_all(case, tmp_path, capsys):
    demos = tmp_path / "demos.zarr"
    if case == "a_file":
        demos.write_text("episode,step\n")
    elif case == "a_text_file_in_a_dir":
        demos.mkdir()
        (demos / "notes.txt").write_text("recorded on Monday\n")
    assert_refused(_train(demos, tmp_path), capsys, mentions=(str(demos),))


def test_the_good_template_loads(template):
    # the cases above start from a dataset the loader accepts, so each refusal is the edit's
    from hitl_study.policy.dataset import load_demonstrations

    demos = load_demonstrations(template)
    assert demos.n_steps == STEPS and demos.n_episodes == 2
    assert set(demos.attrs[K.ATTR_CHECKSUMS]) >= {"data/point_cloud", ENDS}
