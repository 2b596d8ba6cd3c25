"""Load YAML files into pydantic models, with errors that name the file, line and key.

One way to read every configuration file of the project (protocols, forms, analysis specs, device
mappings): :func:`load_yaml_model`. Errors are :class:`~hitl_study.errors.UserInputError`.
"""

from __future__ import annotations

import inspect
import re
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, TypeAdapter, ValidationError

from hitl_study.errors import UserInputError, echo

M = TypeVar("M", bound=BaseModel)

#: Caps of one YAML document, counted with every alias expanded (what the validators then see): a
#: file of a few hundred bytes whose aliases nest ("billion laughs") would otherwise take gigabytes.
MAX_NODES = 100_000
MAX_DEPTH = 64
#: The largest YAML file read (bytes); protocols, forms and specs are a few kilobytes.
MAX_BYTES = 2_000_000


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
        if not isinstance(key, (str, int, float, bool)):
            kind = ("list" if isinstance(key, list) else "mapping" if isinstance(key, dict)
                    else "null" if key is None else type(key).__name__)
            raise UserInputError(
                f"a mapping key must be a string or a number, found a {kind}",
                line=key_node.start_mark.line + 1,
            )
        if key in mapping:
            raise UserInputError(
                f"duplicate key {echo(key)}", line=key_node.start_mark.line + 1, key=str(key)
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


# YAML 1.2 reads 1e-3 as a number; PyYAML (YAML 1.1) would read it as text without the dot.
_LineLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def _check_size(root: yaml.Node) -> None:
    """Refuse a node graph that expands past :data:`MAX_NODES` or nests deeper than :data:`MAX_DEPTH`.

    Aliases share nodes, so each node's expanded size is computed once (memoised, iteratively):
    the check costs the file's size, not the expansion's.
    """
    sizes: dict[int, int] = {}
    stack: list[tuple[yaml.Node, int, bool]] = [(root, 1, False)]
    while stack:
        node, depth, children_done = stack.pop()
        if id(node) in sizes:
            continue
        if depth > MAX_DEPTH:
            raise UserInputError(f"nested deeper than {MAX_DEPTH} levels",
                                 line=node.start_mark.line + 1)
        children = _children(node)
        if not children_done:
            stack.append((node, depth, True))
            stack.extend((child, depth + 1, False) for child in children if id(child) not in sizes)
            continue
        size = 1 + sum(sizes.get(id(child), 1) for child in children)
        if size > MAX_NODES:
            raise UserInputError(
                f"more than {MAX_NODES} values once its aliases are expanded "
                "(an alias bomb?); expected a small configuration file",
                line=node.start_mark.line + 1,
            )
        sizes[id(node)] = size


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _parse(text: str) -> Any:
    """Compose, check the size of, then construct one YAML document (None when empty)."""
    loader = _LineLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_size(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def line_of(document: Any, loc: tuple | str | None) -> int | None:
    """Line of the deepest key of ``loc`` that exists in the located document.

    ``loc`` is a tuple of keys and indices, or a dotted key (``unet.down_dims``, ``methods.0``);
    None gives the document's own line.
    """
    if isinstance(loc, str):
        loc = tuple(int(p) if p.isdigit() else p for p in loc.split("."))
    node = document
    line = getattr(document, "line", None)
    for part in loc or ():
        lines = getattr(node, "lines", None)
        if lines is None or part not in lines:
            break
        line = lines[part]
        node = node[part]
    return line


def placed(exc: UserInputError, document: Any, path: str | Path, loc: tuple) -> UserInputError:
    """``exc`` (raised without a place) placed in a located document: ``loc`` plus the error's
    own key, on that key's line of ``path``."""
    if exc.key is not None:
        loc = loc + (exc.key,)
    return UserInputError(exc.message, path=path, line=line_of(document, loc),
                          key=".".join(str(p) for p in loc))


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
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise UserInputError(f"is {size} bytes, more than the {MAX_BYTES} a YAML file may have",
                                 path=path)
        data = path.read_bytes()
    except OSError as exc:
        raise UserInputError(f"cannot read: {exc.strerror or exc}", path=path) from None
    if b"\0" in data:
        raise UserInputError("is a binary file, expected YAML text", path=path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserInputError(f"is not UTF-8 text (byte {exc.start}), expected YAML", path=path) from None
    try:
        document = _parse(text)  # a SafeLoader subclass: no tags that build objects
    except RecursionError:
        raise UserInputError(f"nested deeper than {MAX_DEPTH} levels", path=path) from None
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
            message = f"{message} (got {echo(error['input'])})"
        raise UserInputError(
            message, path=path, line=line_of(document, loc), key=key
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


# Parameters given to a factory from YAML: exact types (no "3" for 3, no true for 1.0), finite numbers.
_PARAM_CONFIG = ConfigDict(strict=True, allow_inf_nan=False)


def factory_parameters(factory: Callable) -> dict[str, Any]:
    """Keyword parameters of ``factory`` -> their annotations (``Any`` where none).

    A class's are its ``__init__``'s, followed through ``**kwargs`` into its bases' (a task that
    passes ``**kwargs`` on to :class:`~hitl_study.sim.tasks.base.Task`).
    """
    if isinstance(factory, type):
        functions = [vars(c)["__init__"] for c in factory.__mro__
                     if c is not object and "__init__" in vars(c)]
    else:
        functions = [factory]
    found: dict[str, Any] = {}
    for function in functions:
        try:
            hints = typing.get_type_hints(function, include_extras=True)
        except Exception:  # a plugin's annotation that does not resolve: its values go unchecked
            hints = {}
        open_ended = False
        for name, parameter in inspect.signature(function).parameters.items():
            if parameter.kind is inspect.Parameter.VAR_KEYWORD:
                open_ended = True
            elif name != "self" and parameter.kind is not inspect.Parameter.VAR_POSITIONAL:
                found.setdefault(name, hints.get(name, Any))
        if not open_ended:
            break
    return found


def check_parameters(factory: Callable, params: Mapping[str, Any], what: str) -> None:
    """Check ``params`` against ``factory``'s typed signature before calling it.

    Parameters
    ----------
    factory : callable
        A registered component's factory (a task class).
    params : mapping
        Keyword arguments from a YAML file.
    what : str
        Names the component in messages (``"task 'unstack'"``).

    Raises
    ------
    UserInputError
        An unknown parameter, or a value of the wrong type or out of the annotation's bounds
        (``typing.Annotated`` with ``pydantic.Field``); ``key`` is the parameter's name.
    """
    known = factory_parameters(factory)
    for key, value in params.items():
        if key not in known:
            raise UserInputError(
                f"unknown parameter {echo(key)} for {what} (known: {', '.join(sorted(known)) or 'none'})",
                key=str(key))
        try:
            adapter = TypeAdapter(known[key], config=_PARAM_CONFIG)
        except Exception:  # an annotation pydantic cannot check (a plugin's own class)
            continue
        try:
            adapter.validate_python(value)
        except ValidationError as exc:
            message = exc.errors()[0]["msg"]
            raise UserInputError(f"parameter {key!r} = {echo(value)} of {what}: {message}",
                                 key=str(key)) from None


def parse_key_values(items: typing.Sequence[str], option: str) -> dict[str, Any]:
    """Command-line ``KEY=VALUE`` pairs as a mapping; each value read as one YAML scalar.

    Parameters
    ----------
    items : sequence of str
        ``["objects=tape_box", "stuck_after_s=3.5"]``.
    option : str
        The option they came from (named in errors: ``"--param"``).

    Returns
    -------
    dict
        ``{"objects": "tape_box", "stuck_after_s": 3.5}``: numbers and true/false as YAML reads them,
        so the values are checked like a protocol's (:func:`check_parameters`).

    Raises
    ------
    UserInputError
        An item without ``=`` or with an empty key, or a key given twice.
    """
    params: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UserInputError(f"{option} {echo(item)}: expected KEY=VALUE")
        if key in params:
            raise UserInputError(f"{option} {echo(item)}: {key!r} given twice", key=key)
        try:
            value = yaml.safe_load(text) if text.strip() else text
        except yaml.YAMLError:
            value = text
        params[key] = text if isinstance(value, (dict, list)) or value is None else value
    return params
