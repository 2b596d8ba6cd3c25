"""The ``hitl-study`` entry point: a usage error is one message and exit status 2, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hitl_study.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv, message", [
    (["protocol", "orders", "protocols/quick_demo.yaml"], "Missing option '--participants'"),
    (["validate-participants", "--seeds", "x"], "Invalid value for '--seeds'"),
])
def test_a_usage_error_exits_2_with_click_s_message(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


# In a fresh interpreter: which commands each command module registers, imported one at a time.
REGISTERED = """
import json, typer
from hitl_study.cli import COMMAND_MODULES, _import_command_module, app
owner = {}
for module in COMMAND_MODULES:
    _import_command_module(module)
    for name, command in typer.main.get_group(app).commands.items():
        owner.setdefault(name, (module, hasattr(command, "list_commands")))
print(json.dumps([(name, module, group) for name, (module, group) in owner.items()]))
"""


def test_the_lazy_command_table_names_every_command_its_module_and_the_help_order():
    from hitl_study.cli import COMMANDS

    done = subprocess.run([sys.executable, "-c", REGISTERED], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True)
    registered = json.loads(done.stdout.splitlines()[-1])
    # typer's order with every module imported up front: the commands, then the groups
    eager_order = ([(n, m) for n, m, group in registered if not group]
                   + [(n, m) for n, m, group in registered if group])
    assert list(COMMANDS.items()) == eager_order


def test_a_command_imports_its_module_alone():
    code = ("import contextlib, io, sys\nfrom hitl_study.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['protocol', '--help']) == 0\n"
            "print(sorted(m for m in sys.modules if m.startswith('hitl_study.commands.')))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.splitlines()[-1] == "['hitl_study.commands.study']"


@pytest.mark.parametrize("only", [["--only", "nope"], ["--only", "analysis,nope"],
                                  ["--only", "sim", "--only", "nope"]])
def test_bench_refuses_an_unknown_section_before_measuring(tmp_path, capsys, only):
    out = tmp_path / "bench.json"
    assert main(["bench", *only, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --only 'nope': expected one of analysis, sim, policy, trials, demos, study"]
    assert not out.exists()
