"""The protocol model: what a within-subject study runs, validated from YAML.

A protocol names its methods (controllers with parameters), tasks, trials, timing, block order,
forms and counterbalancing. :func:`load_protocol` validates the schema and checks every controller,
task and form name against its registry, with errors that name the file, line and key.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from hitl_study.config import StrictModel, _line_of, read_yaml, validate_document
from hitl_study.constants import ALL_TASKS
from hitl_study.errors import UserInputError
from hitl_study.registry import CONTROLLERS, FORMS, TASKS

BLOCK_ORDERS = ("method-major", "task-major")
SCHEMES = ("balanced-latin-square", "random", "fixed")


class MethodSpec(StrictModel):
    """One control method: a registered controller and its parameters.

    ``name`` is the method's identifier in the data (defaults to the controller name), so one
    controller can appear twice with different parameters under two names.
    """

    controller: str
    name: str | None = None
    label: str | None = None
    params: dict[str, Any] = Field(default_factory=dict)

    @property
    def id(self) -> str:
        return self.name or self.controller


class TaskSpec(StrictModel):
    """One task: a registered task, its parameters and the layout seed of each trial.

    ``seeds`` gives one layout seed per trial, the same for every participant (the thesis sets the
    scene up identically for everyone); when omitted, trial ``k`` (1-based) uses seed ``k - 1``.
    """

    task: str
    name: str | None = None
    label: str | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    seeds: list[int] | None = None

    @property
    def id(self) -> str:
        return self.name or self.task


class FormRef(StrictModel):
    """A form given at a point of the session, with its options (``weighted: true`` for TLX)."""

    form: str
    options: dict[str, Any] = Field(default_factory=dict)


class FormSchedule(StrictModel):
    after_block: list[FormRef] = Field(default_factory=list)
    after_method: list[FormRef] = Field(default_factory=list)

    @field_validator("after_block", "after_method", mode="before")
    @classmethod
    def _names_as_refs(cls, value: Any) -> Any:
        # A bare name is shorthand for a form without options.
        if isinstance(value, list):
            return [{"form": v} if isinstance(v, str) else v for v in value]
        return value


class Counterbalancing(StrictModel):
    scheme: Literal["balanced-latin-square", "random", "fixed"] = "balanced-latin-square"
    seed: int = 0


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
    counterbalancing : Counterbalancing
        Order of methods across participants.
    control_hz : float
        Control rate of the trial loop; completion time is counted in control ticks.
    """

    study: str = Field(min_length=1)
    description: str = ""
    methods: list[MethodSpec] = Field(min_length=1)
    tasks: list[TaskSpec] = Field(min_length=1)
    trials_per_block: int = Field(3, ge=1)
    familiarization_s: float = Field(60.0, ge=0)
    trial_timeout_s: float = Field(180.0, gt=0)
    block_order: Literal["method-major", "task-major"] = "method-major"
    forms: FormSchedule = Field(default_factory=FormSchedule)
    counterbalancing: Counterbalancing = Field(default_factory=Counterbalancing)
    control_hz: float = Field(30.0, gt=0)
    seed: int = 0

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


def _check_names(document: Any, protocol: Protocol, path: Path) -> None:
    checks = []
    for i, method in enumerate(protocol.methods):
        checks.append((CONTROLLERS, method.controller, ("methods", i, "controller")))
    for i, task in enumerate(protocol.tasks):
        checks.append((TASKS, task.task, ("tasks", i, "task")))
    for when in ("after_block", "after_method"):
        for i, ref in enumerate(getattr(protocol.forms, when)):
            checks.append((FORMS, ref.form, ("forms", when, i)))
    for registry, name, loc in checks:
        if name in registry:
            continue
        if registry is FORMS and Path(name).suffix in (".yaml", ".yml"):
            if (path.parent / name).exists() or Path(name).exists():
                continue
        known = ", ".join(registry.names()) or "none registered"
        raise UserInputError(
            f"unknown {registry.kind} {name!r} (known: {known})",
            path=path,
            line=_line_of(document, loc),
            key=".".join(str(p) for p in loc),
        )


def load_protocol(path: str | Path, check_names: bool = True) -> LoadedProtocol:
    """Read and validate a protocol YAML file.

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
    path = Path(path)
    document = read_yaml(path)
    protocol = validate_document(document, Protocol, path)
    if check_names:
        _check_names(document, protocol, path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return LoadedProtocol(protocol=protocol, path=path.resolve(), sha256=digest)
