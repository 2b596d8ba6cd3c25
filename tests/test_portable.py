"""Portable paths: relative to a root or the repository, a bare name otherwise, never absolute."""

from __future__ import annotations

from pathlib import Path

from hitl_study.portable import REPOSITORY, portable_path, without_absolute_paths


def test_a_path_under_a_root_or_the_repository_is_kept_relative(tmp_path):
    assert portable_path(tmp_path / "data" / "policies" / "a.pt", [tmp_path / "data"]) == \
        "policies/a.pt"
    assert portable_path(REPOSITORY / "protocols" / "quick_demo.yaml") == \
        "protocols/quick_demo.yaml"
    assert portable_path("relative/x.yaml") == "relative/x.yaml"
    assert portable_path("/home/someone/study/p.yaml", [tmp_path]) == "p.yaml"


def test_a_symlinked_folder_stays_relative_as_given(tmp_path):
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "policies").symlink_to(tmp_path / "elsewhere")
    path = tmp_path / "data" / "policies" / "a.pt"
    assert portable_path(path, [tmp_path / "data"]) == "policies/a.pt"


def test_absolute_paths_inside_nested_values_and_texts_are_made_portable(tmp_path):
    value = {"a": ["/root/demos/x.zarr", 3, None],
             "why": f"no policy: expected {tmp_path}/data/p.pt; train it",
             "speed": "m/s", "platform": "Linux-6.1-x86_64-with-glibc2.36"}
    assert without_absolute_paths(value, [tmp_path]) == {
        "a": ["x.zarr", 3, None], "why": "no policy: expected data/p.pt; train it",
        "speed": "m/s", "platform": "Linux-6.1-x86_64-with-glibc2.36"}
    assert Path(without_absolute_paths(str(tmp_path / "q.yaml"))).name == "q.yaml"
