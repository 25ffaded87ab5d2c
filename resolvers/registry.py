"""One registry of resolvers, by name (the pySMT factory pattern).

Entries name a module and a class, imported on first use, so that a resolver whose
optional dependency is missing (say the MIP solver) costs nothing until asked for and
then fails with a one-line :class:`ResolverError` instead of an ImportError.
"""

from __future__ import annotations

import importlib
import inspect
import types
import typing
from dataclasses import dataclass
from typing import Any

from models.errors import ResolverError

from .base import Resolver

__all__ = ["register", "make_resolver", "as_resolver", "resolver_names", "RESOLVERS"]


@dataclass(frozen=True)
class Entry:
    name: str
    target: str  # "module:Class"
    description: str
    requires: tuple[str, ...] = ()


RESOLVERS: dict[str, Entry] = {}


def register(name: str, target: str, *, description: str, requires: tuple[str, ...] = ()) -> None:
    """Register ``target`` (``"module:Class"``) under ``name``; later entries replace earlier."""
    RESOLVERS[name] = Entry(name, target, description, requires)


def resolver_names() -> list[str]:
    """Every registered name, whether or not its dependencies are installed."""
    return sorted(RESOLVERS)


def make_resolver(name: str, **options: Any) -> Resolver:
    """Build the resolver registered as ``name`` with keyword ``options``.

    Raises
    ------
    ResolverError
        For an unknown name or a missing optional dependency.
    """
    if not isinstance(name, str):
        raise ResolverError(f"a resolver is named by a string, not {type(name).__name__}")
    try:
        entry = RESOLVERS[name]
    except KeyError:
        from .plugin import is_plugin_spec, load_plugin, plugin_names

        plugins = plugin_names()
        if is_plugin_spec(name) or name in plugins:  # SPEC §12: module:Class, file.py:Class, entry point
            if options:
                raise ResolverError(f"the plug-in {name} is built with no arguments: it takes no option "
                                    f"{next(iter(options))!r}") from None
            return load_plugin(name)
        raise ResolverError(
            f"unknown resolver {name!r} (available: {', '.join(resolver_names() + plugins)}; or a plug-in "
            "module:Class or path/to/file.py:Class, docs/plugins.md)"
        ) from None
    for mod in entry.requires:
        try:
            importlib.import_module(mod)
        except ImportError:
            raise ResolverError(f"resolver {name!r} needs the Python package {mod!r}, which is not installed") from None
    module_name, cls_name = entry.target.split(":")
    cls = getattr(importlib.import_module(module_name), cls_name)
    params = inspect.signature(cls).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    for key in options:
        if key not in params and not takes_any:
            raise ResolverError(f"resolver {name!r} does not take the option {key!r}")
    _check_types(name, cls, options)
    return cls(**options)


def as_resolver(value: Any) -> Resolver:
    """A :class:`~resolvers.base.Resolver` from what a user may hand the testing kit or the API:
    a resolver (returned as it is), a name or plug-in spec (:func:`~resolvers.registry.make_resolver`)
    or a plug-in instance (:func:`~resolvers.plugin.wrap_plugin`).

    Raises
    ------
    ResolverError
        For an unknown name, a plug-in that does not load, or an object without ``decide``.
    """
    if isinstance(value, Resolver):
        return value
    if isinstance(value, str):
        return make_resolver(value)
    from .plugin import wrap_plugin

    return wrap_plugin(value)


def _check_types(name: str, cls: type, options: dict[str, Any]) -> None:
    """Refuse an option whose value is not of the constructor's annotated type, in one line.

    Options also arrive from files (a trace's ``resolver_options``): ``{"fuel": "abc"}``
    failed deep inside the planner with a traceback.  ``bool`` is not taken for a number.
    """
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:  # pragma: no cover - an annotation that does not resolve: nothing to check
        return
    for key, value in options.items():
        expected = hints.get(key)
        if expected is not None and not _matches(value, expected):
            raise ResolverError(f"resolver {name!r}: option {key!r} must be {_describe(expected)}, not {value!r}")


def _alternatives(expected: Any) -> tuple[Any, ...]:
    if typing.get_origin(expected) in (typing.Union, types.UnionType):
        return typing.get_args(expected)
    return (expected,)


def _matches(value: Any, expected: Any) -> bool:
    for kind in _alternatives(expected):
        if kind is type(None) and value is None:
            return True
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return True
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return True
        if isinstance(kind, type) and kind not in (int, float, type(None)) and isinstance(value, kind):
            return True
        if not isinstance(kind, type) and kind is not type(None):
            return True  # a generic alias (list[int], ...): not checked here
    return False


def _describe(expected: Any) -> str:
    words = {int: "an integer", float: "a number", str: "a string", bool: "true or false", type(None): "null"}
    return " or ".join(words.get(k, getattr(k, "__name__", str(k))) for k in _alternatives(expected))


register(
    "implicit",
    "resolvers.implicit:ImplicitResolver",
    description="DAA right-of-way rules, no communication (SPEC §5); --rules FILE varies the table",
)
register(
    "collaborative",
    "resolvers.collaborative:CollaborativeResolver",
    description="Collaborative Airspace Allocation: lexicographically best conflict-free joint move, with backtracking (SPEC §6)",
)
register(
    "collaborative-greedy",
    "resolvers.collaborative:CollaborativeGreedyResolver",
    description="the negotiation round without backtracking: serial allocation in priority order (SPEC §6 variant)",
)
register(
    "strategic",
    "resolvers.strategic:StrategicResolver",
    description="time-expanded MIP over the whole scenario, minimum sum of landing times (SPEC §7); --solver cbc|highs",
    requires=("pulp",),
)
register(
    "collaborative-dynamic",
    "resolvers.dynamic_priority:DynamicPriorityResolver",
    description="collaborative round with dynamic priorities: most accumulated deviation first, ties by fixed priority",
)
register(
    "mixed",
    "resolvers.mixed:MixedResolver",
    description="mixed equipage (SPEC §13): the aircraft in equipped=[...] negotiate, the others follow the implicit rules",
)
