"""Resolver plug-ins (SPEC §12): a researcher's own class, checked like the built-in resolvers.

A plug-in is any class, built with no arguments, whose ``decide(view)`` returns a mapping
from each airborne aircraft's index to a direction ``0..5`` or ``"hold"``.  It is named
``module:Class``, ``path/to/file.py:Class`` or by a name registered under the entry-point
group :data:`GROUP` (``aam_verify.resolvers``).  :func:`load_plugin` imports it and wraps it in
:class:`PluginResolver`, an ordinary :class:`~resolvers.base.Resolver`, so that every engine
that runs Python decisions runs it.

The adapter gives the plug-in the read-only view of §12 (:class:`View`, :class:`LatticeView`,
:class:`Aircraft`) and checks every answer.  Each plug-in error is one
:class:`PluginError` naming the plug-in, the configuration, the step, the aircraft and what
was wrong.  Decisions are memoised on what the view holds (the airborne aircraft's index,
position, heading and destination, in priority order), so a plug-in is asked once per
distinct view; one view in :data:`RECHECK_ONE_IN` (those whose key hashes to 0 modulo it,
a fixed, documented sample) is asked a second time with a fresh view, and two different
answers are a plug-in error.

May import: ``models`` and :mod:`resolvers.base` (the registry imports this module lazily).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import itertools
import numbers
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

from models.dynamics import step
from models.errors import ResolverError
from models.lattice import NO_VERTEX, Lattice
from models.navigation import nav_table
from models.state import HOLD, Moves, Scenario, State, initial_state

from .base import Resolver

__all__ = ["GROUP", "RECHECK_ONE_IN", "PluginError", "PluginResolver", "View", "LatticeView", "Aircraft",
           "load_plugin", "wrap_plugin", "is_plugin_spec", "plugin_names"]

#: The entry-point group a packaged plug-in registers its class under.
GROUP = "aam_verify.resolvers"

#: One distinct view in this many is asked twice (those whose key's hash is 0 modulo it):
#: two different answers for one state are a plug-in error (SPEC §12).  Keys are tuples of
#: ints, whose hash Python does not randomise, so the sample is the same in every run.
RECHECK_ONE_IN = 8

#: What an aircraft's answer may be besides a direction ``0..5``.
HOLD_ANSWER = "hold"


class PluginError(ResolverError):
    """A plug-in's load failure or wrong answer (SPEC §12): one line, exit status 2.

    The message is folded onto one line: it quotes the plug-in's own exception messages,
    which may hold line breaks.
    """

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


Vertex = tuple[int, int]


class Aircraft(NamedTuple):
    """One airborne aircraft as a plug-in sees it: ``index`` (its fixed identity), ``position``
    and ``destination`` as ``(q, r)`` tuples of ints, ``heading`` ``0..5`` (SPEC §3).

    Read-only (a named tuple: built once per view at the cost of a tuple)."""

    index: int
    position: Vertex
    destination: Vertex
    heading: int


class LatticeView:
    """The lattice as a plug-in sees it: ``vertices`` (a frozenset of ``(q, r)``), ``step(v, d)``
    and ``dist(u, v)``.  Built once per lattice; it holds no state a plug-in could change."""

    __slots__ = ("_lattice", "_vertices", "_ids")

    def __init__(self, lattice: Lattice) -> None:
        self._lattice = lattice
        self._vertices = frozenset(lattice.coords)
        self._ids = {c: v for v, c in enumerate(lattice.coords)}

    @property
    def vertices(self) -> frozenset[Vertex]:
        """Every vertex, as ``(q, r)`` tuples of ints."""
        return self._vertices

    def _id(self, v: Any) -> int:
        try:
            vid = self._ids.get(v if type(v) is tuple else tuple(v))
        except TypeError:  # not a sequence, or unhashable members
            vid = None
        if vid is None:
            raise ValueError(f"{v!r} is not a vertex of the lattice")
        return vid

    def step(self, v: Any, d: int) -> Vertex | None:
        """The neighbour of ``v`` (a tuple or a list) in direction ``d`` (``0..5``), or ``None``
        if it is not in the lattice.  Raises ``ValueError`` for a ``v`` or ``d`` that is not one."""
        if isinstance(d, bool) or not isinstance(d, numbers.Integral) or not 0 <= d <= 5:
            raise ValueError(f"direction {d!r} is not one of 0..5")
        u = self._lattice.neighbours[self._id(v) * 6 + int(d)]
        return None if u == NO_VERTEX else self._lattice.coords[u]

    def dist(self, u: Any, v: Any) -> int:
        """The graph distance between two vertices (tuples or lists)."""
        return self._lattice.dist(self._id(u), self._id(v))


class View:
    """What ``decide`` sees (SPEC §12): ``lattice``, ``aircraft`` (a tuple in priority order) and
    ``nominal(i)``, the nominal move ``nav`` (§4) of the aircraft whose ``index`` is ``i``."""

    __slots__ = ("_lattice", "_aircraft", "_nominal")

    def __init__(self, lattice: LatticeView, aircraft: tuple[Aircraft, ...], nominal: Mapping[int, int]) -> None:
        self._lattice = lattice
        self._aircraft = aircraft
        self._nominal = nominal

    @property
    def lattice(self) -> LatticeView:
        return self._lattice

    @property
    def aircraft(self) -> tuple[Aircraft, ...]:
        return self._aircraft

    def nominal(self, i: int) -> int:
        """``nav(p, h, dest)`` of airborne aircraft ``i`` (by its index); ``KeyError`` otherwise."""
        try:
            return self._nominal[i]
        except (KeyError, TypeError):
            raise KeyError(f"no airborne aircraft has index {i!r}") from None


#: A memo key: ``(index, position id, heading, destination id)`` per airborne aircraft, in
#: priority order — exactly what a view holds, so equal keys give equal views.
Key = tuple[tuple[int, int, int, int], ...]


@dataclass(frozen=True)
class _Where:
    """Where an answer was asked for: the scenario and the state (the step is found on error)."""

    scenario: Scenario
    state: State


class PluginResolver(Resolver):
    """A plug-in wrapped as a resolver: builds the view, checks and memoises the answers.

    ``spec`` is how it was named (``module:Class``, ``file.py:Class`` or an entry-point name),
    as errors quote it; :attr:`name` is the same with a file's path made absolute, which traces
    record so that ``check-trace`` can build it again.  ``plugin`` is the plug-in instance.
    Decisions depend on the aircraft's indices, so states are not shared between
    configurations (``canonical_states`` is false); the memo of decisions is.
    """

    canonical_states = False

    def __init__(self, plugin: Any, *, spec: str, name: str | None = None) -> None:
        self.plugin = plugin
        self.spec = spec
        # The name traces record: a file's path made absolute, so check-trace finds it from
        # any directory; an instance's own name (each plug-in has one).
        self.name = spec if name is None else name  # type: ignore[misc]
        self._decide: Callable[[View], Any] = plugin.decide
        self._memo: dict[Lattice, dict[Key, tuple[tuple[int, int], ...]]] = {}
        self._views: dict[Lattice, LatticeView] = {}
        self._last: tuple[Lattice | None, dict] = (None, {})
        self._last_view: tuple = (None, None, None)
        self._plan: tuple = (None, None)
        self.asked = 0  # calls of the plug-in's decide (the re-asks included)
        self.rechecked = 0  # views asked a second time

    def __reduce__(self):
        # A worker process rebuilds the plug-in from its spec (a class loaded from a file is
        # not importable by name); an instance that no spec names is pickled as it is.
        if self.spec.startswith("<"):
            return (_rebuild, (self.plugin, self.spec))
        return (_reload, (self.name, self.spec))

    def describe(self) -> dict | None:
        return None

    def options(self) -> dict:
        return {}

    # -- deciding ----------------------------------------------------------------------
    def decide(self, scenario: Scenario, state: State) -> Moves:
        lattice = scenario.lattice
        if lattice is self._last[0]:  # a lattice hashes all its coordinates: skip that per step
            memo = self._last[1]
        else:
            memo = self._memo.setdefault(lattice, {})
            self._last = (lattice, memo)
        if scenario is not self._plan[0]:  # a run asks step after step for one scenario
            self._plan = (scenario, _plan(scenario))
        key = _key(scenario, state, self._plan[1])
        answer = memo.get(key)
        if answer is None:
            answer = memo[key] = self._answer(lattice, key, _Where(scenario, state))
        moves: list[int | None] = [None] * scenario.n
        for k, move in answer:
            moves[k] = move
        return tuple(moves)

    def _view(self, lattice: Lattice, key: Key) -> View:
        if lattice is self._last_view[0]:
            lview, nav = self._last_view[1], self._last_view[2]
        else:
            lview = self._views.get(lattice)
            if lview is None:
                lview = self._views[lattice] = LatticeView(lattice)
            nav = nav_table(lattice)
            self._last_view = (lattice, lview, nav)
        coords = lattice.coords
        V = lattice.size
        aircraft = tuple(Aircraft(k, coords[p], coords[d], h) for k, p, h, d in key)
        nominal = {k: nav[(p * 6 + h) * V + d] for k, p, h, d in key}
        return View(lview, aircraft, nominal)

    def _ask(self, lattice: Lattice, key: Key, where: _Where) -> tuple[tuple[int, int], ...]:
        self.asked += 1
        try:
            raw = self._decide(self._view(lattice, key))
        except Exception as exc:  # the plug-in's own bug: its type and message, no traceback
            who = ", ".join(str(k) for k, *_ in key)
            raise self._error(where, f"aircraft {who}", f"decide raised {type(exc).__name__}: {_text(exc)}") from None
        try:
            return self._checked(lattice, key, raw, where)
        except PluginError:
            raise
        except Exception as exc:  # a mapping of the plug-in's own whose look-ups raise
            raise self._error(where, "every aircraft", f"reading the answer raised {type(exc).__name__}: "
                              f"{_text(exc)}") from None

    def _answer(self, lattice: Lattice, key: Key, where: _Where) -> tuple[tuple[int, int], ...]:
        answer = self._ask(lattice, key, where)
        if hash(key) % RECHECK_ONE_IN == 0:
            self.rechecked += 1
            again = self._ask(lattice, key, where)
            for (k, first), (_, second) in zip(answer, again):
                if first != second:
                    raise self._error(where, f"aircraft {k}", "two different answers for the same state "
                                      f"({_spell(first)}, then {_spell(second)}): decide must be a function of the view")
        return answer

    def _checked(self, lattice: Lattice, key: Key, raw: Any, where: _Where) -> tuple[tuple[int, int], ...]:
        """The answer as ``(index, move)`` in priority order, or the plug-in error it is."""
        if type(raw) is not dict and not isinstance(raw, Mapping):  # the ABC check is slow: dict first
            return self._fail(where, "every aircraft", f"decide returned {_short(raw)}, not a mapping from index to move")
        if len(raw) != len(key):
            wanted = {k for k, *_ in key}
            for k in raw:
                if k not in wanted or isinstance(k, bool):
                    return self._fail(where, f"aircraft {k!r}", "an extra aircraft in the answer (not airborne)")
        else:  # as many keys as aircraft: an extra key means a missing one too; say which is extra
            for k, *_ in key:
                if k not in raw:
                    wanted = {k for k, *_ in key}
                    extra = next((x for x in raw if x not in wanted or isinstance(x, bool)), None)
                    if extra is not None:
                        return self._fail(where, f"aircraft {extra!r}", "an extra aircraft in the answer (not airborne)")
        moves = []
        nbrs = lattice.neighbours
        for k, p, _, _ in key:
            if k not in raw:
                return self._fail(where, f"aircraft {k}", "missing from the answer")
            value = raw[k]
            if type(value) is int and 0 <= value <= 5:  # the common case, before the slower checks
                if nbrs[p * 6 + value] == NO_VERTEX:
                    return self._fail(where, f"aircraft {k}", f"move {value} from {lattice.coords[p]} is off the lattice")
                moves.append((k, value))
                continue
            if isinstance(value, str) and value == HOLD_ANSWER:
                moves.append((k, HOLD))
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= value <= 5:
                return self._fail(where, f"aircraft {k}", f"bad value {_short(value)} (a direction 0..5 or 'hold')")
            if nbrs[p * 6 + value] == NO_VERTEX:
                return self._fail(where, f"aircraft {k}", f"move {value} from {lattice.coords[p]} is off the lattice")
            moves.append((k, int(value)))
        return tuple(moves)

    def _fail(self, where: _Where, who: str, what: str):
        raise self._error(where, who, what)

    def _error(self, where: _Where, who: str, what: str) -> PluginError:
        conf = where.scenario.configuration.index
        return PluginError(f"plug-in {self.spec}: configuration {conf if conf is not None else '(unnumbered)'}, "
                           f"{self._step_of(where)}, {who}: {what}")

    def _step_of(self, where: _Where) -> str:
        """When ``where.state`` is reached: ``"t = 3"`` on the undisturbed run of its scenario,
        else ``"t = 3 under a disturbance"``, the earliest time any schedule of delays and
        non-compliance reaches it (SPEC §10).

        Time is not part of a state, so the step is found again when an error is raised,
        flying the scenario from ``t = 0`` with the answers already memoised: every state an
        engine reached before the failing one was answered, so only those are expanded.
        """
        scenario = where.scenario
        state, seen, t = initial_state(scenario), set(), 0
        while state not in seen and not state.all_landed:  # the undisturbed run: one path
            if state == where.state:
                return f"t = {t}"
            seen.add(state)
            moves = self._memoised(scenario, state)
            if moves is None:
                break
            result = step(scenario, state, moves, t)
            if result.losses:
                break
            state, t = result.state, t + 1
        t = self._disturbed_step_of(where)
        return "a state reached under a disturbance" if t is None else f"t = {t} under a disturbance"

    def _disturbed_step_of(self, where: _Where, limit: int = 200_000) -> int | None:
        """Breadth-first over every branch of every step (each aircraft flies its decision,
        is delayed, or flies nominal), memoised states only; ``None`` past ``limit`` states."""
        scenario = where.scenario
        nav, V = nav_table(scenario.lattice), scenario.lattice.size
        frontier, seen, t = [initial_state(scenario)], set(), 0
        while frontier and len(seen) < limit:
            following = []
            for state in frontier:
                if state == where.state:
                    return t
                moves = self._memoised(scenario, state)
                if moves is None or state in seen:
                    continue
                seen.add(state)
                options = []
                for k, move in enumerate(moves):
                    if move is None:
                        options.append((None,))
                        continue
                    p, h, d = state.positions[k], state.headings[k], scenario.destinations[k]
                    options.append(tuple({move, HOLD, nav[(p * 6 + h) * V + d]}))
                for choice in itertools.product(*options):
                    result = step(scenario, state, choice, t)
                    if not result.losses and not result.state.all_landed:
                        following.append(result.state)
            frontier, t = following, t + 1
        return None

    def _memoised(self, scenario: Scenario, state: State) -> Moves | None:
        """The memoised answer for ``state`` as moves, ``None`` if it was never answered."""
        answer = self._memo.get(scenario.lattice, {}).get(_key(scenario, state))
        if answer is None:
            return None
        moves: list[int | None] = [None] * scenario.n
        for k, move in answer:
            moves[k] = move
        return tuple(moves)


def _key(scenario: Scenario, state: State, plan: "tuple[tuple[int, ...], tuple[int, ...]] | None" = None) -> Key:
    """What a view of ``state`` holds, as a memo key (see :data:`Key`); ``plan`` is
    :func:`_plan` of ``scenario``, when the caller keeps it."""
    order, dests = _plan(scenario) if plan is None else plan
    pos, heads = state.positions, state.headings
    return tuple((k, pos[k], heads[k], dests[k]) for k in order if pos[k] is not None)


def _plan(scenario: Scenario) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """Every aircraft in priority order, and the destinations (both fixed for a scenario)."""
    return tuple(sorted(range(scenario.n), key=scenario.priorities.__getitem__)), scenario.destinations


def _reload(name: str, spec: str) -> PluginResolver:
    """The plug-in loaded again by its :attr:`~PluginResolver.name`, its errors quoting ``spec``."""
    resolver = load_plugin(name)
    resolver.spec = spec
    return resolver


def _rebuild(plugin: Any, spec: str) -> PluginResolver:
    return PluginResolver(plugin, spec=spec)


def wrap_plugin(plugin: Any) -> PluginResolver:
    """An instance given to the API (``check_safety(resolver=MyResolver())``), wrapped.

    Its spec is ``module:Class`` when its class can be imported by that name (traces then
    replay it), else ``<module.Class>`` (a class defined in ``__main__`` or loaded from a file).

    Raises
    ------
    PluginError
        If it has no ``decide`` method.
    """
    cls = type(plugin)
    if not callable(getattr(plugin, "decide", None)):
        raise PluginError(f"plug-in {cls.__qualname__}: it has no decide(view) method")
    module = cls.__module__
    importable = module != "__main__" and not module.startswith("aam_plugin_") and "<" not in cls.__qualname__
    spec = f"{module}:{cls.__qualname__}" if importable else f"<{module}.{cls.__qualname__}>"
    return PluginResolver(plugin, spec=spec)


def _spell(move: int) -> str:
    return "'hold'" if move == HOLD else str(move)


def _short(value: Any) -> str:
    try:
        text = repr(value)
    except Exception:  # a plug-in's object whose repr fails
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."


def _text(exc: BaseException) -> str:
    """An exception's message, even when its ``__str__`` fails."""
    try:
        return str(exc)
    except Exception:
        return f"<{type(exc).__name__} whose message cannot be shown>"


