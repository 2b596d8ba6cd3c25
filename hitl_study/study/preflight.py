"""Check a protocol completely before a session exists: the one check ``protocol validate``,
``run`` and ``simulate`` make at the edge.

:func:`~hitl_study.study.protocol.load_protocol` checks the schema and the names. This module also
builds what a session would build later, so that nothing fails once data is being recorded:

- every method's controller config, with all its parameters (name, type, range, cross-field rules);
- every task's parameters, against the task's typed signature, and its view override;
- every form (a form file named by path is read and checked) and its options, the participant
  form and the end forms included (each asked once; a ranking of the methods needs two);
- the files a controller loads (the checkpoints of the policy methods, for each task).

Errors name the protocol file, the line and the key (docs/study.md, "Checks before a session").
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hitl_study.config import check_parameters
from hitl_study.config import placed as _at
from hitl_study.errors import UserInputError
from hitl_study.registry import TASKS, controller_config
from hitl_study.settings import build_settings
from hitl_study.view import GuiView
from hitl_study.study.apparatus import CheckpointFiles
from hitl_study.study.protocol import (
    LoadedProtocol,
    Protocol,
    form_source,
    read_protocol,
    session_form_refs,
)


def check_methods(document: Any, protocol: Protocol, path: Path,
                  checkpoints: CheckpointFiles | None) -> None:
    """Build every method's controller config; with ``checkpoints``, check the files it loads."""
    tasks = list(dict.fromkeys(t.task for t in protocol.tasks))
    for i, method in enumerate(protocol.methods):
        try:
            controller_type, config = controller_config(method.controller, method.params)
            for task in tasks if checkpoints is not None else ():
                request = controller_type.checkpoint_request(config, task)
                if request is not None:
                    checkpoints.check(request)
        except UserInputError as exc:
            raise _at(exc, document, path, ("methods", i, "params")) from None


def check_tasks(document: Any, protocol: Protocol, path: Path) -> None:
    """Check every task's parameters against its registered factory's signature, and its view."""
    for i, task in enumerate(protocol.tasks):
        try:
            check_parameters(TASKS.get(task.task), task.params, f"task {task.task!r}")
        except UserInputError as exc:
            raise _at(exc, document, path, ("tasks", i, "params")) from None
        try:
            build_settings(GuiView, task.view)
        except UserInputError as exc:
            raise _at(exc, document, path, ("tasks", i, "view")) from None


def check_forms(document: Any, protocol: Protocol, path: Path) -> None:
    """Load every scheduled form (its own file's errors name that file) and check its options.

    The participant form and the end forms are stored once per session (method and task
    ``all``): one form cannot be both, or twice an end form. A ranking of the methods needs two.
    """
    from hitl_study.surveys import expand_items, load_form, resolve_options

    methods = [(m.id, m.label or m.id) for m in protocol.methods]
    once: set[str] = set()
    for ref, loc in session_form_refs(protocol):
        form = load_form(form_source(ref.form, path.parent))
        try:
            resolve_options(form, ref.options)
        except UserInputError as exc:
            raise _at(exc, document, path, loc + ("options",) if ref.options else loc) from None
        try:
            items = expand_items(form, ref.options, 0, methods=methods)
        except UserInputError as exc:  # a method name a ranking cannot store: the form's place
            raise _at(UserInputError(exc.message), document, path, loc) from None
        if len(methods) < 2 and any(getattr(it.item, "choices_from", None) for it in items):
            raise _at(UserInputError(f"form {ref.form!r} ranks the methods: the protocol has "
                                     "one"), document, path, loc)
        if loc[0] in ("participant_form", "end_forms"):
            if ref.form in once:
                raise _at(UserInputError(f"form {ref.form!r} is already asked once per session "
                                         "(participant_form or end_forms)"), document, path, loc)
            once.add(ref.form)


def validate_protocol(path: str | Path, *, checkpoints: CheckpointFiles | None) -> LoadedProtocol:
    """Check a protocol file completely, before anything is written.

    Parameters
    ----------
    path : str or Path
        The protocol YAML file.
    checkpoints : CheckpointFiles or None
        Finds and reads the checkpoints the policy methods load
        (:class:`~hitl_study.workflows.checkpoints.PolicyCheckpoints`); None checks none
        (``protocol validate --skip-checkpoints``, to check a protocol before its policies are
        trained, and apparatus that load no files).

    Returns
    -------
    LoadedProtocol

    Raises
    ------
    UserInputError
        The first problem, naming the file, line and key.
    """
    document, loaded = read_protocol(path)
    path = Path(path)
    check_methods(document, loaded.protocol, path, checkpoints)
    check_tasks(document, loaded.protocol, path)
    check_forms(document, loaded.protocol, path)
    return loaded
