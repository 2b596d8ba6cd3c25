"""Analysis specs: the shipped YAML is the built-in default; bad specs are one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from hitl_study.analysis.spec import AnalysisSpec, load_spec
from hitl_study.errors import UserInputError

SHIPPED = Path(__file__).resolve().parents[2] / "analysis" / "user_study.yaml"


def test_shipped_spec_is_the_default():
    spec = load_spec(SHIPPED)
    assert spec == AnalysisSpec()
    assert spec.focal == "hitl_d" and spec.alpha == 0.05
    assert [(b.method, b.mark) for b in spec.baselines] == [("point_and_go", "bold"),
                                                           ("cartesian", "underline")]
    assert spec.method_label("point_and_go") == "Point-and-Go"
    figures = spec.figures  # journal-ready by default; SD bars as the thesis draws them
    assert figures.formats == ("png", "svg", "pdf") and figures.error_bars == "sd"
    assert (figures.dpi, figures.width, figures.font_size, figures.palette) == (
        300, 7.0, 8.0, "okabe_ito")
    assert figures.time_trials == "all"
    assert spec.method_label("unknown_id") == "unknown_id"


@pytest.mark.parametrize("text, expected", [
    ("alpha: 0.05\nfocal: hitl_d\nbogus: 1\n", r"spec.yaml:3: bogus: unknown key"),
    ("alpha: 1.5\n", r"spec.yaml:1: alpha:"),
    ("focal: cartesian\n", r"cannot also be a baseline"),
    ("figures:\n  bars: not_a_metric\n", r"not in metrics"),
    ("metrics:\n  - name: x\n    label: X\n    source: scores\n", r"needs 'form' and 'scale'"),
    ("alpha: [0.05\n", r"spec.yaml:\d+: not valid YAML"),
    ("likert:\n  min: 7\n  max: 1\n", r"must be below max"),
    ("figures:\n  dpi: 300\n  palette: viridis\n", r"spec.yaml:3: figures.palette: .*okabe_ito"),
    ("figures:\n  palette: ['#000000', '#00000G']\n", r"spec.yaml:2: figures.palette: .*'#00000G'"),
    ("figures:\n  error_bars: ci99\n", r"spec.yaml:2: figures.error_bars: .*'ci95'"),
    ("figures:\n  width: 1\n", r"spec.yaml:2: figures.width: .*2.5"),
    ("figures:\n  formats: [pdf, pdf]\n", r"spec.yaml:2: figures.formats: .*each format once"),
    ("figures:\n  time_trials: failed\n", r"spec.yaml:2: figures.time_trials: .*'successful'"),
])
def test_bad_specs(tmp_path, text, expected):
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UserInputError, match=expected) as info:
        load_spec(path)
    assert "\n" not in info.value.one_line()
