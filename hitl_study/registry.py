"""Name -> factory registries (controllers, tasks, forms), filled by decorators and entry points.

One :class:`Registry` per kind of component. Built-in components register with a decorator when
their module is imported; third-party packages register through a ``hitl_study.<kind>`` entry-point
group, loaded lazily on the first lookup. Installing a package is the user's act of trust; a YAML
file only names what is registered. A plugin that fails to load, or that registers something of
the wrong kind, is left out with one warning line on stderr: it never breaks other commands.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Mapping
from importlib import import_module
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

from hitl_study.errors import UserInputError, echo
from hitl_study.extras import missing_extra
from hitl_study.settings import build_settings, setting_fields

T = TypeVar("T")


def _callable(obj: Any) -> bool:
    return callable(obj)


def _controller_class(obj: Any) -> bool:
    # a Controller class, or a method composed of one (control.shared.SharedMethod): something
    # with a settings class that builds a controller. Checked by attribute because this module
    # sits below the controllers and cannot import their base class.
    return hasattr(obj, "config_class") and callable(obj)


def warn(message: str) -> None:
    """One warning line on stderr (a broken plugin; the command goes on)."""
    text = " ".join(message.split())
    sys.stderr.write(f"warning: {text[:300]}\n")


class Registry(Generic[T]):
    """A named collection of factories of one kind.

    Parameters
    ----------
    kind : str
        Singular name used in messages (``"controller"``).
    entry_point_group : str, optional
        Entry-point group scanned for plugins (``"hitl_study.controllers"``).
    builtin_modules : sequence of str
        Modules imported on first lookup so their decorators run.
    accepts : callable, optional
        ``obj -> bool``: whether an entry point's object is of this kind (default: callable).

    Examples
    --------
    >>> shapes = Registry("shape")
    >>> @shapes.register("square")
    ... def make_square(side=1.0):
    ...     return side * side
    >>> shapes.get("square")(2.0)
    4.0
    """

    def __init__(
        self,
        kind: str,
        entry_point_group: str | None = None,
        builtin_modules: tuple[str, ...] = (),
        accepts: Callable[[Any], bool] = _callable,
    ) -> None:
        self.kind = kind
        self.entry_point_group = entry_point_group
        self.builtin_modules = builtin_modules
        self.accepts = accepts
        self._items: dict[str, T] = {}
        self._loaded = False
        self._extra_missing: ModuleNotFoundError | None = None  # a built-in module's extra

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator that registers ``obj`` under ``name``; a second, different object is refused."""

        def decorate(obj: T) -> T:
            existing = self._items.get(name)
            if existing is not None and existing is not obj:
                raise ValueError(f"{self.kind} {name!r} is already registered")
            self._items[name] = obj
            return obj

        return decorate

    def add(self, name: str, obj: T) -> T:
        """Register ``obj`` under ``name`` (the non-decorator form)."""
        return self.register(name)(obj)

    def remove(self, name: str) -> None:
        """Forget ``name`` (tests that register temporary components)."""
        self._items.pop(name, None)

    def _load(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for module in self.builtin_modules:
            try:
                import_module(module)
            except ModuleNotFoundError as exc:
                if missing_extra(exc) is None:
                    raise
                # the core install: names registered otherwise still work; asking for a
                # built-in one says which extra to install (cli.py prints it in one line)
                self._extra_missing = exc
        if self.entry_point_group:
            for ep in entry_points(group=self.entry_point_group):
                if ep.name not in self._items:
                    self._load_plugin(ep)

    def _load_plugin(self, ep: Any) -> None:
        where = f"plugin {ep.name!r} ({ep.value}, entry point group {self.entry_point_group})"
        try:
            obj = ep.load()
        except (Exception, SystemExit) as exc:  # a plugin's own bug must not stop the command
            warn(f"{where} failed to load and is left out: {type(exc).__name__}: {exc}")
            return
        if not self.accepts(obj):
            warn(f"{where} is a {type(obj).__name__!r} object, not a {self.kind}; left out")
            return
        self._items[ep.name] = obj

    def get(self, name: str) -> T:
        """Return the object registered as ``name``; ``KeyError`` naming the known ones otherwise."""
        self._load()
        try:
            return self._items[name]
        except KeyError:
            if self._extra_missing is not None:
                raise self._extra_missing from None
            known = ", ".join(sorted(self._items)) or "none"
            raise KeyError(f"unknown {self.kind} {echo(name)} (known: {known})") from None

    def missing_extra_hint(self) -> str | None:
        """Which extra the built-in entries need when it is not installed (None: all loaded)."""
        self._load()
        return None if self._extra_missing is None else missing_extra(self._extra_missing)

    def names(self) -> list[str]:
        """Sorted registered names."""
        self._load()
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())


CONTROLLERS: Registry = Registry(
    "controller", "hitl_study.controllers", ("hitl_study.control",), _controller_class
)
TASKS: Registry = Registry("task", "hitl_study.tasks", ("hitl_study.sim.tasks",))
FORMS: Registry = Registry("form", "hitl_study.forms", ("hitl_study.surveys",))
SOURCES: Registry = Registry(
    "orientation source", "hitl_study.sources", ("hitl_study.control",)
)


def controller_config(name: str, params: Mapping[str, Any]) -> tuple[type, Any]:
    """The controller class registered as ``name`` and its config built from ``params``.

    Every parameter is checked here (name, type, range, cross-field rules), before a controller
    exists: a protocol is checked with this before a session starts. It lives with the registry,
    not with the controllers' base class, so that the study core checks a protocol and records its
    provenance without importing :mod:`hitl_study.control` (docs/architecture.md, "Layers").

    Parameters
    ----------
    name : str
        Registered controller name.
    params : mapping
        Fields of the controller's config dataclass.

    Returns
    -------
    (type, config)
        The controller class and its config instance.

    Raises
    ------
    UserInputError
        Unknown controller or parameter, or a bad value; ``key`` is the parameter's name.
    """
    try:
        cls = CONTROLLERS.get(name)
    except KeyError as exc:
        raise UserInputError(str(exc.args[0])) from None
    config_cls = cls.config_class
    if not hasattr(config_cls, "__pydantic_fields__"):
        raise UserInputError(f"controller {name!r}: its config {config_cls.__name__} is not a "
                             "settings class (decorate it with hitl_study.settings.settings)")
    known = setting_fields(config_cls)
    for key in params:
        if key not in known:
            raise UserInputError(
                f"unknown parameter {echo(key)} for controller {name!r} "
                f"(known: {', '.join(sorted(known))})", key=str(key)
            )
    try:
        return cls, build_settings(config_cls, params, "controller parameter")
    except (TypeError, ValueError) as exc:  # a plugin config's own checks, not via UserInputError
        raise UserInputError(f"controller {name!r} refused its parameters: {echo(str(exc))}") from None
