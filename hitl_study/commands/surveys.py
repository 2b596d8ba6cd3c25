"""``hitl-study survey``: administer one form at the terminal and write its answers as JSON."""

from __future__ import annotations

import secrets
from pathlib import Path

import typer
from rich.console import Console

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


@app.command()
def survey(
    form: str = typer.Argument(..., help="Form name (likert_teleop, nasa_tlx, sus) or a YAML file."),
    out: Path = typer.Option(Path("answers.json"), help="JSON file for answers and scores; "
                             "an unfinished one is resumed."),
    seed: int | None = typer.Option(None, help="Seed for the comparisons' order and sides "
                                    "(default: the resumed file's, or a random one)."),
    weighted: bool = typer.Option(False, help="NASA-TLX: ask the 15 pairwise comparisons."),
    option: list[str] = typer.Option([], help="A form option, NAME=true|false (repeatable)."),
) -> None:
    """Administer one form (for piloting) and write answers (raw, score, response time) and scores."""
    from hitl_study.surveys import FormInterrupted, JsonFileSink, administer, expand_items, load_form

    loaded = load_form(form)
    options = _parse_options(weighted, option)
    if out.exists():
        stored = JsonFileSink.read(out)
        if stored.get("finished"):
            raise UserInputError("this form is already finished; choose another --out", path=out)
        if stored.get("form") != loaded.name:
            raise UserInputError(f"holds answers to form {stored.get('form')!r}, not "
                                 f"{loaded.name!r}", path=out)
        if seed is not None and seed != stored.get("seed"):
            raise UserInputError(f"was started with --seed {stored.get('seed')}; resume with it "
                                 "or choose another --out", path=out)
        if options and options != stored.get("options_given"):
            raise UserInputError(f"was started with options {stored.get('options_given')}; "
                                 "resume with the same ones", path=out)
        seed, options = stored.get("seed"), stored.get("options_given") or {}
    elif seed is None:
        seed = secrets.randbelow(2**31)
    items = expand_items(loaded, options, seed)
    meta = {"form": loaded.name, "title": loaded.title, "seed": seed, "options_given": options}
    sink = JsonFileSink(out, items=items, synthetic=False, meta=meta)
    console = Console(highlight=False)
    try:
        scores = administer(loaded, sink, options, seed, console=console, items=items)
    except FormInterrupted as exc:
        typer.echo(f"{exc}; answers kept in {out}; run the same command again to resume", err=True)
        raise typer.Exit(130 if exc.reason == "keyboard_interrupt" else 1) from None
    console.print(" ".join(f"{name}={value:g}" for name, value in scores.items()))
    console.print(f"wrote {out}")
