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
])
def test_bad_specs(tmp_path, text, expected):
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UserInputError, match=expected) as info:
        load_spec(path)
    assert "\n" not in info.value.one_line()


BAD_NEW_FIELDS = [  # (text, the key the line must name, a word of the expected values)
    ("metrics:\n  - name: t\n    label: T\n    source: trials\n    columns: [completion_time_s]\n"
     "    summary: mean_ci\n", ":6: metrics.0.summary", "median_iqr"),
    ("metrics:\n  - name: t\n    label: T\n    source: trials\n    columns: [completion_time_s]\n"
     "    test: kruskal\n", ":6: metrics.0.test", "art_anova"),
    ("completion_time: failed\n", ":1: completion_time", "successful"),
    ("likert_table: sometimes\n", ":1: likert_table", "bool"),
]


@pytest.mark.parametrize("text, key, expected", BAD_NEW_FIELDS)
def test_bad_new_fields_name_file_line_key(tmp_path, text, key, expected):
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UserInputError) as info:
        load_spec(path)
    line = info.value.one_line()
    assert "\n" not in line and f"spec.yaml{key}" in line and expected in line, line


@pytest.mark.parametrize("text, key, expected", BAD_NEW_FIELDS)
def test_bad_new_fields_exit_2_through_the_cli(example_export, tmp_path, capsys, text, key,
                                               expected):
    from tests.analysis.conftest import run_cli

    (tmp_path / "spec.yaml").write_text(text, encoding="utf-8")
    assert run_cli("analyze", "--data", example_export, "--spec", tmp_path / "spec.yaml",
                   "--out", tmp_path / "o", "--include-synthetic") == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith(f"error: {tmp_path / 'spec.yaml'}{key}") and expected in err
    assert not (tmp_path / "o").exists()


def test_new_fields_accept_their_values(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text("completion_time: successful\nlikert_table: true\nmetrics:\n  - name: t\n"
                    "    label: T\n    source: trials\n    columns: [completion_time_s]\n"
                    "    summary: median_iqr\n    test: art_anova\n"
                    "figures:\n  boxplots: [t]\n  bars: null\n", encoding="utf-8")
    spec = load_spec(path)
    assert (spec.completion_time, spec.likert_table) == ("successful", True)
    assert (spec.metric("t").summary, spec.metric("t").test) == ("median_iqr", "art_anova")
    default = AnalysisSpec()
    assert (default.completion_time, default.likert_table) == ("all", False)
    assert {(m.summary, m.test) for m in default.metrics} == {("mean_se", "rm_anova")}
