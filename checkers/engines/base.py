"""One interface for every way of checking configurations, and a registry that picks by capability.

An :class:`Engine` takes a :class:`Request` (what to check and what the caller needs back)
and returns a :class:`Report` (the tally, the first violations, its own statistics).  It
may also stream one :class:`~checkers.results.ConfigResult` per configuration to
``on_result`` — only when the request asks for records.  Engines never print, never
choose exit codes and never parse arguments: the command-line modules do.  An engine
renders its own figures as text lines (:meth:`Engine.stats_lines`, :meth:`Engine.headline`),
which the command prints without knowing them.

The registry (:data:`ENGINES`, in order of preference) is what ``--engine auto`` walks:
the first engine that is installed (:meth:`Engine.unavailable` is ``None``), accepts
the request (:meth:`Engine.refuses` is ``None``) and is not a worse choice than a later
one for it (:meth:`Engine.declines` is ``None``) runs it, and :func:`choose` returns the
reasons every earlier engine was passed over, so the command can explain its choice —
in the manner of pySMT's solver factory.  An engine asked for by name is checked only
for the first two (and must list every ``Request.options`` key it is given in
:attr:`Engine.options`).  A new engine is one module and one entry in :data:`BUILTIN`; no
command-line code changes.

Two shapes of engine, one :class:`Report`:

* a *tally* engine checks configurations one by one (or in arrays): ``Report.tally`` is
  the SPEC §8 tally, ``violations`` the first violating indices per kind (the command
  re-simulates them to write traces), and with ``request.records`` every result is
  streamed to ``on_result``;
* a *verdict* engine searches the space at once (a model checker): ``Report.tally`` is
  ``None``, ``verdict`` says ``"holds"``, ``"violation"`` or ``"unknown"``, ``traces``
  holds its own counterexample documents and ``stats`` its own counts.  It refuses
  requests for records.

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

from models.dynamics import Run
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.base import Resolver

from checkers.interrupts import ChunkInterrupts  # noqa: F401 - re-exported: the engines' name for it
from checkers.results import ConfigResult, Tally
from checkers.vocabulary import (  # noqa: F401 - re-exported: the engines' names for them
    DISTURBANCE_OPTIONS,
    HOLDS,
    OPTION_NAMES,
    UNKNOWN,
    VIOLATION,
    spell,
)

__all__ = ["margin_refusal", "plugin_refusal", "Request", "Report", "ReadyTrace", "Engine", "ENGINES", "BUILTIN", "Recorder", "register",
           "engine_named", "engine_options", "load_builtin", "choose", "EngineChoice", "HOLDS", "VIOLATION", "UNKNOWN",
           "EXPLORER_MAX_CONFIGURATIONS", "OPTION_NAMES", "spell", "ChunkInterrupts"]



#: The explorer holds every distinct state in memory: ~3.7 GiB for the 3.5 million
#: configurations of N = 6 on hex:2.  Past this many configurations ``--engine auto``
#: leaves the space to the simulator, whose memory does not grow with the space.
EXPLORER_MAX_CONFIGURATIONS = 4_000_000


@dataclass(frozen=True, kw_only=True)
class Request:
    """What to check, and what the caller needs back; validated when built.

    ``space`` says where (its ``lattice``, ``n`` and ``min_len``), ``resolver`` how
    (its ``name``), ``fuel`` how long.  ``indices`` are canonical configuration indices
    (default: the whole space, ``range(len(space))``; the request is then
    :attr:`exhaustive`).  ``records``: the caller needs every :class:`ConfigResult`
    (``results`` or ``oracle`` in a check); an engine that can only summarise refuses such a
    request.  ``store``, ``scheduler`` and ``workers`` ask for the campaign layer; an
    in-process engine refuses them.  ``options`` holds engine-specific settings (``depth``
    and ``smt_search`` of the SMT engine); an engine refuses options it does not list in
    :attr:`Engine.options`.  ``margins``: every result carries its ``min_distance`` and the
    tally the smallest over the safe configurations (``--margins``); ``min_distance``: the
    min-distance rule ``D`` (``0 < D ≤ 1``, ``--min-distance``): closer than ``D`` edge
    lengths along the segments is a loss of separation (kind ``"distance"``).  An engine
    that cannot honour either refuses the request (:func:`margin_refusal`).

    Its values are taken as given: the options of a check are checked once, before a
    request is built (:func:`checkers.api.resolve_safety`).  Only its indices are checked
    against its space at construction (:class:`~models.errors.ConfigurationError`, an index
    outside it; :math:`O(1)` for a ``range`` of indices, :math:`O(K)` for a list of ``K``),
    as they are what an engine unranks.
    """

    space: ConfigurationSpace
    resolver: Resolver
    fuel: int
    indices: Sequence[int] = None  # type: ignore[assignment]  # None: the whole space
    records: bool = False
    store: Any = None
    scheduler: str | None = None
    workers: int | None = None
    progress: bool = False
    max_violations: int = 5
    options: Mapping[str, Any] = field(default_factory=dict)
    margins: bool = False
    min_distance: float | None = None
    #: SPEC §10: :class:`~models.disturbance.Delays` or :class:`~models.disturbance.NonCompliance`,
    #: or ``None`` for the perfect world.  An engine that does not list its kind in
    #: :attr:`Engine.disturbances` refuses the request.
    disturbance: Any = None

    def __post_init__(self) -> None:
        from models.errors import ConfigurationError

        size = self.space.count
        if self.indices is None:
            object.__setattr__(self, "indices", range(size))
        indices = self.indices
        if isinstance(indices, range):
            low, high = (indices[0], indices[-1]) if len(indices) else (0, -1)
            low, high = min(low, high), max(low, high)
        elif len(indices):
            low, high = min(indices), max(indices)
        else:
            low, high = 0, -1
        if len(indices) and (low < 0 or high >= size):
            bad = low if low < 0 else high
            raise ConfigurationError(f"configuration index {bad} is outside the space of {size:,} (0..{size - 1:,})")

    @property
    def lattice(self) -> Lattice:
        return self.space.lattice

    @property
    def n(self) -> int:
        return self.space.n

    @property
    def min_len(self) -> int:
        return self.space.min_len

    @property
    def resolver_name(self) -> str:
        """The resolver's registry name (:attr:`Resolver.name`)."""
        return self.resolver.name

    @property
    def exhaustive(self) -> bool:
        """Every configuration of the space, in canonical order (``indices`` is the whole range)."""
        return isinstance(self.indices, range) and self.indices == range(self.space.count)

    @property
    def total(self) -> int:
        return len(self.indices)

    @property
    def local(self) -> bool:
        """No campaign layer asked for: no store, no scheduler, no explicit worker count."""
        return self.store is None and self.scheduler is None and self.workers is None


