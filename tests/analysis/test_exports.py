"""``analyze`` on real exports (``hitl-study export``, CSV and parquet) of a store, and what it does
with synthetic participants: left out unless asked for, and then said in a banner with counts."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from hitl_study import constants as C
from hitl_study.cli import main
from hitl_study.study.protocol import load_protocol
from hitl_study.study.runner import run_session
from hitl_study.study.standin import StandInApparatus, StandInRespondent
from hitl_study.study.store import Store
from tests.analysis.conftest import read_results, write_spec
from tests.study.conftest import register_stand_in_names

METHODS = ("an_alpha", "an_beta", "an_gamma")
TASK_IDS = ("an_reach", "an_place")
PROTOCOL = f"""\
study: analysis_export
methods:
{''.join(f'  - controller: {m}{chr(10)}' for m in METHODS)}tasks:
{''.join(f'  - task: {t}{chr(10)}' for t in TASK_IDS)}trials_per_block: 2
familiarization_s: 1
trial_timeout_s: 20
forms:
  after_block: [likert_teleop]
  after_method: [sus]
"""


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory):
    """Exports of three stand-in sessions, P01 then marked real (a stand-in session is always
    flagged synthetic, and a real one needs a person), S02 and S03 left synthetic."""
    register_stand_in_names(METHODS, TASK_IDS)
    root = tmp_path_factory.mktemp("analysis_export")
    (root / "protocol.yaml").write_text(PROTOCOL)
    loaded = load_protocol(root / "protocol.yaml")
    with Store(root / "data") as store:
        for pid in ("P01", "S02", "S03"):
            run_session(loaded, store, pid, StandInApparatus(), StandInRespondent(),
                        synthetic=True)
    for fmt in ("csv", "parquet"):
        assert main(["export", "--data", str(root / "data"), "--format", fmt, "--out",
                     str(root / fmt)]) == 0
        for table in ("trials", "scores"):
            path = root / fmt / f"{table}.{fmt}"
            frame = pd.read_csv(path) if fmt == "csv" else pd.read_parquet(path)
            assert frame[C.SYNTHETIC].eq(1).all()
            frame.loc[frame[C.PARTICIPANT] == "P01", C.SYNTHETIC] = 0
            frame.to_csv(path, index=False) if fmt == "csv" else frame.to_parquet(path, index=False)
    spec = write_spec(root / "spec.yaml", focal="an_gamma", methods=[], tasks=[],
                      baselines=[{"method": "an_alpha", "mark": "bold"},
                                 {"method": "an_beta", "mark": "underline"}],
                      figures={"formats": ["svg"], "dpi": 30, "boxplots": ["completion_time"],
                               "bars": None, "radar": False})
    return root, spec


def _analyze(root, spec, fmt, out, *flags) -> int:
    return main(["analyze", "--data", str(root / fmt), "--spec", str(spec), "--out", str(out),
                 *flags])


def _numbers(results: dict) -> dict:
    keys = ("n_participants", "synthetic", "anova", "posthoc", "cochran", "mcnemar",
            "success_overall", "friedman", "wilcoxon", "table", "dropped")
    return json.loads(json.dumps({k: results[k] for k in keys}))


def test_parquet_and_csv_exports_give_the_same_results(store_dir, tmp_path):
    root, spec = store_dir
    for fmt in ("csv", "parquet"):
        assert _analyze(root, spec, fmt, tmp_path / fmt, "--include-synthetic") == 0
    csv, parquet = (read_results(tmp_path / fmt) for fmt in ("csv", "parquet"))
    assert csv["n_participants"] == 3 and csv["anova"]["completion_time"]["n"] == 3
    assert _numbers(parquet) == _numbers(csv)
    assert any(path.endswith("trials.parquet") for path in parquet["provenance"]["inputs"])


def test_synthetic_participants_are_left_out_by_default(store_dir, tmp_path, capsys):
    root, spec = store_dir
    assert _analyze(root, spec, "csv", tmp_path / "out") == 0
    err = capsys.readouterr().err
    results = read_results(tmp_path / "out")
    assert results["n_participants"] == 1 and results["participants"] == ["P01"]
    assert results["synthetic"] == {"real": 1, "synthetic": 0, "participants": [], "total": 1}
    assert ("left out 2 synthetic (simulated) participant(s): S02, S03; --include-synthetic "
            "analyses them") in results["notes"]
    assert "left out 2 synthetic" in err and "SYNTHETIC DATA" not in err
    for name in ("report.html", "table.md", "results.md"):
        assert "SYNTHETIC DATA" not in (tmp_path / "out" / name).read_text(encoding="utf-8")


def test_included_synthetic_participants_get_a_banner(store_dir, tmp_path, capsys):
    root, spec = store_dir
    assert _analyze(root, spec, "parquet", tmp_path / "out", "--include-synthetic") == 0
    banner = ("SYNTHETIC DATA: 2 of 3 participants are synthetic (simulated: S02, S03); 1 real.")
    assert banner in capsys.readouterr().err
    report = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert f'<p class="banner" role="alert">{banner}' in report
    assert report.index("SYNTHETIC DATA") < report.index("<h2>Results table</h2>")
    table = (tmp_path / "out" / "table.md").read_text(encoding="utf-8")
    assert table.startswith(f"> **{banner}")
    assert banner in (tmp_path / "out" / "results.md").read_text(encoding="utf-8")
    assert "SYNTHETIC DATA: 2 of 3" in (tmp_path / "out" / "table.tex").read_text(encoding="utf-8")
