"""``make demo``: pilot the quick-demo protocol end to end with simulated participants.

Trains small HITL-D policies for the protocol's tasks when none are present (one scripted
demonstration each, a short training budget), simulates the sessions into a fresh
``demo_output/data``, exports the tidy tables and writes the analysis (table, figures, report) to
``demo_output/analysis``, printing where the report is.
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
PARTICIPANTS = 2
# small policies: a demo shows the pipeline, `hitl-study train-all` trains the study's policies
DEMO_TRAINING = ["--episodes", "1", "--frames", "128", "--time-budget-s", "30", "--no-held-out"]


def run(out: Path = Path("demo_output")) -> int:
    console = Console()
    started = time.perf_counter()
    if out.exists():
        shutil.rmtree(out)
    data = out / "data"
    from hitl_study.study.protocol import load_protocol

    tasks = ",".join(t.task for t in load_protocol(PROTOCOL).protocol.tasks)
    steps = [
        # the policies are trained below; `simulate` then checks the protocol with them
        ["protocol", "validate", "--skip-checkpoints", str(PROTOCOL)],
        ["protocol", "orders", str(PROTOCOL), "--participants", str(PARTICIPANTS)],
        ["train-all", "--tasks", tasks, "--out", str(ROOT / "policies"), *DEMO_TRAINING],
        ["simulate", str(PROTOCOL), "--participants", str(PARTICIPANTS), "--data", str(data),
         "--jobs", "2"],
        ["export", "--data", str(data)],
        # simulated participants: analysed only when asked for, and the report says so
        ["analyze", "--data", str(data / "export"), "--out", str(out / "analysis"),
         "--include-synthetic"],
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
