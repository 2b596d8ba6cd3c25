"""``train-all`` options and the four-method protocol, through the CLI."""

from __future__ import annotations

from pathlib import Path

from hitl_study.cli import main
from hitl_study.study.counterbalance import balanced_latin_square

PROTOCOL = Path(__file__).resolve().parents[2] / "protocols" / "four_methods.yaml"


def test_four_methods_protocol_validates_and_orders_a_4_row_square(capsys):
    # the policies are not trained here: the checkpoints are checked in tests/corpus
    assert main(["protocol", "validate", "--skip-checkpoints", str(PROTOCOL)]) == 0
    assert "4 methods x 3 tasks x 3 trials" in capsys.readouterr().out
    assert main(["protocol", "orders", str(PROTOCOL), "--participants", "8"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if "hitl_hgd" in line]
    assert len(rows) == 8
    square = balanced_latin_square(4)
    assert len(square) == 4  # even n: n rows, each method once per position
    assert all(sorted(col) == [0, 1, 2, 3] for col in zip(*square))


def test_bad_extra_layouts_is_one_line_exit_2(tmp_path, capsys):
    assert main(["train-all", "--out", str(tmp_path), "--extra-layouts", "1,x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--extra-layouts" in err


def test_unknown_method_is_one_line_exit_2(tmp_path, capsys):
    assert main(["train-all", "--out", str(tmp_path), "--methods", "hitl_x"]) == 2
    assert "--methods" in capsys.readouterr().err
