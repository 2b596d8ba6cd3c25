"""Load YAML files into pydantic models, with errors that name the file, line and key.

One way to read every configuration file of the project (protocols, forms, analysis specs, device
mappings): :func:`load_yaml_model`. Errors are :class:`~hitl_study.errors.UserInputError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from hitl_study.errors import UserInputError

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Base for configuration models: unknown keys are errors, values are not coerced loosely."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class _LineLoader(yaml.SafeLoader):
    """SafeLoader that remembers the line of every mapping key and sequence item."""


def _construct_mapping(loader: _LineLoader, node: yaml.MappingNode) -> dict:
    loader.flatten_mapping(node)
    mapping: dict = {}
    lines: dict = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in mapping:
            raise UserInputError(
                f"duplicate key {key!r}", line=key_node.start_mark.line + 1, key=str(key)
            )
        mapping[key] = loader.construct_object(value_node, deep=True)
        lines[key] = key_node.start_mark.line + 1
    return _Located(mapping, lines, node.start_mark.line + 1)


def _construct_sequence(loader: _LineLoader, node: yaml.SequenceNode) -> list:
    items = [loader.construct_object(child, deep=True) for child in node.value]
    lines = {i: child.start_mark.line + 1 for i, child in enumerate(node.value)}
    return _LocatedList(items, lines, node.start_mark.line + 1)


class _Located(dict):
    def __init__(self, data: dict, lines: dict, line: int) -> None:
        super().__init__(data)
        self.lines = lines
        self.line = line


class _LocatedList(list):
    def __init__(self, data: list, lines: dict, line: int) -> None:
        super().__init__(data)
        self.lines = lines
        self.line = line


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def _line_of(document: Any, loc: tuple) -> int | None:
    """Line of the deepest key in ``loc`` that exists in the located document."""
    node = document
    line = getattr(document, "line", None)
    for part in loc:
        lines = getattr(node, "lines", None)
        if lines is None or part not in lines:
            break
        line = lines[part]
        node = node[part]
    return line


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file, keeping line numbers; ``UserInputError`` for missing, empty or bad YAML.

    Returns
    -------
    object
        The document, whose mappings and sequences carry a ``lines`` attribute (key -> line).
    """
    path = Path(path)
    if not path.exists():
        raise UserInputError("no such file", path=path)
    if path.is_dir():
        raise UserInputError("is a directory, expected a YAML file", path=path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserInputError(f"cannot read: {exc}", path=path) from None
    try:
        document = yaml.load(text, Loader=_LineLoader)  # noqa: S506 - SafeLoader subclass
    except UserInputError as exc:
        raise UserInputError(exc.message, path=path, line=exc.line, key=exc.key) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        raise UserInputError(
            f"not valid YAML: {problem}", path=path, line=None if mark is None else mark.line + 1
        ) from None
    if document is None:
        raise UserInputError("file is empty, expected a YAML mapping", path=path)
    return document


def validate_document(document: Any, model: type[M], path: str | Path) -> M:
    """Validate a parsed document against ``model``; the first error names its line and key."""
    if not isinstance(document, dict):
        raise UserInputError(
            f"expected a YAML mapping at the top, found {type(document).__name__}",
            path=path,
            line=getattr(document, "line", 1),
        )
    try:
        return model.model_validate(_plain(document))
    except ValidationError as exc:
        error = exc.errors()[0]
        loc = tuple(error["loc"])
        key = ".".join(str(p) for p in loc) or None
        message = error["msg"]
        if error["type"] == "extra_forbidden":
            message = "unknown key"
        elif error["type"] == "missing":
            message = "missing required key"
        elif "input" in error and error["type"] not in ("value_error",):
            message = f"{message} (got {error['input']!r})"
        raise UserInputError(
            message, path=path, line=_line_of(document, loc), key=key
        ) from None


def load_yaml_model(path: str | Path, model: type[M]) -> M:
    """Read ``path`` and validate it as ``model``.

    Parameters
    ----------
    path : str or Path
        A YAML file.
    model : type of pydantic.BaseModel
        The schema.

    Returns
    -------
    model instance

    Raises
    ------
    UserInputError
        Missing file, empty file, bad YAML, or a schema violation, with file, line and key.
    """
    return validate_document(read_yaml(path), model, path)
