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
from collections.abc import Mapping
from typing import Any, TypeVar

import pydantic.dataclasses
from pydantic import ConfigDict, Field, ValidationError

from hitl_study.errors import UserInputError, echo

T = TypeVar("T")

#: How every settings class validates (see the module docstring).
SETTINGS_CONFIG = ConfigDict(strict=True, allow_inf_nan=False, extra="forbid",
                             arbitrary_types_allowed=False)


def settings(cls: type[T] | None = None, /, *, kw_only: bool = False) -> Any:
    """Class decorator: ``cls`` as a frozen, validated pydantic dataclass.

    Examples
    --------
    >>> @settings
    ... class Gains:
    ...     gain: float = setting(1.0, "K, 1/s", ge=0.0)
    >>> Gains(gain=2).gain
    2.0
    >>> build_settings(Gains, {"gain": -1}, "controller parameter")
    Traceback (most recent call last):
    ...
    hitl_study.errors.UserInputError: gain: controller parameter 'gain' = -1: expected >= 0.0
    """

    def wrap(klass: type[T]) -> type[T]:
        return pydantic.dataclasses.dataclass(frozen=True, config=SETTINGS_CONFIG,
                                              kw_only=kw_only)(klass)

    return wrap if cls is None else wrap(cls)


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
    shown = error.get("input") if on_item or top not in values else values[top]
    return UserInputError(f"{what} {key!r} = {echo(_listed(shown))}: {expected}", key=key)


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


def build_settings(cls: type[T], values: Mapping[str, Any], what: str) -> T:
    """``cls(**values)``, every problem a :class:`UserInputError` naming the key.

    Parameters
    ----------
    cls : settings class
    values : mapping
        Field values (from YAML or keyword arguments); nested settings as mappings.
    what : str
        How messages name a field (``"controller parameter"``).

    Raises
    ------
    UserInputError
        An unknown key (the known ones listed), a missing one, or a bad value.
    """
    known = setting_fields(cls)
    for key in values:
        if key not in known:
            raise UserInputError(f"unknown {what} {echo(key)} (known: {', '.join(sorted(known))})",
                                 key=str(key))
    try:
        return cls(**values)
    except ValidationError as exc:
        raise settings_error(exc, what, values, cls) from None


__all__ = ["SETTINGS_CONFIG", "build_settings", "setting", "setting_default", "setting_fields",
           "settings", "settings_error"]
