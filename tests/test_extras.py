"""A command that needs an extra which is not installed says so in one line, exit status 2."""

import subprocess
import sys
from pathlib import Path

import pytest

# importing a blocked module raises ModuleNotFoundError, as when it is not installed
BLOCK = """\
import sys
from pathlib import Path


class Absent:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {modules!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)


sys.meta_path.insert(0, Absent())
"""
BLOCKED = BLOCK + """\
from hitl_study.cli import main
sys.exit(main({argv!r}))
"""
EXTRA_MODULES = ("pybullet", "rtbdata", "trimesh", "fast_simplification", "torch", "diffusers",
                 "zarr", "fpsample", "pygame", "ray")


@pytest.mark.parametrize("module, extra, argv", [
    ("pybullet", "sim", ["tasks", "preview", "unstack", "--out", "{tmp}/p.png"]),
    ("zarr", "policy", ["synthetic-demos", "{tmp}/demos.zarr"]),
    ("ray", "ray", ["validate-participants", "--seeds", "1", "--tasks", "screwdriver",
                    "--backend", "ray", "--out", "{tmp}/rows.json"]),
])
def test_a_missing_extra_is_named_in_one_line(tmp_path, module, extra, argv):
    argv = [a.format(tmp=tmp_path) for a in argv]
    result = subprocess.run([sys.executable, "-c", BLOCKED.format(modules=(module,), argv=argv)],
                            capture_output=True, text=True, timeout=120)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert lines == [f"error: {module} is not installed: this needs the '{extra}' extra, "
                     f"pip install 'hitl_study[{extra}]'"]
    assert list(tmp_path.iterdir()) == []


def test_the_core_commands_run_without_the_extras(tmp_path):
    """A study's analysis needs none of the extras (the core install)."""
    code = (BLOCK.format(modules=EXTRA_MODULES) +
            "from hitl_study.analysis.example import write_example_study\n"
            "from hitl_study.cli import main\n"
            f"write_example_study({str(tmp_path / 'export')!r})\n"
            f"sys.exit(main(['analyze', '--data', {str(tmp_path / 'export')!r}, "
            f"'--out', {str(tmp_path / 'out')!r}, '--include-synthetic']))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "results.json").is_file()


def test_a_protocol_naming_a_built_in_task_says_which_extra_it_needs(tmp_path):
    protocol = Path(__file__).resolve().parents[1] / "protocols" / "quick_demo.yaml"
    argv = ["protocol", "validate", str(protocol)]
    result = subprocess.run([sys.executable, "-c", BLOCKED.format(modules=("pybullet",), argv=argv)],
                            capture_output=True, text=True, timeout=120)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith(f"error: {protocol}:"), lines
    assert lines[0].endswith("is not available: pybullet is not installed: this needs the 'sim' "
                             "extra, pip install 'hitl_study[sim]'"), lines


def test_validate_participants_without_the_simulator_names_the_extra(tmp_path):
    argv = ["validate-participants", "--seeds", "1", "--tasks", "screwdriver", "--out",
            str(tmp_path / "rows.json")]
    result = subprocess.run([sys.executable, "-c", BLOCKED.format(modules=("pybullet",), argv=argv)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        "error: pybullet is not installed: this needs the 'sim' extra, pip install 'hitl_study[sim]'"]
    assert list(tmp_path.iterdir()) == []
