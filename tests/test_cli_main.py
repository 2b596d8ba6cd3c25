"""The ``hitl-study`` entry point: a usage error is one message and exit status 2, no traceback."""

from __future__ import annotations

import pytest

from hitl_study.cli import main


@pytest.mark.parametrize("argv, message", [
    (["protocol", "orders", "protocols/quick_demo.yaml"], "Missing option '--participants'"),
    (["validate-participants", "--seeds", "x"], "Invalid value for '--seeds'"),
])
def test_a_usage_error_exits_2_with_click_s_message(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
