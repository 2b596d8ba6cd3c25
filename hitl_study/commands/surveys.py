"""``hitl-study survey``: administer one form at the terminal and write its answers.

``--out x.json`` is the answers file itself, rewritten after every answer (resumable). With
``--out x.csv`` the answers are kept in ``x.csv.partial.json`` while the form is under way, and
``x.csv`` is written (formula-safe) when it is finished.
"""

from __future__ import annotations

import secrets
import sys
from pathlib import Path

import typer
from rich.console import Console

from hitl_study.constants import MAX_SEED
from hitl_study.atomic import check_output_file
from hitl_study.cli import app
from hitl_study.errors import UserInputError


def _parse_options(weighted: bool, option: list[str]) -> dict[str, bool]:
    options: dict[str, bool] = {}
    for text in option:
        name, sep, value = text.partition("=")
        if not sep or value.lower() not in ("true", "false"):
            raise UserInputError(f"--option expects NAME=true or NAME=false, got {text!r}")
        options[name] = value.lower() == "true"
    if weighted:
        options["weighted"] = True
    return options


OUT_SUFFIXES = (".json", ".csv")


def _progress_path(out: Path) -> Path:
    """Where answers are kept while the form is under way."""
    return out if out.suffix.lower() == ".json" else out.with_name(out.name + ".partial.json")


def _check_out(out: Path) -> None:
    if out.suffix.lower() not in OUT_SUFFIXES:
        raise UserInputError(f"--out {str(out)!r}: expected a file ending in .json or .csv "
                             "(answers are written in that format)")
    check_output_file(out, "a .json or .csv file")
    if out.suffix.lower() == ".csv" and out.exists():
        raise UserInputError("this form is already finished; choose another --out", path=out)


def _check_stdin() -> None:
    if sys.stdin is None or sys.stdin.closed:
        raise UserInputError("survey: standard input is closed; the form reads its answers there")


@app.command()
def survey(
    form: str = typer.Argument(..., help="Form name (likert_teleop, nasa_tlx, sus) or a YAML file."),
    out: Path = typer.Option(Path("answers.json"), help="File for answers and scores, .json or "
                             ".csv (the format follows the extension); an unfinished one is "
                             "resumed."),
    seed: int | None = typer.Option(None, min=0, max=MAX_SEED, help="Seed for the comparisons' order and sides "
                                    "(default: the resumed file's, or a random one)."),
    weighted: bool = typer.Option(False, help="NASA-TLX: ask the 15 pairwise comparisons."),
    option: list[str] = typer.Option([], help="A form option, NAME=true|false (repeatable)."),
) -> None:
    """Administer one form (for piloting) and write answers (raw, score, response time) and scores."""
    from hitl_study.csv_safe import write_csv_atomic
    from hitl_study.surveys import FormInterrupted, JsonFileSink, administer, expand_items, load_form
    from hitl_study.surveys.sink import answers_table

    _check_out(out)
    loaded = load_form(form)
    options = _parse_options(weighted, option)
    progress = _progress_path(out)
    if progress.exists():
        stored = JsonFileSink.read(progress)
        if stored.get("finished") and progress == out:
            raise UserInputError("this form is already finished; choose another --out", path=out)
        if stored.get("form") != loaded.name:
            raise UserInputError(f"holds answers to form {stored.get('form')!r}, not "
                                 f"{loaded.name!r}", path=progress)
        if seed is not None and seed != stored.get("seed"):
            raise UserInputError(f"was started with --seed {stored.get('seed')}; resume with it "
                                 "or choose another --out", path=progress)
        if options and options != stored.get("options_given"):
            raise UserInputError(f"was started with options {stored.get('options_given')}; "
                                 "resume with the same ones", path=progress)
        seed, options = stored.get("seed"), stored.get("options_given") or {}
    elif seed is None:
        seed = secrets.randbelow(2**31)
    items = expand_items(loaded, options, seed)
    meta = {"form": loaded.name, "title": loaded.title, "seed": seed, "options_given": options}
    sink = JsonFileSink(progress, items=items, synthetic=False, meta=meta)
    console = Console(highlight=False)
    _check_stdin()
    try:
        scores = administer(loaded, sink, options, seed, console=console, items=items)
    except FormInterrupted as exc:
        if exc.reason == "keyboard_interrupt":
            typer.echo(f"{exc}; answers kept in {progress}; run the same command again to resume",
                       err=True)
            raise typer.Exit(130) from None
        kept = (f"answers kept in {progress}; run the same command again to resume"
                if progress.exists() else "nothing written")
        raise UserInputError(f"survey: {exc}; {kept}") from None
    if progress != out:  # the CSV replaces the answers kept while the form was under way
        write_csv_atomic(answers_table(sink.document), out)
        progress.unlink()
    console.print(" ".join(f"{name}={value:g}" for name, value in scores.items()))
    console.print(f"wrote {out}")
