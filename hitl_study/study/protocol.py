"""The protocol model: what a within-subject study runs, validated from YAML.

A protocol names its methods (controllers with parameters), tasks, trials, timing, block order,
forms and counterbalancing. :func:`load_protocol` validates the schema and checks every controller,
task and form name against its registry, with errors that name the file, line and key.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, Strict, field_validator, model_validator

from hitl_study.config import StrictModel, line_of, read_yaml, validate_document
from hitl_study.constants import ALL_TASKS
from hitl_study.errors import UserInputError, echo
from hitl_study.registry import CONTROLLERS, FORMS, TASKS

BLOCK_ORDERS = ("method-major", "task-major")
SCHEMES = ("balanced-latin-square", "random", "fixed")

from hitl_study.constants import MAX_SEED  # noqa: E402  (re-exported: protocol seeds)
#: The default ``participant_id_pattern``: pseudonyms such as ``P01`` (docs/study.md).
DEFAULT_PARTICIPANT_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"

# Numbers from YAML: no strings or booleans for numbers, no infinities, sane ranges (a trial of
# ``.inf`` seconds, or ``control_hz: 1e-300``, would never end).
Seed = Annotated[int, Strict(), Field(ge=0, le=MAX_SEED)]
Name = Annotated[str, Field(min_length=1, max_length=128)]
#: Text shown to the participant on a screen of its own, with a "ready" step.
Instructions = Annotated[str, Field(min_length=1, max_length=10_000)]


def _finite(default: float, *, gt: float | None = None, ge: float | None = None,
             le: float) -> Any:
    return Field(default, gt=gt, ge=ge, le=le, allow_inf_nan=False, strict=True)


class MethodSpec(StrictModel):
    """One control method: a registered controller and its parameters.

    ``name`` is the method's identifier in the data (defaults to the controller name), so one
    controller can appear twice with different parameters under two names.
    """

    controller: Name
    name: Name | None = None
    label: Name | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    instructions: Instructions | None = None

    @property
    def id(self) -> str:
        return self.name or self.controller


class TaskSpec(StrictModel):
    """One task: a registered task, its parameters and the layout seed of each trial.

    ``seeds`` gives one layout seed per trial, the same for every participant (the thesis sets the
    scene up identically for everyone); when omitted, trial ``k`` (1-based) uses seed ``k - 1``.
    ``view`` overrides fields of the task's default view in the PyBullet window
    (:class:`hitl_study.view.GuiView`; checked by :mod:`hitl_study.study.preflight`).
    ``instructions`` are shown to the participant before every block of the task.
    """

    task: Name
    name: Name | None = None
    label: Name | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    view: dict[str, Any] = Field(default_factory=dict)
    instructions: Instructions | None = None
    seeds: list[Seed] | None = Field(None, min_length=1, max_length=1000)

    @property
    def id(self) -> str:
        return self.name or self.task


class FormRef(StrictModel):
    """A form given at a point of the session, with its options (``weighted: true`` for TLX)."""

    form: Annotated[str, Field(min_length=1, max_length=1000)]
    options: dict[str, Any] = Field(default_factory=dict)


def _name_as_ref(value: Any) -> Any:
    """A bare form name is shorthand for the form without options."""
    return {"form": value} if isinstance(value, str) else value


class FormSchedule(StrictModel):
    after_block: list[FormRef] = Field(default_factory=list)
    after_method: list[FormRef] = Field(default_factory=list)

    @field_validator("after_block", "after_method", mode="before")
    @classmethod
    def _names_as_refs(cls, value: Any) -> Any:
        # A bare name is shorthand for a form without options.
        if isinstance(value, list):
            return [_name_as_ref(v) for v in value]
        return value


class Counterbalancing(StrictModel):
    scheme: Literal["balanced-latin-square", "random", "fixed"] = "balanced-latin-square"
    seed: Seed = 0


class Protocol(StrictModel):
    """A study protocol (the YAML file's schema).

    Attributes
    ----------
    study : str
        Study identifier, written into every exported row.
    methods, tasks : list
        The within-subject conditions and the tasks each is used on.
    trials_per_block : int
        Trials of each method x task pair.
    familiarization_s : float
        Free practice with each method before its first block (seconds; 0 skips it).
    trial_timeout_s : float
        A trial still running then is a failure recorded with time = timeout and flagged.
    block_order : {"method-major", "task-major"}
        ``method-major``: each method through all tasks (the thesis' design); ``task-major``: each
        task through all methods. Tasks keep their listed order; methods follow the participant's
        counterbalanced order.
    forms : FormSchedule
        Forms after each method x task block and after each method.
    participant_form : FormRef, optional
        Asked once, when the participant is registered (``demographics``).
    end_forms : list of FormRef
        Asked once, after the last block (``method_ranking``).
    counterbalancing : Counterbalancing
        Order of methods across participants.
    control_hz : float
        Control rate of the trial loop; completion time is counted in control ticks.
    seed : int
        Seeds every session's draws together with the participant id.
    focal : str, optional
        The method the analysis compares with the others (``analyze --protocol``); default: the
        first shared-control method (docs/analysis.md, "Spec from the protocol").
    participant_id_pattern : str
        Regular expression every participant id must match in full (after NFKC normalisation;
        at most 64 characters in any case).
    """

    study: Name
    description: Annotated[str, Field(max_length=10_000)] = ""
    methods: list[MethodSpec] = Field(min_length=1, max_length=16)
    tasks: list[TaskSpec] = Field(min_length=1, max_length=32)
    trials_per_block: int = Field(3, ge=1, le=1000, strict=True)
    familiarization_s: float = _finite(60.0, ge=0, le=3600)
    trial_timeout_s: float = _finite(180.0, gt=0, le=3600)
    block_order: Literal["method-major", "task-major"] = "method-major"
    forms: FormSchedule = Field(default_factory=FormSchedule)
    participant_form: FormRef | None = None
    end_forms: list[FormRef] = Field(default_factory=list)
    counterbalancing: Counterbalancing = Field(default_factory=Counterbalancing)
    control_hz: float = _finite(30.0, ge=1, le=1000)
    seed: Seed = 0
    focal: Name | None = None
    participant_id_pattern: Annotated[str, Field(min_length=1, max_length=500)] = (
        DEFAULT_PARTICIPANT_ID_PATTERN)

    @field_validator("participant_id_pattern")
    @classmethod
    def _compiles(cls, pattern: str) -> str:
        try:
            re.compile(pattern)
        except re.error as exc:
            raise ValueError(f"not a regular expression ({exc})") from None
        return pattern

    @field_validator("focal")
    @classmethod
    def _focal_is_a_method(cls, focal: str | None, info: Any) -> str | None:
        methods = [m.id for m in info.data.get("methods") or []]
        if focal is not None and methods and focal not in methods:
            raise ValueError(f"focal {focal!r} is not a method of this protocol (methods: "
                             f"{', '.join(methods)})")
        return focal

    @field_validator("participant_form", mode="before")
    @classmethod
    def _form_as_ref(cls, value: Any) -> Any:
        return _name_as_ref(value)

    @field_validator("end_forms", mode="before")
    @classmethod
    def _forms_as_refs(cls, value: Any) -> Any:
        return [_name_as_ref(v) for v in value] if isinstance(value, list) else value

    @model_validator(mode="after")
    def _check_ids(self) -> "Protocol":
        for kind, ids in (("method", [m.id for m in self.methods]), ("task", [t.id for t in self.tasks])):
            duplicates = sorted({i for i in ids if ids.count(i) > 1})
            if duplicates:
                raise ValueError(f"duplicate {kind} names {duplicates}: give each a distinct 'name'")
            if ALL_TASKS in ids:
                raise ValueError(f"{ALL_TASKS!r} is reserved and cannot name a {kind}")
        for task in self.tasks:
            if task.seeds is not None and len(task.seeds) != self.trials_per_block:
                raise ValueError(
                    f"task {task.id!r} lists {len(task.seeds)} seeds for {self.trials_per_block} trials"
                )
        return self

    def method(self, method_id: str) -> MethodSpec:
        return next(m for m in self.methods if m.id == method_id)

    def task(self, task_id: str) -> TaskSpec:
        return next(t for t in self.tasks if t.id == task_id)

    def trial_seed(self, task_id: str, trial: int) -> int:
        """Layout seed of ``trial`` (1-based) of ``task_id``."""
        spec = self.task(task_id)
        return spec.seeds[trial - 1] if spec.seeds is not None else trial - 1


@dataclass(frozen=True)
class LoadedProtocol:
    """A validated protocol with where it came from (hash and path go into session provenance)."""

    protocol: Protocol
    path: Path
    sha256: str


def form_source(name: str, base_dir: Path | None) -> str:
    """What :func:`~hitl_study.surveys.load_form` takes for a protocol's form ``name``.

    A YAML file name is looked up in the protocol's folder ``base_dir`` first, then as given; any
    other name is a registered form's.
    """
    if base_dir is not None and Path(name).suffix in (".yaml", ".yml"):
        candidate = base_dir / name
        if candidate.exists():
            return str(candidate)
    return name


def session_form_refs(protocol: Protocol) -> list[tuple[FormRef, tuple]]:
    """Every form a protocol schedules, with its place in the YAML document (for errors)."""
    refs = [(ref, ("forms", when, i)) for when in ("after_block", "after_method")
            for i, ref in enumerate(getattr(protocol.forms, when))]
    if protocol.participant_form is not None:
        refs.append((protocol.participant_form, ("participant_form",)))
    refs += [(ref, ("end_forms", i)) for i, ref in enumerate(protocol.end_forms)]
    return refs


def _check_names(document: Any, protocol: Protocol, path: Path) -> None:
    checks = []
    for i, method in enumerate(protocol.methods):
        checks.append((CONTROLLERS, method.controller, ("methods", i, "controller")))
    for i, task in enumerate(protocol.tasks):
        checks.append((TASKS, task.task, ("tasks", i, "task")))
    for ref, loc in session_form_refs(protocol):
        checks.append((FORMS, ref.form, loc))
    for registry, name, loc in checks:
        if name in registry:
            continue
        if registry is FORMS and Path(name).suffix in (".yaml", ".yml"):
            if Path(form_source(name, path.parent)).exists():
                continue
        known = ", ".join(registry.names()) or "none registered"
        hint = registry.missing_extra_hint()
        raise UserInputError(
            f"{registry.kind} {echo(name)} is not available: {hint}" if hint else
            f"unknown {registry.kind} {echo(name)} (known: {known})",
            path=path,
            line=line_of(document, loc),
            key=".".join(str(p) for p in loc),
        )


def read_protocol(path: str | Path, check_names: bool = True) -> tuple[Any, LoadedProtocol]:
    """:func:`load_protocol`, also returning the located YAML document (for errors' lines)."""
    path = Path(path)
    document = read_yaml(path)
    protocol = validate_document(document, Protocol, path)
    if check_names:
        _check_names(document, protocol, path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return document, LoadedProtocol(protocol=protocol, path=path.resolve(), sha256=digest)


def load_protocol(path: str | Path, check_names: bool = True) -> LoadedProtocol:
    """Read and validate a protocol YAML file (schema and names).

    Commands check a protocol once, fully, with
    :func:`hitl_study.study.preflight.validate_protocol`; this reads a checked one again.

    Parameters
    ----------
    path : str or Path
        The protocol file.
    check_names : bool
        Check controller, task and form names against their registries.

    Returns
    -------
    LoadedProtocol
        ``protocol`` (the model), ``path`` and ``sha256`` of the file's bytes.

    Raises
    ------
    UserInputError
        With file, line and key for any schema violation or unknown name.
    """
    return read_protocol(path, check_names)[1]