# -- loading ---------------------------------------------------------------------------------
def is_plugin_spec(name: str) -> bool:
    """Whether ``name`` has the shape of ``module:Class`` or ``file.py:Class``."""
    return isinstance(name, str) and ":" in name


def plugin_names() -> list[str]:
    """The names registered under the entry-point group :data:`GROUP`, sorted."""
    return sorted({ep.name for ep in _entry_points()})


def _entry_points():
    from importlib.metadata import entry_points

    return entry_points(group=GROUP)


def load_plugin(spec: str) -> PluginResolver:
    """Import the plug-in ``spec`` names, build it with no arguments and wrap it.

    Raises
    ------
    PluginError
        One line: the file or module does not exist or fails to import, it has no such
        class, the class has no ``decide``, or building it raised.
    """
    if is_plugin_spec(spec):
        where, _, cls_name = spec.rpartition(":")
        if not where or not cls_name:
            raise PluginError(f"plug-in {spec!r}: name it module:Class or path/to/file.py:Class")
        module = _import_file(spec, where) if _is_path(where) else _import_module(spec, where)
        cls = getattr(module, cls_name, None)
        if cls is None:
            raise PluginError(f"plug-in {spec}: {where} has no class {cls_name!r}")
        name = f"{Path(where).resolve()}:{cls_name}" if _is_path(where) else spec
    else:
        found = [ep for ep in _entry_points() if ep.name == spec]
        if not found:
            raise PluginError(f"plug-in {spec!r}: no entry point of that name in the group {GROUP!r}")
        try:
            cls = found[0].load()
        except Exception as exc:
            raise PluginError(f"plug-in {spec}: loading entry point {found[0].value} raised "
                              f"{type(exc).__name__}: {exc}") from None
        cls_name, name = getattr(cls, "__name__", spec), spec
    if not callable(getattr(cls, "decide", None)):
        raise PluginError(f"plug-in {spec}: {cls_name} has no decide(view) method")
    try:
        plugin = cls()
    except Exception as exc:
        raise PluginError(f"plug-in {spec}: building {cls_name}() raised {type(exc).__name__}: {_text(exc)}") from None
    return PluginResolver(plugin, spec=spec, name=name)


def _is_path(where: str) -> bool:
    return where.endswith(".py") or "/" in where or "\\" in where


def _import_file(spec: str, where: str):
    path = Path(where)
    if not path.is_file():
        raise PluginError(f"plug-in {spec}: no file {where}")
    # One module name per file, so that a forked worker finds the same module in sys.modules.
    name = "aam_plugin_" + hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    loader_spec = importlib.util.spec_from_file_location(name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise PluginError(f"plug-in {spec}: {where} is not a Python file")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module
    try:
        loader_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise PluginError(f"plug-in {spec}: importing {where} raised {type(exc).__name__}: {_text(exc)}") from None
    return module


def _import_module(spec: str, where: str):
    try:
        return importlib.import_module(where)
    except ModuleNotFoundError as exc:
        if exc.name and where.startswith(exc.name):
            raise PluginError(f"plug-in {spec}: no module named {where!r}") from None
        raise PluginError(f"plug-in {spec}: importing {where} raised ModuleNotFoundError: {exc}") from None
    except Exception as exc:
        raise PluginError(f"plug-in {spec}: importing {where} raised {type(exc).__name__}: {_text(exc)}") from None
