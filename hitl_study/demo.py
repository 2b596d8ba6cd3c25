"""``make demo``: pilot the quick-demo protocol end to end, then export and analyse it.

Runs simulated sessions into a fresh ``demo_output/data``, exports the tidy tables and writes the
analysis (table, figures, report) to ``demo_output/analysis``, printing where the report is.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

from rich.console import Console

from hitl_study.cli import main as cli

ROOT = Path(__file__).resolve().parent.parent
PROTOCOL = ROOT / "protocols" / "quick_demo.yaml"
PARTICIPANTS = 4


def run(out: Path = Path("demo_output")) -> int:
    console = Console()
    started = time.perf_counter()
    if out.exists():
        shutil.rmtree(out)
    data = out / "data"
    steps = [
        ["protocol", "validate", str(PROTOCOL)],
        ["protocol", "orders", str(PROTOCOL), "--participants", str(PARTICIPANTS)],
        *[["run", str(PROTOCOL), "--participant", f"D{k:02d}", "--data", str(data), "--input",
           "standin"] for k in range(1, PARTICIPANTS + 1)],
        ["export", "--data", str(data)],
        ["analyze", "--data", str(data / "export"), "--out", str(out / "analysis")],
    ]
    for args in steps:
        console.rule(f"hitl-study {' '.join(args)}")
        code = cli(args)
        if code != 0:
            console.print(f"[red]step failed with exit status {code}[/red]")
            return code
    console.print(f"\nreport: {(out / 'analysis' / 'report.html').resolve()}")
    console.print(f"done in {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(run())