def margin_refusal(request: "Request", engine: str) -> str | None:
    """The refusal of an engine that knows no continuous geometry (a model checker)."""
    if request.min_distance is not None:
        return f"the {engine} encoding knows lattice separation only, not the {{min_distance}} rule"
    if request.margins:
        return f"the {engine} encoding does not measure {{margins}} (min_distance)"
    return None


def plugin_refusal(request: "Request", engine: str) -> str | None:
    """The refusal of an engine that encodes the built-in rules, asked to run a plug-in (SPEC §12)."""
    from resolvers.plugin import PluginResolver

    if isinstance(request.resolver, PluginResolver):
        return (f"the {engine} encodes the built-in rule tables, and a plug-in resolver ({request.resolver_name}) "
                "decides in Python code it cannot translate: use the explicit or simulate engine")
    return None


@dataclass(frozen=True)
class ReadyTrace:
    """A counterexample document (``aam-trace/1``) an engine built itself.

    ``index`` is the configuration it starts from, if it is one (names the file).
    """

    kind: str
    document: dict
    index: int | None = None


@dataclass
class Report:
    """What an engine found: numbers, never text (its engine's :meth:`Engine.stats_lines` renders them).

    ``tally`` is ``None`` for an engine that answers only whether a violation exists (a
    model checker searching the whole space at once); ``verdict`` is then the answer:
    ``"holds"``, ``"violation"`` or ``"unknown"``.  ``violations`` maps a trace kind
    (``loss_of_separation``, ``livelock``, ``fuel_emergency``) to violating indices.
    ``runs`` maps some of those indices to their run when the engine has it (the trace
    writer re-simulates the others).  ``traces`` holds ready trace documents an engine
    built itself (a model checker's counterexample that is not a configuration's run
    from t = 0).  ``stats`` are the engine's own figures, merged into the ``--json``
    summary under keys of their own (``explorer``, ``kernel``, ``spin``, or the SMT
    engine's ``search``, ``depth``, ``events_within_depth``, ...).  ``depth`` is set by a
    bounded search: its verdict says nothing about runs beyond ``depth`` steps (``None``:
    every run was followed to its end).  ``complete`` is False when the run was
    interrupted (the figures are partial).
    """

    tally: Tally | None
    first_violation: int | None = None
    violations: dict[str, list[int]] = field(default_factory=dict)
    runs: dict[int, Run] = field(default_factory=dict)
    traces: list[ReadyTrace] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    verdict: str | None = None
    depth: int | None = None
    complete: bool = True
    #: Under a disturbance (SPEC §10): the first non-robust
    #: :class:`~models.disturbance.RobustResult` of each kind (``loss_of_separation``,
    #: ``fuel_emergency``), up to ``request.max_violations``; the command re-flies them to
    #: write witness traces.  ``violations`` then stays empty.
    witnesses: dict[str, list] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict is None and self.tally is not None:
            self.verdict = VIOLATION if self.tally.violations else HOLDS
        if self.verdict not in (HOLDS, VIOLATION, UNKNOWN):
            raise ValueError(f"verdict must be holds, violation or unknown, not {self.verdict!r}")


