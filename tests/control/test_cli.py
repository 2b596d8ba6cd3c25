"""``hitl-study controllers`` through typer's CliRunner."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from hitl_study.cli import app


def test_controllers_table_lists_modes_and_parameters():
    result = CliRunner().invoke(app, ["controllers"])
    assert result.exit_code == 0, result.output
    for text in ("cartesian", "point_and_go", "shared_orientation", "0: translation",
                 "1: orientation", "keep_flat_kp = 3", "twist_dead_zone = 0.5", "gain = 1.432"):
        assert text in result.output


def test_controllers_json():
    result = CliRunner().invoke(app, ["controllers", "--json"])
    assert result.exit_code == 0
    rows = {r["name"]: r for r in json.loads(result.output)}
    assert rows["point_and_go"]["modes"] == ["point_and_go", "orient"]
    caps = next(p for p in rows["cartesian"]["parameters"] if p["name"] == "linear_cap")
    assert caps["default"] == [0.05, 0.05, 0.08]
