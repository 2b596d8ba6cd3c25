"""Settings objects: the one way controller, orientation-source and policy configs are declared.

A settings class is a frozen pydantic dataclass (:func:`settings`) whose fields are made with
:func:`setting` (a default, a help text, bounds). Values are checked exactly: no ``"3"`` for 3, no
``true`` for 1.0, finite numbers only, unknown keys refused; a list is accepted for a tuple. Every
failure becomes a :class:`~hitl_study.errors.UserInputError` whose ``key`` is the dotted field path
(``unet.down_dims``), so a YAML reader places it on a line with :func:`hitl_study.config.line_of`.
YAML files themselves are pydantic models read by :func:`hitl_study.config.load_yaml_model`.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping
from typing import Annotated, Any, TypeVar

import pydantic.dataclasses
from pydantic import BeforeValidator, ConfigDict, Field, ValidationError
from pydantic_core import ArgsKwargs, InitErrorDetails, PydanticCustomError

from hitl_study.errors import UserInputError, echo

T = TypeVar("T")

#: How every settings class validates (see the module docstring).
SETTINGS_CONFIG = ConfigDict(strict=True, allow_inf_nan=False, extra="forbid",
                             arbitrary_types_allowed=False)


def settings(cls: type[T] | None = None, /, *, kw_only: bool = False) -> Any:
    """Class decorator: ``cls`` as a frozen, validated pydantic dataclass.

    Building one (directly, from :func:`build_settings` or by :func:`dataclasses.replace`) raises
    :class:`UserInputError` for the first bad value, naming its dotted key: the class's
    ``key_prefix`` (the field a nested settings class sits in, ``unet``), then the field. The
    class's ``what`` names a field in messages (``"controller parameter"``). Both are optional
    class attributes.

    Examples
    --------
    >>> @settings
    ... class Gains:
    ...     gain: float = setting(1.0, "K, 1/s", ge=0.0)
    >>> Gains(gain=2).gain
    2.0
    >>> Gains(gain=-1)
    Traceback (most recent call last):
    ...
    hitl_study.errors.UserInputError: gain: setting 'gain' = -1: expected >= 0.0
    """

    def wrap(klass: type[T]) -> type[T]:
        klass = pydantic.dataclasses.dataclass(frozen=True, config=SETTINGS_CONFIG,
                                               kw_only=kw_only)(klass)

        def __init__(self: Any, **values: Any) -> None:
            try:
                _fill(self, values)
            except ValidationError as exc:
                raise _prefixed(settings_error(exc, _what(klass), values, klass),
                                getattr(klass, "key_prefix", "")) from None

        __init__.__signature__ = inspect.signature(klass)  # type: ignore[attr-defined]
        klass.__init__ = __init__  # type: ignore[misc]
        return klass

    return wrap if cls is None else wrap(cls)


def _what(cls: type) -> str:
    return getattr(cls, "what", "setting")


def _prefixed(error: UserInputError, prefix: str) -> UserInputError:
    if not prefix or not error.key:
        return error
    key = f"{prefix}.{error.key}"
    return UserInputError(error.message.replace(repr(error.key), repr(key), 1), key=key)


def invalid(field: str, value: Any, message: str) -> ValidationError:
    """The error to raise in a ``model_validator`` of a settings class: it names ``field``.

    (A plain ``ValueError`` there would name only the whole object.)
    """
    error = PydanticCustomError("value_error", "{reason}", {"reason": message})
    return ValidationError.from_exception_data(
        "settings", [InitErrorDetails(type=error, loc=(field,), input=value)])


def _fill(instance: Any, values: Mapping[str, Any]) -> Any:
    """Validate ``values`` into ``instance`` as pydantic's own ``__init__`` does."""
    known = setting_fields(type(instance))
    for key in values:
        if key not in known:
            raise invalid(str(key), values[key], f"unknown key (known: {', '.join(sorted(known))})")
    type(instance).__pydantic_validator__.validate_python(ArgsKwargs((), dict(values)),
                                                          self_instance=instance)
    return instance


def nested(cls: type) -> Any:
    """The annotation of a field holding settings class ``cls``: an instance, or a mapping of its
    fields (YAML), whose errors keep their dotted key (``unet.down_dims``)."""

    def from_mapping(value: Any) -> Any:
        if isinstance(value, cls):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(f"expected a mapping of {cls.__name__} fields")
        return _fill(cls.__new__(cls), value)

    return Annotated[cls, BeforeValidator(from_mapping)]


def setting(default: Any = dataclasses.MISSING, help: str = "", **bounds: Any) -> Any:
    """A settings field: its default, a help text and pydantic bounds (``ge``, ``gt``, ``le`` ...).

    A tuple field also takes a list (YAML has no tuples); say ``sequence=True`` for one whose
    default is None or absent. Give per-item bounds in the annotation (``tuple[PositiveFloat,
    ...]``). Without ``default`` the field is required.
    """
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple default: settings are frozen")
    sequence = bounds.pop("sequence", False)
    # YAML has no tuples: a list stands for one (its items stay strict)
    extra = {"strict": False} if sequence or isinstance(default, tuple) else {}
    if default is dataclasses.MISSING:
        return Field(description=help, **bounds, **extra)
    return Field(default, description=help, **bounds, **extra)


