"""Atomic output directories: replaced as a whole, never half-written, never foreign files lost."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile

import pytest

from hitl_study.atomic import MARKER, replace_dir_atomically, scratch_dir
from hitl_study.errors import UserInputError


def test_a_complete_rewrite_leaves_no_stale_file_and_no_temporary_sibling(tmp_path):
    out = tmp_path / "out"
    with replace_dir_atomically(out) as tmp:
        (tmp / "old_figure.png").write_text("old")
        (tmp / "results.json").write_text("1")
    with replace_dir_atomically(out) as tmp:
        assert tmp.parent == tmp_path and (out / "results.json").read_text() == "1"
        (tmp / "results.json").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "results.json"]
    assert (out / "results.json").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    umask = os.umask(0o022)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask  # as mkdir makes it, not mkdtemp's 0o700


def test_a_failing_block_leaves_the_previous_output_untouched(tmp_path):
    out = tmp_path / "out"
    with replace_dir_atomically(out) as tmp:
        (tmp / "a.csv").write_text("previous")
    with pytest.raises(RuntimeError), replace_dir_atomically(out) as tmp:
        (tmp / "a.csv").write_text("half")
        raise RuntimeError("killed")
    assert (out / "a.csv").read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_leftovers_of_a_dead_run_are_removed_but_a_live_run_s_are_kept(tmp_path):
    out = tmp_path / "out"
    dead = tmp_path / ".out.tmp-999999999-x"
    live = tmp_path / f".out.tmp-{os.getpid()}-y"
    dead.mkdir()
    live.mkdir()
    with replace_dir_atomically(out) as tmp:
        (tmp / "a").write_text("1")
    assert not dead.exists() and live.exists()


def test_foreign_files_and_a_file_in_the_way_are_refused_before_anything_is_written(tmp_path):
    mine = tmp_path / "notes.txt"
    mine.write_text("my notes")
    with pytest.raises(UserInputError, match="did not write"), replace_dir_atomically(tmp_path):
        pass
    with pytest.raises(UserInputError, match="not a directory"), replace_dir_atomically(mine):
        pass
    with pytest.raises(UserInputError, match="is a file, so it cannot hold"):
        with replace_dir_atomically(mine / "deeper" / "out"):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    (legacy / "data_dictionary.csv").write_text("x")
    with replace_dir_atomically(legacy, legacy_markers=("data_dictionary.csv",)) as tmp:
        (tmp / "b").write_text("1")
    assert sorted(p.name for p in legacy.iterdir()) == [MARKER, "b"]


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_a_place_that_cannot_be_written_is_refused_even_for_root(tmp_path):
    # /proc takes no new directory whoever asks; before, only a file in the way was refused
    from hitl_study.atomic import check_output_dir, check_output_file, check_replaceable

    for check, path in ((check_output_dir, "/proc/hitl-out"), (check_output_file, "/proc/x.json"),
                        (check_replaceable, "/proc/hitl-out/report")):
        with pytest.raises(UserInputError, match=r"cannot create it in /proc \("):
            check(path)
    check_output_dir(tmp_path / "new" / "out")  # a writable parent: fine, and nothing is left
    check_replaceable(tmp_path)
    assert list(tmp_path.iterdir()) == []


_HOLD_SCRATCH = """
import time
from hitl_study.atomic import scratch_dir
with scratch_dir("hitl-test-") as path:
    (path / "store.sqlite").write_bytes(b"x" * 1000)
    print(path, flush=True)
    time.sleep(60)
"""


def test_a_scratch_directory_is_removed_after_its_block_and_after_a_kill_9_by_the_next_run(
        tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    held = subprocess.Popen([sys.executable, "-c", _HOLD_SCRATCH], stdout=subprocess.PIPE,
                            text=True, env=env)
    killed = tmp_path / held.stdout.readline().strip()
    held.send_signal(signal.SIGKILL)
    held.wait()
    assert (killed / "store.sqlite").stat().st_size == 1000  # a kill -9 cleans nothing up
    live = tmp_path / f"hitl-test-{os.getpid()}-other"  # a run still going: not touched
    live.mkdir()
    with pytest.raises(RuntimeError), scratch_dir("hitl-test-") as path:
        assert path.parent == tmp_path and path.name.startswith(f"hitl-test-{os.getpid()}-")
        assert not killed.exists() and live.exists()
        (path / "a").write_text("1")
        raise RuntimeError("the block fails")
    assert sorted(p.name for p in tmp_path.iterdir()) == [live.name]

