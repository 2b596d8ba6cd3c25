"""The walkthrough notebook runs top to bottom on a small synthetic export, in the venv's kernel."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from hitl_study.analysis.example import write_example_study

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "analysis_walkthrough.ipynb"


def _text(nb) -> str:
    parts = []
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            parts.append(output.get("text", ""))
            parts.extend(str(v) for k, v in output.get("data", {}).items() if k.startswith("text/"))
    return "\n".join(parts)


def test_notebook_executes(tmp_path, monkeypatch):
    data = write_example_study(tmp_path / "export", n_participants=6, seed=1)
    monkeypatch.setenv("HITL_STUDY_DATA", str(data))
    monkeypatch.setenv("HITL_STUDY_INCLUDE_SYNTHETIC", "1")  # the example study is simulated
    monkeypatch.setenv("HITL_STUDY_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # "python3" is ipykernel's native spec: jupyter_client starts it with this interpreter
    NotebookClient(nb, kernel_name="python3", timeout=180,
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = _text(nb)
    assert f"kernel python: {sys.executable}" in text
    assert "F(" in text and "ε = ." in text
    assert any("image/svg+xml" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert (tmp_path / "out" / "report.html").exists()
    counts = re.findall(r"^(\d+) trials;", text, flags=re.M)  # the loading cell's line
    assert counts == ["162"], (counts, text[:2000])  # 6 x 3 x 3 x 3 trials
