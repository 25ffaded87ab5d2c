"""One interface for every way of checking configurations, and a registry that picks by capability.

An :class:`Engine` takes a :class:`Request` (what to check and what the caller needs back)
and returns a :class:`Report` (the tally, the first violations, its own statistics).  It
may also stream one :class:`~checkers.results.ConfigResult` per configuration to
``on_result`` — only when the request asks for records.  Engines never print verdicts,
never choose exit codes and never parse arguments: the command-line modules do.

The registry (:data:`ENGINES`, in order of preference) is what ``--engine auto`` walks:
the first engine that is installed (:meth:`Engine.unavailable` is ``None``) and accepts
the request (:meth:`Engine.refuses` is ``None``) runs it, and :func:`choose` returns the
reasons every earlier engine was passed over, so the command can explain its choice —
in the manner of pySMT's solver factory.  A new engine is one module and one
:func:`register` call; no command-line code changes.

Invariants every engine keeps (tests pin them against the ``simulate`` engine):

* results are those of the reference simulator, configuration by configuration;
* ``on_result`` is called once per requested index, in the order of ``request.indices``;
* ``Report.violations[kind]`` lists the first violating indices of each kind, ascending,
  at least ``request.max_violations`` of them when that many exist.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Mapping, Sequence

from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.base import Resolver

from checkers.results import ConfigResult, Tally

__all__ = ["Request", "Report", "Engine", "ENGINES", "register", "engine_named", "choose", "EngineChoice"]


@dataclass(frozen=True, kw_only=True)
class Request:
    """What to check, and what the caller needs back.

    ``indices`` are canonical configuration indices (a ``range`` when exhaustive).
    ``records``: the caller needs every :class:`ConfigResult` (``--results``, ``--oracle``);
    an engine that can only summarise refuses such a request.  ``store``, ``scheduler`` and
    ``workers`` ask for the campaign layer; an in-process engine refuses them.
    ``options`` holds engine-specific settings (``depth`` and ``search`` of the SMT engine).
    """

    lattice: Lattice
    space: ConfigurationSpace
    resolver: Resolver
    resolver_name: str
    fuel: int
    min_len: int
    indices: Sequence[int]
    exhaustive: bool
    records: bool = False
    store: Any = None
    scheduler: str | None = None
    workers: int | None = None
    progress: bool = False
    max_violations: int = 5
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.space.n

    @property
    def local(self) -> bool:
        """No campaign layer asked for: no store, no scheduler, no explicit worker count."""
        return self.store is None and self.scheduler is None and self.workers is None


@dataclass
class Report:
    """What an engine found.

    ``tally`` is ``None`` for an engine that answers only whether a violation exists (a
    model checker searching the whole space at once); ``verdict`` is then the answer:
    ``"holds"``, ``"violation"`` or ``"unknown"``.  ``violations`` maps a trace kind
    (``loss_of_separation``, ``livelock``, ``fuel_emergency``) to violating indices.
    ``traces`` holds ready trace documents (``aam-trace/1``) an engine built itself (a
    model checker's counterexample that is not a configuration's run from t = 0).
    ``stats`` are the engine's own figures for the summary (states, memory, solver time).
    """

    tally: Tally | None
    first_violation: int | None = None
    violations: dict[str, list[int]] = field(default_factory=dict)
    traces: list[dict] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    verdict: str | None = None
    complete: bool = True


OnResult = Callable[[ConfigResult], None]


class Engine(ABC):
    """A way of checking configurations.  Subclasses set ``name`` and ``description``."""

    name: ClassVar[str]
    description: ClassVar[str]
    #: Taken by ``--engine auto`` (an engine that must be asked for by name sets False).
    automatic: ClassVar[bool] = True

    def unavailable(self) -> str | None:
        """Why this engine cannot run on this machine (a missing dependency), or ``None``."""
        return None

    def refuses(self, request: Request) -> str | None:
        """Why this engine cannot honour ``request`` (one line), or ``None`` if it can."""
        return None

    @abstractmethod
    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        """Check ``request``; stream records to ``on_result`` when ``request.records``."""


#: name -> engine, in order of preference for ``--engine auto``.
ENGINES: dict[str, Engine] = {}


def register(engine: Engine, *, before: str | None = None) -> Engine:
    """Add ``engine`` to the registry (last, or just before the engine named ``before``)."""
    if before is None or before not in ENGINES:
        ENGINES[engine.name] = engine
    else:
        items = list(ENGINES.items())
        at = [k for k, _ in items].index(before)
        items.insert(at, (engine.name, engine))
        ENGINES.clear()
        ENGINES.update(items)
    return engine


@dataclass(frozen=True)
class EngineChoice:
    """The engine picked for a request, and why each earlier one was passed over."""

    engine: Engine
    passed_over: tuple[tuple[str, str], ...] = ()

    def explain(self) -> str:
        """One line: ``auto: chose X (skipped Y: reason; Z: reason)``."""
        skipped = "; ".join(f"{name}: {why}" for name, why in self.passed_over)
        return f"auto: chose {self.engine.name}" + (f" (skipped {skipped})" if skipped else "")


def engine_named(name: str) -> Engine:
    """The registered engine ``name``; :class:`~models.errors.OptionError` if there is none."""
    from models.errors import OptionError

    _load_builtin()
    try:
        return ENGINES[name]
    except KeyError:
        raise OptionError(f"unknown engine {name!r} (available: auto, {', '.join(ENGINES)})") from None


def choose(request: Request, name: str = "auto") -> EngineChoice:
    """The engine that runs ``request``: ``name``, or with ``"auto"`` the first that can.

    A named engine that is not installed or cannot honour the request raises
    :class:`~models.errors.OptionError` with the reason (one line, exit 2).
    """
    from models.errors import OptionError

    _load_builtin()
    if name != "auto":
        engine = engine_named(name)
        why = engine.unavailable() or engine.refuses(request)
        if why:
            raise OptionError(f"--engine {name}: {why}")
        return EngineChoice(engine)
    passed: list[tuple[str, str]] = []
    for engine in ENGINES.values():
        if not engine.automatic:
            continue
        why = engine.unavailable() or engine.refuses(request)
        if why is None:
            return EngineChoice(engine, tuple(passed))
        passed.append((engine.name, why))
    raise OptionError("no engine can run this check: " + "; ".join(f"{n}: {w}" for n, w in passed))


#: The engines that ship with the toolkit, in order of preference for ``--engine auto``.
#: Each module defines one :class:`Engine` and calls :func:`register` on import.  A new
#: engine is one module in this package and one entry here.
BUILTIN = ()


def _load_builtin() -> None:
    # Imported here, not at the top, so that this module stays free of numpy, z3 and the
    # campaign layer until an engine is asked for.
    import importlib

    for module in BUILTIN:
        importlib.import_module(f"checkers.explore.engines.{module}")
