"""The package's layers, checked on its import graph (docs/architecture.md, "Layers").

Every ``import`` and ``from ... import`` in ``hitl_study/**/*.py`` is read with :mod:`ast`, at
module level and inside functions alike (a lazy import is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hitl_study"

STUDY_FORBIDDEN = ("sim", "control", "devices", "operators", "policy", "perception", "workflows")
OPERATORS_FORBIDDEN = ("workflows", "commands", "cli")
# The command line and the scripts above it: ``python -m hitl_study`` and ``make demo`` drive it.
COMMAND_LINE = ("cli.py", "__main__.py", "demo.py")


def module_name(path: Path, package: Path = PACKAGE) -> str:
    """Dotted name of the module at ``path`` (a package's ``__init__`` names the package)."""
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path, package: Path = PACKAGE) -> set[str]:
    """Every module ``path`` imports, as absolute dotted names (relative imports resolved).

    Parameters
    ----------
    path : Path
        A source file under ``package``.
    package : Path
        The package's directory (``hitl_study/``).

    Returns
    -------
    set of str
        For ``from a.b import c`` both ``a.b`` and ``a.b.c`` (``c`` may be a submodule).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package_parts = module_name(path, package).split(".")
    if path.name != "__init__.py":
        package_parts = package_parts[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package_parts[: len(package_parts) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return found


def sources(subpackage: str | None = None) -> list[Path]:
    root = PACKAGE if subpackage is None else PACKAGE / subpackage
    return sorted(root.rglob("*.py"))


def within(name: str, layers: tuple[str, ...]) -> bool:
    return any(name == f"hitl_study.{layer}" or name.startswith(f"hitl_study.{layer}.")
               for layer in layers)


def on_the_command_line(path: Path) -> bool:
    relative = path.relative_to(PACKAGE)
    return relative.parts[0] == "commands" or str(relative) in COMMAND_LINE


def violations(subpackage: str, forbidden: tuple[str, ...]) -> list[str]:
    return [f"{path.relative_to(PACKAGE.parent)} imports {name}"
            for path in sources(subpackage)
            for name in sorted(imported_modules(path)) if within(name, forbidden)]


def test_the_import_reader_sees_lazy_and_relative_imports(tmp_path: Path) -> None:
    source = tmp_path / "hitl_study" / "study" / "lazy.py"
    source.parent.mkdir(parents=True)
    source.write_text("from . import store\n\ndef f():\n    import hitl_study.sim.scene\n")
    found = imported_modules(source, tmp_path / "hitl_study")
    assert {"hitl_study.study.store", "hitl_study.sim.scene"} <= found
    assert within("hitl_study.sim.scene", ("sim",))
    assert not within("hitl_study.simulation", ("sim",))


def test_study_is_pure() -> None:
    """study/ (protocol, runner, store, export) depends on no simulation, device or model."""
    assert violations("study", STUDY_FORBIDDEN) == []


def test_operators_are_models_of_people() -> None:
    """operators/ does not reach up to the workflows or the command line."""
    assert violations("operators", OPERATORS_FORBIDDEN) == []


@pytest.mark.parametrize("entry", ["commands", "cli"])
def test_only_the_command_line_imports_the_command_line(entry: str) -> None:
    """Below the command line, nothing imports ``hitl_study.commands`` or ``hitl_study.cli``."""
    offenders = [f"{path.relative_to(PACKAGE.parent)} imports {name}"
                 for path in sources() if not on_the_command_line(path)
                 for name in sorted(imported_modules(path)) if within(name, (entry,))]
    assert offenders == []


METHOD_NAMES = ("cartesian", "point_and_go", "hitl_d", "hitl_hgd", "hitl_oracle", "six_dof")


def _compares_a_method_name(node: ast.Compare) -> bool:
    """``x == "hitl_d"``, ``"hitl_hgd" != y``, ``x == HITL_D``: a branch on a method's name."""
    sides = [node.left, *node.comparators]
    if not any(isinstance(op, (ast.Eq, ast.NotEq, ast.In, ast.NotIn)) for op in node.ops):
        return False
    for side in sides:
        if isinstance(side, ast.Constant) and side.value in METHOD_NAMES:
            return True
        if isinstance(side, ast.Name) and side.id in ("HITL_D", "HITL_HGD"):
            return True
        if isinstance(side, (ast.Tuple, ast.List, ast.Set)) and any(
                isinstance(e, ast.Constant) and e.value in METHOD_NAMES for e in side.elts):
            return True
    return False


def test_no_branch_on_a_method_name():
    """Methods differ by composition (their config, source and view), never by ``if name == ...``."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Compare) and _compares_a_method_name(node):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}")
    assert found == []


def test_modules_and_functions_stay_small():
    """Modules under 450 lines; functions under about 60 (65 here) unless the docstring says
    why they are long (docs/architecture.md)."""
    big_modules, long_functions = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        if text.count("\n") > 450:
            big_modules.append(str(path.relative_to(PACKAGE.parent)))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                reason = "long on purpose" in (ast.get_docstring(node) or "").lower()
                if lines > 65 and not reason:
                    long_functions.append(f"{path.relative_to(PACKAGE.parent)}:{node.name} ({lines})")
    assert big_modules == [] and long_functions == []


def test_controllers_touch_no_files() -> None:
    """Controllers only name their checkpoints; the workflow layer finds and loads them."""
    for path in sorted((PACKAGE / "control").glob("*.py")):
        assert "pathlib" not in imported_modules(path), path.name
        assert "hitl_study.policy.checkpoint" not in imported_modules(path), path.name


def test_nothing_below_the_experiments_imports_them():
    """``experiments/`` is workflow-level (docs/architecture.md): only the command line uses it."""
    below = ("types", "registry", "errors", "config", "settings", "constants", "atomic", "sim",
             "control", "devices", "operators", "policy", "perception", "surveys", "analysis",
             "study", "workflows")
    offenders = [f"{path.relative_to(PACKAGE.parent)} imports {name}"
                 for layer in below for path in (sources(layer) if (PACKAGE / layer).is_dir()
                                                 else [PACKAGE / f"{layer}.py"])
                 for name in sorted(imported_modules(path)) if within(name, ("experiments",))]
    assert offenders == []