OnResult = Callable[[ConfigResult], None]


class Recorder:
    """What a tally engine keeps of a stream of results: tally, first violations, records.

    ``add`` each result in order; :meth:`report` turns them into a :class:`Report`.
    Forwards each result to ``on_result`` when the request asks for records.
    """

    def __init__(self, request: Request, on_result: OnResult | None) -> None:
        self.tally = Tally(request.lattice)
        self.first_violation: int | None = None
        self.violations: dict[str, list[int]] = {}
        self._limit = request.max_violations
        self._on_result = on_result if request.records else None

    def add(self, result: ConfigResult) -> None:
        self.tally.add(result)
        if self._on_result is not None:
            self._on_result(result)
        kind = result.violation
        if kind is None:
            return
        if self.first_violation is None:
            self.first_violation = result.index
        seen = self.violations.setdefault(kind, [])
        if len(seen) < self._limit:
            seen.append(result.index)

    def report(self, *, complete: bool = True, stats: dict | None = None) -> Report:
        return Report(self.tally, self.first_violation, self.violations, stats=stats or {}, complete=complete)


class Engine(ABC):
    """A way of checking configurations.  Subclasses set ``name`` and ``description``."""

    name: ClassVar[str]
    description: ClassVar[str]
    #: Taken by ``--engine auto`` (an engine that must be asked for by name sets False).
    automatic: ClassVar[bool] = True
    #: The keys of ``Request.options`` this engine reads (any other is refused).
    options: ClassVar[frozenset[str]] = frozenset()
    #: The disturbance kinds of SPEC §10 it honours (``"delay"``, ``"noncompliant"``).
    disturbances: ClassVar[frozenset[str]] = frozenset()

    def unavailable(self) -> str | None:
        """Why this engine cannot run on this machine (a missing dependency), or ``None``."""
        return None

    def refuses(self, request: Request) -> str | None:
        """Why this engine cannot honour ``request`` (one line), or ``None`` if it can.

        A reason names the options it is about in braces, ``{records}``, ``{store}``,
        ``{sample:K}`` (:data:`OPTION_NAMES`), never a command-line flag: the caller spells
        them (:func:`spell`; ``check-safety`` prints ``--results, --oracle``, ``--store``).
        The same holds for :meth:`declines` and :meth:`unavailable`.
        """
        return None

    def declines(self, request: Request) -> str | None:
        """Why ``--engine auto`` should leave ``request`` to a later engine, or ``None``.

        For requests the engine could run but not well (too much memory, no faster than
        the next one).  Not consulted when the engine is asked for by name.
        """
        return None

    def refusal(self, request: Request) -> str | None:
        """:meth:`refuses`, after an option of ``request.options`` this engine does not read."""
        extra = sorted(set(request.options) - self.options)
        if extra:
            return _option_owner(extra[0])
        if request.disturbance is not None:
            kind = request.disturbance.as_dict()["kind"]
            if kind not in self.disturbances:
                option = DISTURBANCE_OPTIONS.get(kind, "{noncompliant}")
                section = "SPEC §13" if kind in ("lost", "equipage") else "SPEC §10"
                return f"does not model disturbances ({option}, {section})"
        return self.refuses(request)

    @abstractmethod
    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        """Check ``request``; stream records to ``on_result`` when ``request.records``."""

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        """The readable lines of this engine's own figures (``report.stats``), ``[]`` for none.

        ``check-safety`` prints them under its tally, whatever the engine (it knows none of
        their keys): a new engine's output is part of its module.  Lines start with two spaces
        and align their numbers at column 23, as the tally's do.
        """
        return []

    def headline(self, request: Request, report: Report) -> str | None:
        """The verdict line of a report whose verdict says more than a tally's (a model checker's:
        bounded, exhaustive, cut short), or ``None`` for the command's own line."""
        return None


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
    """The engine picked for a request, and why each earlier one was passed over.

    ``automatic``: picked by ``--engine auto`` (else asked for by name).
    """

    engine: Engine
    passed_over: tuple[tuple[str, str], ...] = ()
    automatic: bool = False

    def explain(self) -> str:
        """One line: ``auto: chose X (skipped Y: reason; Z: reason)``.

        The reasons name options in braces (``{store}``), as every message does: whoever
        prints the line spells them (:func:`spell`; ``check-safety`` prints ``--store``).
        """
        skipped = "; ".join(f"{name}: {why}" for name, why in self.passed_over)
        return f"auto: chose {self.engine.name}" + (f" (skipped {skipped})" if skipped else "")

    def as_dict(self) -> dict:
        """The ``engine_choice`` key of a summary, the reasons' options read by their names
        (``store``; :func:`spell` without a spelling).  A command that spells them as its flags
        does so from :attr:`passed_over`."""
        return {"engine": self.engine.name, "auto": self.automatic,
                "skipped": [{"engine": name, "reason": spell(why)} for name, why in self.passed_over]}


