"""Hostile YAML in every kind of file the project reads: protocols, forms, analysis specs and
policy configs. Each is one line, exit 2, quickly (the loader caps size, depth and alias
expansion before anything expands them)."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import pytest

from tests.corpus.harness import assert_refused


def bomb(levels: int = 9, width: int = 9) -> str:
    """A "billion laughs" document: ``width ** levels`` strings from a few hundred bytes."""
    lines = [f"a0: &a0 [{', '.join(['lol'] * width)}]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + f"\nbomb: *a{levels - 1}\n"


def merge_bomb() -> str:
    """Merge keys (``<<``) that nest: each level merges the one below under new keys."""
    lines = ["l0: &l0 {" + ", ".join(f"k{j}: {j}" for j in range(9)) + "}"]
    for i in range(1, 9):
        lines.append(f"l{i}: &l{i} {{" + ", ".join(f"m{j}: *l{i - 1}" for j in range(9)) + "}")
    return "\n".join(lines) + "\nbomb: {<<: *l8}\n"


DOCUMENTS = {
    "9x9 alias bomb": (bomb(), "aliases are expanded"),
    "7x9 alias bomb": (bomb(7), "aliases are expanded"),
    "20x3 alias bomb": (bomb(20, 3), "aliases are expanded"),
    "merge-key bomb": (merge_bomb(), "aliases are expanded"),
    "deep sequences": ("a: " + "[" * 500 + "]" * 500 + "\n", "nested deeper"),
    "deep mappings": ("a: " + "{b: " * 200 + "1" + "}" * 200 + "\n", "nested deeper"),
    "deep block mappings": ("".join("  " * i + f"k{i}:\n" for i in range(100)) + "  " * 100 + "x\n",
                            "nested deeper"),
    "two documents": ("a: 1\n---\nb: 2\n", "not valid YAML"),
    "python object tag": ("a: !!python/object/apply:os.system [echo pwned]\n", "not valid YAML"),
    "python name tag": ("a: !!python/name:os.abort\n", "not valid YAML"),
    "unknown local tag": ("a: !include other.yaml\n", "not valid YAML"),
    "sequence key": ("? [a, b]\n: 1\n", "mapping key"),
    "mapping key": ("? {a: 1}\n: 1\n", "mapping key"),
    "undefined alias": ("a: *nowhere\n", "not valid YAML"),
    "tab indentation": ("a:\n\tb: 1\n", "not valid YAML"),
    "unclosed flow": ("a: {b: 1\n", "not valid YAML"),
    "bad indentation": ("a: 1\n  b: 2\n", "not valid YAML"),
    "control character": ("a: \x07bell\n", "not valid YAML"),
    "duplicate key": ("a: 1\na: 2\n", "duplicate key 'a'"),
    "scalar document": ("42\n", "mapping"),
    "list document": ("- 1\n- 2\n", "mapping"),
    "empty": ("", "file is empty"),
    "whitespace only": ("   \n\n", "file is empty"),
    "null document": ("~\n", "file is empty"),
}

# kind -> (argv with {path}, file name)
KINDS = {
    "protocol": (["protocol", "validate", "{path}"], "protocol.yaml"),
    "form": (["survey", "{path}", "--out", "{dir}/answers.json"], "form.yaml"),
    "analysis spec": (["analyze", "--spec", "{path}", "--data", "{dir}/nodata", "--out", "{dir}/out"],
                      "spec.yaml"),
    "policy config": (["train", "{path}", "--demos", "{dir}/none.zarr", "--out", "{dir}/p.pt"],
                      "policy.yaml"),
}


def _argv(kind: str, path: Path) -> list[str]:
    template, _ = KINDS[kind]
    return [a.format(path=path, dir=path.parent) for a in template]


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("case", sorted(DOCUMENTS))
def test_hostile_yaml_is_one_line_without_expanding_it(kind, case, tmp_path, capsys):
    text, words = DOCUMENTS[case]
    path = tmp_path / KINDS[kind][1]
    path.write_text(text, encoding="utf-8")
    assert_refused(_argv(kind, path), capsys, mentions=(str(path), words), stdin="")
    tracemalloc.start()  # again, with the command's modules imported: the load itself
    assert_refused(_argv(kind, path), capsys, mentions=(str(path), words), stdin="")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6  # memory, not time (load-independent); an expanded bomb needs gigabytes
    assert not (tmp_path / "out").exists() and not (tmp_path / "answers.json").exists()


BYTES = {
    "latin-1 bytes": b"title: caf\xe9\n",
    "NUL bytes": b"title: a\x00b\n",
    "binary": bytes(range(256)) * 8,
    "UTF-16": "title: x\n".encode("utf-16"),
    "gzip": b"\x1f\x8b\x08\x00" + b"\x00" * 40,
}


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("case", sorted(BYTES))
def test_bytes_that_are_not_yaml_text(kind, case, tmp_path, capsys):
    path = tmp_path / KINDS[kind][1]
    path.write_bytes(BYTES[case])
    assert_refused(_argv(kind, path), capsys, mentions=(str(path),), stdin="")


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_directory_and_a_missing_file(kind, tmp_path, capsys):
    path = tmp_path / KINDS[kind][1]
    missing = "nor an existing config file" if kind == "policy config" else "no such file"
    assert_refused(_argv(kind, path), capsys, mentions=(missing,), stdin="")
    path.mkdir()
    assert_refused(_argv(kind, path), capsys, mentions=("is a directory",), stdin="")


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_a_huge_file_and_a_huge_value(kind, tmp_path, capsys):
    path = tmp_path / KINDS[kind][1]
    path.write_text("a: " + "x" * 2_500_000 + "\n")
    assert_refused(_argv(kind, path), capsys, mentions=("bytes",), stdin="")
    path.write_text("title: 1\n" + "k" * 500_000 + ": 1\n")
    line = assert_refused(_argv(kind, path), capsys, stdin="")
    assert len(line) < 400


@pytest.mark.parametrize("case", ["9x9 alias bomb", "deep sequences", "python object tag",
                                  "list document", "duplicate key", "empty"])
def test_run_refuses_a_hostile_gamepad_mapping_before_the_store(case, tmp_path, capsys):
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text("study: s\nmethods: [{controller: cartesian}]\ntasks: [{task: unstack}]\n")
    mapping = tmp_path / "pad.yaml"
    text, words = DOCUMENTS[case]
    mapping.write_text(text)
    data = tmp_path / "data"
    assert_refused(["run", protocol, "--participant", "P01", "--data", data, "--input", "gamepad",
                    "--mapping", mapping], capsys, mentions=(str(mapping), words))
    assert not data.exists()


def test_a_crlf_protocol_still_loads(tmp_path, capsys):
    from tests.corpus.harness import run_cli

    path = tmp_path / "protocol.yaml"
    path.write_bytes(b"study: crlf\r\nmethods: [{controller: cartesian}]\r\ntasks: [{task: unstack}]\r\n")
    outcome = run_cli(["protocol", "validate", path], capsys)
    assert outcome.code == 0, outcome.err
