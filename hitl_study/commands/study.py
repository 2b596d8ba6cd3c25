"""Study commands: ``protocol validate``, ``protocol orders``, ``run``, ``export``, ``sessions``."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from hitl_study.cli import app
from hitl_study.errors import UserInputError
from hitl_study.types import SessionStatus
from hitl_study.workflows.session import INPUTS

protocol_app = typer.Typer(help="Check protocols and show counterbalanced orders.", no_args_is_help=True)
app.add_typer(protocol_app, name="protocol")

DATA_OPTION = typer.Option(..., "--data", help="Study data directory (created when missing).")


@protocol_app.command("validate")
def protocol_validate(
    files: list[Path] = typer.Argument(..., help="Protocol YAML files."),
    skip_checkpoints: bool = typer.Option(
        False, "--skip-checkpoints", help="Do not read the policy checkpoints (not trained yet)."),
) -> None:
    """Validate protocol files: schema, names, every parameter, form and checkpoint."""
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.workflows.checkpoints import PolicyCheckpoints

    checkpoints = None if skip_checkpoints else PolicyCheckpoints()
    for path in files:
        loaded = validate_protocol(path, checkpoints=checkpoints)
        p = loaded.protocol
        typer.echo(
            f"{path}: ok ({p.study}: {len(p.methods)} methods x {len(p.tasks)} tasks x "
            f"{p.trials_per_block} trials, {p.counterbalancing.scheme})"
        )


@protocol_app.command("orders")
def protocol_orders(
    file: Path = typer.Argument(..., help="Protocol YAML file."),
    participants: int = typer.Option(..., "--participants", min=1, help="Number of participants."),
    fmt: str = typer.Option("table", "--format", help="table or json."),
) -> None:
    """Each participant's method order (participant k takes counterbalancing slot k-1)."""
    from hitl_study.study.counterbalance import method_order
    from hitl_study.study.protocol import load_protocol

    if fmt not in ("table", "json"):
        raise UserInputError(f"--format {fmt!r}: expected table or json")
    p = load_protocol(file).protocol
    methods = [m.id for m in p.methods]
    orders = [
        {"participant": k + 1, "order": method_order(methods, p.counterbalancing.scheme, k,
                                                     p.counterbalancing.seed)[0]}
        for k in range(participants)
    ]
    if fmt == "json":
        typer.echo(json.dumps(orders))
        return
    table = Table(title=f"{p.study}: method orders ({p.counterbalancing.scheme})")
    table.add_column("participant", justify="right")
    for i in range(len(methods)):
        table.add_column(f"{i + 1}")
    for row in orders:
        table.add_row(str(row["participant"]), *row["order"])
    Console().print(table)


@app.command("run")
def run(
    protocol: Path = typer.Argument(..., help="Protocol YAML file."),
    participant: str = typer.Option(..., "--participant", help="Pseudonymous participant id."),
    data: Path = DATA_OPTION,
    resume: bool = typer.Option(False, "--resume", help="Continue this participant's unfinished session."),
    input_: str | None = typer.Option(
        None, "--input",
        help=f"Required, one of {', '.join(INPUTS)}: keyboard (PyBullet window), gamepad (pygame), "
             "or standin (the core's deterministic stand-in: a synthetic participant)."),
    gui: bool = typer.Option(False, "--gui", help="Open the PyBullet viewer (keyboard/gamepad input)."),
    debug_view: bool = typer.Option(
        False, "--debug-view", help="Keep PyBullet's debug panels open in the viewer."),
    realtime_probe: bool = typer.Option(
        True, "--realtime-probe/--no-realtime-probe",
        help="Keyboard/gamepad: refuse a machine that cannot hold real time (a short run first)."),
    mapping: str = typer.Option("extreme3d", "--mapping", help="Gamepad mapping name or YAML file."),
    skip_familiarization: bool = typer.Option(False, help="Skip familiarization (piloting)."),
    tick_sleep_s: float = typer.Option(0.0, help="Stand-in only: seconds to sleep per tick."),
) -> None:
    """Run (or resume) one participant's session.

    With --input keyboard or gamepad the session runs in real time and the experimenter drives
    it from a console in this terminal: Enter starts each trial; single keys s success, f failure,
    r required reset, q requested reset, p pause/resume, k skip familiarization, a abort (asks to
    confirm); forms are answered here. PyBullet's own output goes to DATA/logs/pybullet.log
    (docs/live_sessions.md).
    """
    from hitl_study.atomic import check_output_dir
    from hitl_study.study.participant_id import check_participant_id
    from hitl_study.study.preflight import validate_protocol
    from hitl_study.workflows.checkpoints import PolicyCheckpoints
    from hitl_study.workflows.session import live_output, run_participant

    if input_ is None:  # never a silent stand-in: it would write a synthetic participant
        raise UserInputError(f"run: Missing option '--input': choose {', '.join(INPUTS)}")
    if input_ not in INPUTS:
        raise UserInputError(f"--input {input_!r}: expected {', '.join(INPUTS)}")
    if input_ == "keyboard" and not gui:
        raise UserInputError("--input keyboard reads the PyBullet window's keys: add --gui")
    check_output_dir(data)
    console = Console(stderr=True)
    # everything checked before the store is opened; PyBullet prints from its import on
    with live_output(data, input_, gui) as terminal:
        loaded = validate_protocol(protocol, checkpoints=PolicyCheckpoints())
        participant = check_participant_id(
            participant, loaded.protocol.participant_id_pattern,
            warn=lambda line: typer.echo(f"warning: {line}", err=True))
        summary = run_participant(loaded, data, participant, input_, gui=gui, mapping=mapping,
                                  resume=resume, skip_familiarization=skip_familiarization,
                                  tick_sleep_s=tick_sleep_s, debug_view=debug_view,
                                  terminal=terminal, probe=realtime_probe,
                                  progress=lambda line: console.print(line))
    console.print(f"participant {participant}: session {summary.status}"
                  f"{' (resumed)' if summary.resumed else ''}, {summary.trials_run} trials run")
    if summary.status != SessionStatus.COMPLETED:
        raise typer.Exit(3)


