"""Malformed ``export`` input: bad format, missing or odd data directories, outputs in the way.

Every case is refused with one line and exit status 2, and leaves the store, an earlier export and
any file of the user's as they were.
"""

from __future__ import annotations

import os
import shutil
import stat
import sys
import tempfile
import traceback
from pathlib import Path

import pytest

from hitl_study.cli import main
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store
from tests.corpus.harness import MAX_ECHO, assert_refused
from tests.study.conftest import PROTOCOL, _register

NOBODY = 65534


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """A data directory with two completed stand-in sessions and one export in ``export/``."""
    _register()
    root = tmp_path_factory.mktemp("study")
    (root / "protocol.yaml").write_text(PROTOCOL)
    loaded = load_protocol(root / "protocol.yaml")
    with Store(root / "data") as store:
        for pid in ("P01", "P02"):
            run_session(loaded, store, pid, StandInApparatus(), StandInRespondent(),
                        synthetic=True)
    assert main(["export", "--data", str(root / "data")]) == 0
    return root / "data"


def _tree(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*"))
            if p.is_file()}


def _with(tmp_path: Path, kind: str) -> Path:
    """An --out (or --data) that is in the way in one of several ways."""
    if kind == "file":
        (tmp_path / "out").write_text("my notes")
        return tmp_path / "out"
    if kind == "under-a-file":
        (tmp_path / "f").write_text("x")
        return tmp_path / "f" / "out"
    if kind == "foreign-dir":
        (tmp_path / "out").mkdir()
        (tmp_path / "out" / "thesis.tex").write_text("chapter 1")
        return tmp_path / "out"
    if kind == "symlink":
        (tmp_path / "real").mkdir()
        (tmp_path / "out").symlink_to(tmp_path / "real")
        return tmp_path / "out"
    if kind == "name-too-long":
        return tmp_path / ("x" * 256)  # one more than a file name may have
    raise AssertionError(kind)


@pytest.mark.parametrize("fmt", ["sav", "XLSX", "CSV", "", "csv,parquet", "json", "../csv"])
def test_a_bad_format(fmt, study, tmp_path, capsys):
    assert_refused(["export", "--data", study, "--out", tmp_path / "o", "--format", fmt], capsys,
                   mentions=("--format", "expected csv, parquet, wide, xlsx"))
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind, mentions", [
    ("missing", ("no such data directory",)),
    ("file", ("is a file",)),
    ("empty-dir", ("no study store",)),
    ("an-export", ("no study store",)),
    ("sqlite-is-a-dir", ("cannot read the store",)),
])
def test_a_data_directory_that_is_not_a_study(kind, mentions, study, tmp_path, capsys):
    data = tmp_path / "data"
    if kind == "file":
        data.write_text("x")
    elif kind == "empty-dir":
        data.mkdir()
    elif kind == "an-export":
        shutil.copytree(study / "export", data)
    elif kind == "sqlite-is-a-dir":
        (data / "study.sqlite").mkdir(parents=True)
    assert_refused(["export", "--data", data, "--out", tmp_path / "o"], capsys, mentions=mentions)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind, mentions", [
    ("file", ("is not a directory",)),
    ("under-a-file", ("is a file, so it cannot hold",)),
    ("foreign-dir", ("did not write",)),
    ("symlink", ("is not a directory",)),
    ("name-too-long", ("cannot write the output directory",)),
])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_an_output_in_the_way(kind, mentions, fmt, study, tmp_path, capsys):
    out = _with(tmp_path, kind)
    before = _tree(tmp_path)
    assert_refused(["export", "--data", study, "--out", out, "--format", fmt], capsys,
                   mentions=mentions)
    assert _tree(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


@pytest.mark.parametrize("out", ["data", "data/trajectories", "."])
def test_the_store_itself_is_never_an_output(out, study, capsys, monkeypatch):
    monkeypatch.chdir(study.parent)
    before = _tree(study)
    line = assert_refused(["export", "--data", "data", "--out", out], capsys)
    assert "did not write" in line or "current directory" in line
    assert _tree(study) == before


def _run_without_write_permission(argv: list[str]) -> tuple[int, str]:
    """Run ``main(argv)`` as an unprivileged user: root ignores permission bits.

    A forked child drops to uid ``nobody`` and runs the already imported CLI (the interpreter
    may live where ``nobody`` cannot read, so it is not started again).
    """
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code = 99
        try:
            os.close(read)
            sys.stdout = sys.stderr = os.fdopen(write, "w")
            if os.geteuid() == 0:
                os.setgid(NOBODY)
                os.setuid(NOBODY)
            code = main([str(a) for a in argv])
            sys.stderr.flush()
        except BaseException:
            traceback.print_exc()
            sys.stderr.flush()
        finally:
            os._exit(code)
    os.close(write)
    with os.fdopen(read) as stream:
        err = stream.read()
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), err


@pytest.mark.parametrize("what", ["parent", "out"])
def test_a_read_only_output_directory(what, study):
    """A read-only parent, or a read-only earlier export in a writable parent (its files could not
    be removed after the swap): refused before anything is written."""
    base = Path(tempfile.mkdtemp(prefix="hitl-ro-"))
    try:
        base.chmod(0o755)
        data = base / "data"
        shutil.copytree(study, data, ignore=shutil.ignore_patterns("export"))
        for path in (data, *data.rglob("*")):
            path.chmod(0o777 if path.is_dir() else 0o666)
        parent = base / "outputs"
        parent.mkdir()
        out = parent / "export"
        assert main(["export", "--data", str(data), "--out", str(out)]) == 0
        before = _tree(out)
        locked = parent if what == "parent" else out
        if what == "out":
            parent.chmod(0o777)
        locked.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP
                     | stat.S_IROTH | stat.S_IXOTH)
        code, err = _run_without_write_permission(["export", "--data", data, "--out", out])
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
        assert len(lines[0]) <= MAX_ECHO and "Permission denied" in lines[0], err
        assert _tree(out) == before
        assert [p.name for p in parent.iterdir()] == ["export"]
    finally:
        for path in (base, *base.rglob("*")):
            if path.is_dir() and not path.is_symlink():
                path.chmod(0o755)
        shutil.rmtree(base)


def test_a_missing_data_option_and_a_stray_argument(study, capsys):
    assert_refused(["export"], capsys, mentions=("Missing option '--data'",))
    assert_refused(["export", "--data", study, "extra"], capsys, mentions=("unexpected extra",))