#: An option named in a reason: ``{records}``, or ``{sample:K}`` with a placeholder value.
def _option_owner(key: str) -> str:
    owners = [e.name for e in ENGINES.values() if key in e.options]
    return f"{{{key}}} is an option of {{engine}} {' or '.join(owners) or '(none)'}"


def engine_options() -> frozenset[str]:
    """Every engine-specific option of the registered engines (the ``Request.options`` keys)."""
    load_builtin()
    return frozenset().union(*(e.options for e in ENGINES.values()))


def engine_named(name: str) -> Engine:
    """The registered engine ``name``; :class:`~models.errors.OptionError` if there is none."""
    from models.errors import OptionError

    load_builtin()
    try:
        return ENGINES[name]
    except KeyError:
        raise OptionError(f"unknown engine {name!r} (available: auto, {', '.join(ENGINES)})") from None


def choose(request: Request, name: str = "auto") -> EngineChoice:
    """The engine that runs ``request``: ``name``, or with ``"auto"`` the first that can.

    A named engine that is not installed or cannot honour the request raises
    :class:`~models.errors.OptionError` with the reason (one line, exit 2), its options in
    braces (the error's reader spells them).  The choice keeps the reasons unspelled.
    """
    from models.errors import OptionError

    load_builtin()
    if name != "auto":
        engine = engine_named(name)
        why = engine.unavailable() or engine.refusal(request)
        if why:
            raise OptionError(f"{{engine}} {name}: {why}")
        return EngineChoice(engine)
    for key in request.options:  # an option only engines asked for by name read: say which
        if not any(e.automatic and key in e.options for e in ENGINES.values()):
            raise OptionError(_option_owner(key))
    passed: list[tuple[str, str]] = []
    for engine in ENGINES.values():
        if not engine.automatic:
            continue
        # What the request alone decides first: unavailable() may import a heavy dependency
        # (the kernel's numba, ~0.2-0.8 s) that a declined engine never needs.
        why = engine.refusal(request) or engine.declines(request) or engine.unavailable()
        if why is None:
            return EngineChoice(engine, tuple(passed), automatic=True)
        passed.append((engine.name, why))
    raise OptionError("no engine can run this check: "
                      + "; ".join(f"{n}: {w}" for n, w in passed))


#: The engines that ship with the toolkit, in order of preference for ``--engine auto``.
#: Each module defines one :class:`Engine` and calls :func:`register` on import.  A new
#: engine is one module in this package and one entry here.
BUILTIN = ("kernel", "summary", "explicit", "simulate", "smt", "spin")


def load_builtin() -> None:
    """Import the engines of :data:`BUILTIN` (each registers itself), once."""
    # Imported here, not at the top, so that this module stays free of numpy, z3 and the
    # campaign layer until an engine is asked for.
    import importlib

    for module in BUILTIN:
        if module not in _LOADED:
            importlib.import_module(f"checkers.engines.{module}")
            _LOADED.add(module)


_LOADED: set[str] = set()