@app.command("export")
def export(
    data: Path = DATA_OPTION,
    out: Path = typer.Option(None, "--out", help="Output directory (default DATA/export); "
                             "replaced as a whole, so new, empty or an earlier export."),
    fmt: str = typer.Option("csv", "--format", help="csv or parquet (tidy tables), wide (one "
                            "row per participant, for JASP/SPSS/R) or xlsx (the tidy tables as "
                            "sheets; the xlsx extra)."),
) -> None:
    """Write tidy tables (trials, answers, scores, sessions, methods) and a data dictionary.

    The output directory is replaced as a whole when every file is written (docs/study.md).
    """
    from hitl_study.study.export import export_study

    written = export_study(data, out, fmt)
    for name, rows in written["rows"].items():
        typer.echo(f"{name}: {rows} rows -> {written[name]}")
    typer.echo(f"data dictionary -> {written['data_dictionary']}")


@app.command("withdraw")
def withdraw(
    data: Path = DATA_OPTION,
    participant: str = typer.Option(..., "--participant", help="Participant id to withdraw."),
) -> None:
    """Withdraw an unfinished session: its data stays, its counterbalancing slot is offered again."""
    from hitl_study.study.store import Store

    with Store.existing(data) as store:
        store.claim(participant)  # not while a process runs this participant
        session = store.session_for(participant)
        if session is None:
            raise UserInputError(f"participant {participant!r} has no session in {data}")
        if session.status == SessionStatus.COMPLETED:
            raise UserInputError(f"participant {participant!r} has completed: nothing to withdraw")
        store.set_session_status(session.id, SessionStatus.WITHDRAWN,
                                 note="withdrawn by the experimenter")
    typer.echo(f"participant {participant}: withdrawn (slot {session.slot} is free again)")


def _recorded_protocol(sessions, data_dir: Path) -> "object | None":
    """The protocol the latest session started with, when its file is still there unchanged."""
    from hitl_study.study.protocol import load_protocol

    from hitl_study.portable import REPOSITORY

    for session in reversed(sessions):
        recorded = session.provenance.get("protocol_path", "")
        # recorded portably: relative to the data directory or the repository, else a file name
        candidates = [root / recorded for root in (data_dir, REPOSITORY, Path.cwd())] if recorded else []
        path = next((c for c in candidates if c.is_file()), None)
        if path is not None:
            try:
                loaded = load_protocol(path, check_names=False)
            except UserInputError:
                return None
            return loaded if loaded.sha256 == session.provenance.get("protocol_sha256") else None
    return None


@app.command("status")
def status(
    data: Path = typer.Option(..., "--data", help="Study data directory."),
    protocol: Path = typer.Option(None, "--protocol",
                                  help="Protocol YAML (default: the file the latest session used, if unchanged)."),
) -> None:
    """Which participants finished, which counterbalancing slots are used, and which slot is next."""
    from hitl_study.study.counterbalance import method_order
    from hitl_study.study.protocol import load_protocol
    from hitl_study.study.store import Store

    with Store.existing(data) as store:
        sessions, trials, next_slot = store.sessions(), store.completed_trial_counts(), store.next_slot()
        study = store.get_meta("study") or "?"
    loaded = load_protocol(protocol, check_names=False) if protocol is not None else _recorded_protocol(sessions, data)
    p = None if loaded is None else loaded.protocol
    planned = "?" if p is None else str(len(p.methods) * len(p.tasks) * p.trials_per_block)
    table = Table(title=f"{study}: {len(sessions)} sessions in {data}")
    for column in ("participant", "status", "synthetic", "slot", "row", "method order", "trials"):
        table.add_column(column, justify="right" if column in ("slot", "row", "trials") else "left")
    for s in sessions:
        table.add_row(s.participant, s.status, "yes" if s.synthetic else "no", str(s.slot),
                      str(s.counterbalance_row), ", ".join(s.method_order),
                      f"{trials.get(s.id, 0)}/{planned}")
    console = Console()
    console.print(table)
    done = sorted(s.slot for s in sessions if s.status == SessionStatus.COMPLETED)
    held = sorted(s.slot for s in sessions
                  if s.status in (SessionStatus.RUNNING, SessionStatus.INTERRUPTED))
    console.print(f"completed: {len(done)} participants, slots {done or 'none'}; "
                  f"unfinished (slot held): {held or 'none'}")
    nxt = f"next new participant takes slot {next_slot}"
    if p is not None:
        order, row = method_order([m.id for m in p.methods], p.counterbalancing.scheme, next_slot,
                                  p.counterbalancing.seed)
        nxt += f" (row {row}: {', '.join(order)})"
    console.print(nxt)