def setting_fields(cls: type) -> dict[str, Any]:
    """Field name -> pydantic ``FieldInfo`` (default, description) of a settings class."""
    return dict(cls.__pydantic_fields__)


def setting_default(info: Any) -> Any:
    """The default of a settings field (None where it is required)."""
    from pydantic_core import PydanticUndefined

    if info.default is not PydanticUndefined:
        return info.default
    return info.default_factory() if info.default_factory is not None else None


_EXPECTED = {
    "float_type": "expected a number", "int_type": "expected an integer",
    "int_from_float": "expected an integer", "bool_type": "expected true/false",
    "string_type": "expected a string", "tuple_type": "expected a list",
    "list_type": "expected a list", "finite_number": "expected a finite number",
    "dataclass_type": "expected a mapping", "dict_type": "expected a mapping",
    "literal_error": "expected one of {expected}", "none_required": "expected null",
}
_BOUNDS = {"greater_than_equal": (">=", "ge"), "greater_than": (">", "gt"),
           "less_than_equal": ("<=", "le"), "less_than": ("<", "lt")}


def _expected(error: Mapping[str, Any]) -> str:
    kind, ctx = error["type"], error.get("ctx", {})
    if kind in _BOUNDS:
        sign, name = _BOUNDS[kind]
        return f"expected {sign} {ctx.get(name)}"
    if kind in ("too_short", "too_long") or (kind == "missing" and isinstance(error["loc"][-1], int)):
        return "wrong number of values"
    if kind == "value_error":
        return str(ctx.get("error", error["msg"]))
    return _EXPECTED.get(kind, error["msg"]).format(**ctx)


def settings_error(exc: ValidationError, what: str, values: Mapping[str, Any],
                   cls: type | None = None) -> UserInputError:
    """The first error of ``exc`` as one line: ``{what} 'key' = value: expected ...``.

    ``key`` is the dotted path of the field; ``value`` the one given at the top of that path (a
    whole list, where one of its items is wrong).
    """
    error = exc.errors()[0]
    loc = [str(p) for p in error["loc"] if not isinstance(p, int)]
    top = loc[0] if loc else None
    key = ".".join(loc) or None
    expected = _expected(error)
    if expected == "wrong number of values" and top in values and _is_list(values[top]):
        count = _expected_length(cls, top)
        expected = f"expected {count} values" if count else expected
    if error["type"] == "missing" and not isinstance(error["loc"][-1], int):
        return UserInputError(f"{what} {key!r} is required", key=key)
    on_item = bool(error["loc"]) and isinstance(error["loc"][-1], int) and "input" in error
    given = _given(values, loc)
    shown = error.get("input") if on_item or given is _ABSENT else given
    return UserInputError(f"{what} {key!r} = {echo(_listed(shown))}: {expected}", key=key)


_ABSENT = object()


def _given(values: Mapping[str, Any], loc: list[str]) -> Any:
    """The value given at the dotted path ``loc`` (``_ABSENT`` where the path leaves the values)."""
    node: Any = values
    for part in loc:
        if not isinstance(node, Mapping) or part not in node:
            return _ABSENT
        node = node[part]
    return node


def _is_list(value: Any) -> bool:
    return isinstance(value, (list, tuple))


def _listed(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _expected_length(cls: type | None, top: str) -> int | None:
    """How many items the fixed-length tuple field ``top`` of ``cls`` takes (None: not one)."""
    if cls is None:
        return None
    info = setting_fields(cls).get(top)
    args = getattr(info.annotation, "__args__", ()) if info is not None else ()
    if not args or Ellipsis in args:
        return None
    return len(args)


def build_settings(cls: type[T], values: Mapping[str, Any], what: str | None = None) -> T:
    """``cls(**values)``, every problem a :class:`UserInputError` naming the key.

    Parameters
    ----------
    cls : settings class
    values : mapping
        Field values (from YAML or keyword arguments); nested settings as mappings.
    what : str, optional
        How messages name a field (default: the class's ``what``).

    Raises
    ------
    UserInputError
        An unknown key (the known ones listed), a missing one, or a bad value.
    """
    known = setting_fields(cls)
    for key in values:
        if key not in known:
            raise UserInputError(
                f"unknown {what or _what(cls)} {echo(key)} (known: {', '.join(sorted(known))})",
                key=str(key))
    if what is None:
        return cls(**values)
    try:
        return _fill(cls.__new__(cls), values)
    except ValidationError as exc:
        raise settings_error(exc, what, values, cls) from None


__all__ = ["SETTINGS_CONFIG", "build_settings", "invalid", "nested", "setting", "setting_default",
           "setting_fields", "settings", "settings_error"]
