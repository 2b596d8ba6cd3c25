"""An analysis spec from a study protocol: methods, tasks, the focal method and its baselines.

``analyze --protocol FILE`` takes from the protocol the methods (ids, labels, order), the tasks
(plus the ``all`` row of forms given per method), the title (the study id), the focal method and
the baselines. A spec file given as well overrides every key it sets itself; keys it leaves out
come from the protocol, and the rest from the built-in defaults (docs/analysis.md, "Spec from the
protocol").

The focal method is the protocol's ``focal:`` when set, else the first method whose registered
controller is a shared-control one: its ``has_assistance`` class attribute is true (the
controllers' own declaration, :class:`hitl_study.control.base.Controller`), never its name.
"""

from __future__ import annotations

from pathlib import Path

from hitl_study import constants as C
from hitl_study.analysis.io import StudyTables
from hitl_study.analysis.spec import AnalysisSpec
from hitl_study.config import line_of, read_yaml, validate_document
from hitl_study.errors import UserInputError, echo
from hitl_study.study.protocol import Protocol, load_protocol

#: Marks given to derived baselines, in order (as the thesis: bold = vs the nearest method).
MARKS = ("bold", "underline", "italic")


def is_shared_control(controller: str) -> bool:
    """Whether the registered controller ``controller`` gives shared-control assistance."""
    from hitl_study.registry import CONTROLLERS

    return bool(getattr(CONTROLLERS.get(controller), "has_assistance", False))


def protocol_focal(protocol: Protocol, path: Path) -> str:
    """The protocol's ``focal``, or its first shared-control method."""
    if protocol.focal is not None:
        return protocol.focal
    for method in protocol.methods:
        if is_shared_control(method.controller):
            return method.id
    raise UserInputError("no shared-control method (a controller with assistance) among "
                         f"{', '.join(m.id for m in protocol.methods)}: set focal: in the "
                         "protocol or the spec", path=path)


def derived_baselines(method_ids: list[str], focal: str, path: Path | None = None) -> list[dict]:
    """The other methods, nearest before the focal first, then those after it, with marks.

    For Cartesian, Point-and-Go, HITL-D that is Point-and-Go (bold), Cartesian (underline): the
    thesis' table.
    """
    at = method_ids.index(focal)
    others = [*reversed(method_ids[:at]), *method_ids[at + 1:]]
    if len(others) > len(MARKS):
        raise UserInputError(f"{len(others)} baselines but {len(MARKS)} marks: give baselines: in "
                             "the spec", path=path)
    return [{"method": m, "mark": mark} for m, mark in zip(others, MARKS)]


def _check_spec_refers_to_protocol(spec: AnalysisSpec, given: set, document: dict,
                                   method_ids: list[str], task_ids: list[str],
                                   spec_path: Path | None, protocol_path: Path) -> None:
    """Methods and tasks a spec file names must be the protocol's (file, line, key if not)."""
    refs = []
    if "baselines" in given:
        refs += [(("baselines", i, "method"), b.method, method_ids)
                 for i, b in enumerate(spec.baselines)]
    if "methods" in given:
        refs += [(("methods", i, "id"), m.id, method_ids) for i, m in enumerate(spec.methods)]
    if "tasks" in given:
        refs += [(("tasks", i, "id"), t.id, [*task_ids, C.ALL_TASKS])
                 for i, t in enumerate(spec.tasks)]
    for loc, value, known in refs:
        if value not in known:
            raise _not_in_protocol(value, known, loc, document, spec_path, protocol_path)


def _not_in_protocol(value, known: list[str], loc: tuple, document: dict, spec_path: Path | None,
                     protocol_path: Path) -> UserInputError:
    return UserInputError(f"{echo(value)} is not in the protocol {protocol_path.name} (expected "
                          f"one of {', '.join(known)})", path=spec_path,
                          line=line_of(document, loc), key=".".join(map(str, loc)))


def spec_from_protocol(protocol_path: str | Path,
                       spec_path: str | Path | None = None) -> AnalysisSpec:
    """The analysis spec of a protocol, with what the spec file ``spec_path`` sets on top.

    Parameters
    ----------
    protocol_path : str or Path
    spec_path : str or Path, optional
        A spec YAML file: every top-level key it sets overrides the protocol's value; the spec
        is validated once, with the protocol's values filled in (so ``focal: point_and_go``
        alone is a valid spec file here: the baselines follow the new focal method).

    Returns
    -------
    AnalysisSpec

    Raises
    ------
    UserInputError
        A bad protocol or spec (file, line, key), no shared-control method and no ``focal``, or
        a spec naming a method or task the protocol lacks.
    """
    protocol_path = Path(protocol_path)
    protocol = load_protocol(protocol_path, check_names=False).protocol
    spec_path = None if spec_path is None else Path(spec_path)
    document = read_yaml(spec_path) if spec_path is not None else {}
    if not isinstance(document, dict):  # said as for any spec file
        return validate_document(document, AnalysisSpec, spec_path)
    given = set(document)
    method_ids = [m.id for m in protocol.methods]
    task_ids = [t.id for t in protocol.tasks]
    focal = document["focal"] if "focal" in given else protocol_focal(protocol, protocol_path)
    if focal not in method_ids:
        raise _not_in_protocol(focal, method_ids, ("focal",), document, spec_path, protocol_path)
    derived = {
        "title": protocol.study,
        "methods": [{"id": m.id, "label": m.label or m.id} for m in protocol.methods],
        "tasks": [*({"id": t.id, "label": t.label or t.id} for t in protocol.tasks),
                  {"id": C.ALL_TASKS, "label": "All tasks"}],
        "focal": focal,
        "baselines": derived_baselines(method_ids, focal, protocol_path) if "baselines" not in given else None,
    }
    for key, value in derived.items():
        if key not in given:
            document[key] = value  # the file's own keys keep their lines for errors
    spec = validate_document(document, AnalysisSpec, spec_path or protocol_path)
    _check_spec_refers_to_protocol(spec, given, document, method_ids, task_ids, spec_path,
                                   protocol_path)
    return spec


def check_tables_against_protocol(tables: StudyTables, spec: AnalysisSpec,
                                  protocol_path: str | Path) -> None:
    """Refuse trials or scores with a method or task the protocol (hence ``spec``) does not list."""
    methods = {m.id for m in spec.methods}
    tasks = {t.id for t in spec.tasks}
    for name, frame in (("trials", tables.trials), ("scores", tables.scores)):
        if frame is None:
            continue
        for column, known in ((C.METHOD, methods), (C.TASK, tasks)):
            stray = sorted(set(frame[column]) - known)
            if stray:
                raise UserInputError(
                    f"{column} {', '.join(stray)} is not in the protocol "
                    f"{Path(protocol_path).name} ({', '.join(sorted(known))})",
                    path=tables.origin(name).path)


def protocol_hash_note(tables: StudyTables, protocol_path: str | Path) -> str | None:
    """A note when the export's sessions ran under another version of the protocol file.

    The export's provenance lists the SHA-256 of every protocol its sessions started with; a
    protocol given to the analysis that is none of them (edited since, or another study's) is
    said once in the outputs. None when they match or the export records no hash.
    """
    recorded = (tables.provenance or {}).get("protocol_hash")
    if not recorded:
        return None
    loaded = load_protocol(protocol_path, check_names=False)
    if loaded.sha256 in str(recorded).split(","):
        return None
    return (f"the protocol {Path(protocol_path).name} is not the file the sessions ran with "
            f"(SHA-256 {loaded.sha256[:12]}... not in the export's {str(recorded)[:12]}...)")
