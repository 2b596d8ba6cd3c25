"""Corpus: bad analysis specs (``hitl-study analyze --spec``), the shipped one with one change.

Each case is a real YAML file: the shipped ``analysis/user_study.yaml`` with one line changed, or
a small file of its own. The error names the spec file (and, for schema errors, the line and key);
nothing is written to ``--out``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.corpus.harness import assert_refused
from tests.corpus.study_tables import write_export

SHIPPED = Path(__file__).resolve().parents[2] / "analysis" / "user_study.yaml"


def _edit(old: str, new: str):
    """The shipped spec with its first ``old`` replaced by ``new`` (which must be there)."""
    def make() -> str:
        text = SHIPPED.read_text(encoding="utf-8")
        assert old in text, old
        return text.replace(old, new, 1)
    return make


def _text(text: str):
    return lambda: text


# (id, spec text, words the error line must hold)
SPEC_CASES = [
    ("unknown-top-key", _edit("alpha: 0.05", "alpha: 0.05\nalfa: 0.01"), (":6: alfa", "unknown key")),
    ("unknown-metric-key", _edit("    better: lower\n    decimals: 1\n  - name: nasa_tlx",
                                 "    better: lower\n    colour: red\n    decimals: 1\n"
                                 "  - name: nasa_tlx"), ("metrics.0.colour", "unknown key")),
    ("unknown-figure-kind", _edit("  radar: true", "  radar: true\n  pie: true"),
     ("figures.pie", "unknown key")),
    ("figure-format-tiff", _edit("formats: [png, svg, pdf]", "formats: [png, tiff]"),
     (":71: figures.formats.1", "'png', 'svg' or 'pdf'")),
    ("figure-format-repeat", _edit("formats: [png, svg, pdf]", "formats: [png, png]"),
     (":71: figures.formats", "'png'] repeats")),
    ("figure-dpi-low", _edit("dpi: 300", "dpi: 5"), (":72: figures.dpi",)),
    ("figure-dpi-text", _edit("dpi: 300", "dpi: high"), ("figures.dpi",)),
    ("figure-width-huge", _edit("width: 7.0", "width: 70"), (":73: figures.width", "12")),
    ("figure-font-size-text", _edit("font_size: 8", "font_size: large"),
     (":74: figures.font_size",)),
    ("palette-unknown-name", _edit("palette: okabe_ito", "palette: viridis"),
     (":75: figures.palette", "okabe_ito, tableau_colorblind10", "'viridis'")),
    ("palette-colour-word", _edit("palette: okabe_ito", "palette: ['#E69F00', red]"),
     (":75: figures.palette", "#rrggbb", "'red'")),
    ("palette-colour-repeat", _edit("palette: okabe_ito", "palette: ['#E69F00', '#e69f00']"),
     (":75: figures.palette", "repeats")),
    ("palette-empty", _edit("palette: okabe_ito", "palette: []"), (":75: figures.palette",)),
    ("error-bars-ci99", _edit("error_bars: sd", "error_bars: ci99"),
     (":79: figures.error_bars", "'ci95'")),
    ("boxplot-unknown-metric", _edit("boxplots: [completion_time, nasa_tlx]",
                                     "boxplots: [completion_time, heart_rate]"),
     ("heart_rate",)),
    ("bars-unknown-metric", _edit("bars: mode_switches", "bars: gaze"), ("gaze",)),
    ("alpha-zero", _edit("alpha: 0.05", "alpha: 0"), ("alpha",)),
    ("alpha-one", _edit("alpha: 0.05", "alpha: 1.5"), ("alpha",)),
    ("alpha-text", _edit("alpha: 0.05", "alpha: five percent"), ("alpha",)),
    ("alpha-inf", _edit("alpha: 0.05", "alpha: .inf"), ("alpha",)),
    ("alpha-nan", _edit("alpha: 0.05", "alpha: .nan"), ("alpha",)),
    ("correction-fdr", _edit("correction: holm", "correction: fdr"), ("correction",)),
    ("focal-is-baseline", _edit("focal: hitl_d", "focal: cartesian"), ("focal",)),
    ("mark-blink", _edit("mark: bold", "mark: blink"), ("baselines.0.mark",)),
    ("marks-repeat", _edit("mark: underline", "mark: bold"), ("own mark",)),
    ("baselines-repeat", _edit("method: cartesian, mark", "method: point_and_go, mark"),
     ("baselines must be unique",)),
    ("baselines-empty", _edit("""baselines:                    # focal significantly better than ... -> mark
  - {method: point_and_go, mark: bold}
  - {method: cartesian, mark: underline}""", "baselines: []"), ("baseline",)),
    ("method-no-label", _edit("{id: cartesian, label: Cartesian}", "{id: cartesian}"),
     ("methods.0.label", "missing")),
    ("method-empty-id", _edit("{id: cartesian, label: Cartesian}", "{id: '', label: Cartesian}"),
     ("methods.0.id",)),
    ("tasks-not-a-list", _edit("""tasks:
  - {id: unstack, label: Unstack Cubes}""", """tasks: unstack
  - {id: unstack, label: Unstack Cubes}"""), ("spec.yaml",)),
    ("metric-source-sensors", _edit("source: trials", "source: sensors"),
     ("metrics.0.source",)),
    ("metric-trials-without-columns", _edit("columns: [completion_time_s]", "columns: []"),
     ("needs 'columns'",)),
    ("metric-scores-without-form", _edit("    form: nasa_tlx\n", ""), ("needs 'form'",)),
    ("metric-name-spaces", _edit("name: completion_time", "name: completion time"),
     ("metrics.0.name",)),
    ("metric-names-repeat", _edit("name: resets", "name: nasa_tlx"), ("unique",)),
    ("metric-better-sideways", _edit("better: lower", "better: sideways"),
     ("metrics.0.better",)),
    ("metric-decimals-9", _edit("decimals: 1", "decimals: 9"), ("metrics.0.decimals",)),
    ("metric-decimals-negative", _edit("decimals: 1", "decimals: -1"), ("metrics.0.decimals",)),
    ("metric-table-text", _edit("table: false", "table: sometimes"), ("metrics.3.table",)),
    ("likert-min-above-max", _edit("  min: 1\n  max: 7", "  min: 7\n  max: 1"),
     ("min (7.0) must be below max",)),
    ("likert-items-not-list", _edit("items: [Confidence, Easier, Independence, Intuitive, "
                                    "Precision, Predictable, Undo]", "items: {Confidence: 1}"),
     ("likert.items",)),
    ("wilcoxon-method-fast", _edit("method: asymptotic", "method: fast"),
     ("wilcoxon.method",)),
    ("wilcoxon-zero-drop", _edit("zero_method: wilcox", "zero_method: drop"),
     ("wilcoxon.zero_method",)),
    ("wilcoxon-correction-text", _edit("correction: true", "correction: maybe"),
     ("wilcoxon.correction",)),
    ("success-decimals-text", _edit("  decimals: 1\nlikert:", "  decimals: one\nlikert:"),
     ("success.decimals",)),
    ("duplicate-key", _edit("alpha: 0.05", "alpha: 0.05\nalpha: 0.01"), ("duplicate key",)),
    ("tab-indent", _edit("  dpi: 300", "\tdpi: 300"), ("not valid YAML",)),
    ("bad-yaml", _text("title: [unclosed\n"), ("not valid YAML",)),
    ("top-level-list", _text("- alpha: 0.05\n"), ("mapping",)),
    ("top-level-scalar", _text("just text\n"), ("mapping",)),
    ("empty-file", _text(""), ("empty",)),
    ("comments-only", _text("# nothing here\n"), ("empty",)),
    ("focal-not-in-data", _text("focal: teleporter\n"), ("focal", "teleporter")),
    ("baseline-not-in-data", _text("baselines: [{method: joystick, mark: bold}]\n"),
     ("baselines", "joystick")),
    ("python-tag", _text("title: !!python/object/apply:os.system [echo hi]\n"),
     ("spec.yaml",)),
]


@pytest.mark.parametrize("case_id, make, mentions", SPEC_CASES, ids=[c[0] for c in SPEC_CASES])
def test_bad_spec(tmp_path, capsys, case_id, make, mentions):
    export = write_export(tmp_path / "export")
    spec = tmp_path / "spec.yaml"
    spec.write_text(make(), encoding="utf-8")
    out = tmp_path / "out"
    line = assert_refused(["analyze", "--data", export, "--spec", spec, "--out", out], capsys,
                          mentions=mentions)
    if case_id not in {"focal-not-in-data", "baseline-not-in-data"}:  # spec fine, data lacks it
        assert str(spec) in line
    assert not out.exists()


@pytest.mark.parametrize("case_id", ["missing", "directory", "binary", "latin-1"])
def test_unreadable_spec(tmp_path, capsys, case_id):
    export = write_export(tmp_path / "export")
    spec = tmp_path / "spec.yaml"
    if case_id == "directory":
        spec.mkdir()
    elif case_id == "binary":
        spec.write_bytes(bytes(range(256)))
    elif case_id == "latin-1":
        spec.write_bytes("title: Caf\xe9\n".encode("latin-1"))
    assert_refused(["analyze", "--data", export, "--spec", spec, "--out", tmp_path / "out"],
                   capsys, mentions=(str(spec),))


# specs that are valid YAML and schema but do not fit the data: refused by the data's file and line
DATA_CASES = [
    ("metric-sums-ids", "metrics: [{name: x, label: X, source: trials, columns: [participant]}]\n"
     "figures: {boxplots: [x], bars: null}\n", ("trials.csv:2: participant", "value 'P01'",
                                               "expected a finite number")),
    ("metric-sums-timestamps", "metrics: [{name: x, label: X, source: trials, columns: "
     "[started_at]}]\nfigures: {boxplots: [x], bars: null}\n", ("started_at", "finite number")),
    ("success-is-a-time", "success: {column: completion_time_s}\n",
     ("completion_time_s", "value 180", "expected 0 or 1")),
    ("success-is-a-method", "success: {column: method}\n", ("method", "expected 0 or 1")),
]
SPEC_CASES_MORE = [
    ("figure-formats-empty", "figures: {formats: []}\n", ("figures.formats", "at least 1")),
    ("methods-repeat-id", "methods: [{id: hitl_d, label: A}, {id: hitl_d, label: B}]\n",
     ("each id must be unique",)),
    ("methods-repeat-label", "methods: [{id: hitl_d, label: A}, {id: cartesian, label: A}]\n",
     ("each label must be unique",)),
    ("tasks-repeat-id", "tasks: [{id: unstack, label: A}, {id: unstack, label: B}]\n",
     ("tasks: each id must be unique",)),
    ("likert-no-items", "likert: {items: []}\n", ("likert.items", "at least 1")),
]


@pytest.mark.parametrize("case_id, text, mentions", DATA_CASES + SPEC_CASES_MORE,
                         ids=[c[0] for c in DATA_CASES + SPEC_CASES_MORE])
def test_spec_that_does_not_fit(tmp_path, capsys, case_id, text, mentions):
    export = write_export(tmp_path / "export")
    spec = tmp_path / "spec.yaml"
    spec.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert_refused(["analyze", "--data", export, "--spec", spec, "--out", out], capsys,
                   mentions=mentions)
    assert not out.exists()
