"""The store owns its SQL: no statement, and no ``sqlite3``, anywhere else in the package (issue #18)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "hitl_study"

#: The only modules that may talk to SQLite.
STORE_MODULES = {
    "study/store.py",
    "study/store_file.py",
    "study/store_queries.py",
    "study/store_records.py",
    "experiments/store.py",  # the results of generalization experiments (docs/experiments.md)
}

SQL_CALLS = {"execute", "executemany", "executescript"}


def _sql_uses(source: str) -> list[str]:
    """``line: what`` for each SQL statement call and each mention of ``sqlite3`` in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and node.func.attr in SQL_CALLS:
            found.append(f"{node.lineno}: .{node.func.attr}(")
        elif isinstance(node, ast.Import) and any(a.name.split(".")[0] == "sqlite3" for a in node.names):
            found.append(f"{node.lineno}: import sqlite3")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "sqlite3":
            found.append(f"{node.lineno}: from sqlite3 import")
        elif isinstance(node, ast.Name) and node.id == "sqlite3":
            found.append(f"{node.lineno}: sqlite3")
    return sorted(found, key=lambda f: int(f.split(":")[0]))


def test_the_scan_sees_sql():
    # the scan itself must see what it forbids, or the test below passes on anything
    text = "import sqlite3\nstore.db.execute('SELECT 1')\nc.executemany(q, rows)\nsqlite3.Row\n"
    assert [f.split(": ")[1] for f in _sql_uses(text)] == [
        "import sqlite3", ".execute(", ".executemany(", "sqlite3"]


def test_the_store_modules_exist():
    assert all((PACKAGE / name).is_file() for name in STORE_MODULES)


def test_no_sql_outside_the_store_modules():
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        name = path.relative_to(PACKAGE).as_posix()
        if name not in STORE_MODULES and (uses := _sql_uses(path.read_text(encoding="utf-8"))):
            offenders[name] = uses
    assert offenders == {}, "SQL belongs in a store (hitl_study/study/store*.py, hitl_study/experiments/store.py): " + repr(offenders)
