"""check_safety: the options of a check (one frozen dataclass, validated once), its run, and its report."""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, NoReturn

from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION
from models.errors import OptionError

from checkers import limits
from checkers.api._common import _T, _html_table, _lattice, _whole
from checkers.vocabulary import INTERRUPTED, VIOLATION

if TYPE_CHECKING:
    from models.disturbance import Disturbance



#: Keys of :meth:`SafetyReport.to_dict` whose values are measurements of the run (time,
#: memory, rates), not results: two runs of the same check differ only in these (at any
#: depth of the dictionary).
VARYING_KEYS = frozenset({
    "elapsed_seconds", "compute_seconds_mean", "states_per_second", "peak_memory_mb", "us_per_configuration",
    "compile_seconds", "solver_seconds", "pan_seconds", "memory_mb", "seconds", "mip_seconds_mean", "threads",
    "version",
})

KINDS = (LOSS_OF_SEPARATION, LIVELOCK, FUEL_EMERGENCY)


# -- options ------------------------------------------------------------------------------




#: Options that are paths (text or :class:`os.PathLike`), checked before any is opened.
PATH_OPTIONS = ("results", "traces", "store")

@dataclass(frozen=True, kw_only=True)
class SafetyOptions:
    """Everything :func:`check_safety` (and ``check-safety``) takes; ``None`` means the default.

    ``lattice`` is a spec (``hex:2``, ``para:5x4``), a JSON vertex file or a
    :class:`~models.lattice.Lattice`; ``rules`` a rules file (TOML or JSON) or a
    :class:`~resolvers.rules.RightOfWay`.  ``results`` (a ``.jsonl`` path), ``traces`` (a
    folder) and ``store`` (an SQLite file) are outputs, checked before anything runs.
    """

    n: int = 3
    lattice: Any = "hex:2"
    resolver: str = "implicit"
    rules: Any = None
    fuel: int = 20
    min_len: int = 4
    engine: str = "auto"
    depth: int | None = None
    smt_search: str | None = None
    results: Any = None
    traces: Any = None
    max_traces: int | None = None
    sample: int | None = None
    seed: int | None = None
    workers: int | None = None
    scheduler: str | None = None
    store: Any = None
    all_priorities: bool = False
    oracle: bool = False
    solver: str | None = None
    time_limit: float | None = None
    progress: bool = False
    #: Continuous margins (docs/margins.md): ``margins`` measures each run's ``min_distance``
    #: (records, summary); ``min_distance`` (``0 < D ≤ 1``) makes closer than ``D`` edges a loss.
    margins: bool = False
    min_distance: float | None = None
    #: SPEC §10: at most K delays per schedule (worst case), an integer >= 1.
    delays: int | None = None
    #: SPEC §10: one non-compliant aircraft, ``"any"`` (each in turn) or an aircraft number.
    noncompliant: int | str | None = None
    #: SPEC §13: the equipped aircraft, a list of indices (the others follow the implicit rules)
    #: or ``"mixed"`` (every non-empty proper subset in turn); with the implicit or collaborative resolver.
    equipped: Any = None
    #: SPEC §13: at most K lost coordination rounds per schedule (worst case), an integer >= 1.
    lost_messages: int | None = None
    #: Statistical model checking (docs/smc.md): ``smc`` with one of ``epsilon``, ``max_p_los``,
    #: ``relative_error``; ``confidence`` (0.95), ``indifference`` (R/10), ``max_samples`` (10⁶).
    smc: bool = False
    confidence: float | None = None
    epsilon: float | None = None
    max_p_los: float | None = None
    indifference: float | None = None
    relative_error: float | None = None
    max_samples: int | None = None
    #: SPEC §11: holds for the collaborative resolvers (a hold is every aircraft's last option)
    #: and the strategic MIP (waiting arcs); the implicit rules take the rules file's ``hold`` key.
    holds: bool = False


#: Defaults of the options that are refused where they would be ignored (``None`` = not given).
DEFAULTS: dict[str, Any] = {"max_traces": 5, "seed": 0, "solver": "cbc", "time_limit": 60.0}
SOLVERS = ("cbc", "highs")
SMT_SEARCHES = ("configurations", "symbolic")
#: The resolvers that take ``holds`` (SPEC §11).
HOLDS_RESOLVERS = ("collaborative", "collaborative-greedy", "strategic")




#: Options that are flags: ``True`` or ``False`` (``"yes"`` is refused, never read as true).
FLAGS = ("all_priorities", "oracle", "progress", "margins", "holds")


def safety_options(options: SafetyOptions) -> SafetyOptions:
    """``options`` checked and with their defaults; :class:`OptionError` for the first problem.

    The checks of :func:`resolve_safety` without building anything: an option this run
    cannot honour is an error (one line), never silently ignored.  Engine-specific options
    (``depth``, ``smt_search``) are the engine registry's to refuse.

    Parameters
    ----------
    options : SafetyOptions
        The options as given (``None`` for "the default").

    Returns
    -------
    SafetyOptions
        The same options with every default filled in.

    Raises
    ------
    OptionError, ConfigurationError
        The first option out of range or inconsistent with another, naming it in braces.

    Examples
    --------
    >>> safety_options(SafetyOptions(n=3)).fuel
    20
    """
    return _checked(options)[0]


def _checked(options: SafetyOptions) -> tuple[SafetyOptions, Disturbance | None, tuple[int, ...] | str | None]:
    """``options`` checked, with their defaults, their disturbance and their equipage, each built once."""
    o = options
    for name in ("n", "fuel", "min_len"):
        _whole(getattr(o, name), name, 1)
    for name in FLAGS:
        limits.flag(getattr(o, name), name=name)
    for name in PATH_OPTIONS:
        value = getattr(o, name)
        if value is not None and not isinstance(value, (str, os.PathLike)):
            raise OptionError(f"{{{name}}} must be a path (str or os.PathLike), not {type(value).__name__}")
    for name, minimum in (("sample", 1), ("workers", 1), ("depth", 1), ("max_traces", 0)):
        if getattr(o, name) is not None:
            _whole(getattr(o, name), name, minimum)
    if o.seed is not None and (isinstance(o.seed, bool) or not isinstance(o.seed, int)):
        raise OptionError(f"{{seed}} must be a whole number, not {o.seed!r}")
    if o.time_limit is not None and (isinstance(o.time_limit, bool) or not isinstance(o.time_limit, (int, float))
                                     or not math.isfinite(o.time_limit) or o.time_limit <= 0):
        raise OptionError(f"{{time_limit}} must be a positive number of seconds, not {o.time_limit!r}")
    if o.solver is not None and o.solver not in SOLVERS:
        raise OptionError(f"{{solver}} must be one of {', '.join(SOLVERS)}, not {o.solver!r}")
    if o.smt_search is not None and o.smt_search not in SMT_SEARCHES:
        raise OptionError(f"{{smt_search}} must be one of {', '.join(SMT_SEARCHES)}, not {o.smt_search!r}")
    if not isinstance(o.engine, str) or not (isinstance(o.resolver, str) or _resolver_object(o.resolver)):
        raise OptionError("{engine} is a name, {resolver} a name or a resolver object (a plug-in instance with "
                                "decide(view), docs/plugins.md)")
    if o.max_traces is not None and o.traces is None:
        raise OptionError("{max_traces} limits {traces}: give {traces:DIR} too")
    if o.seed is not None and o.sample is None and not o.smc:
        raise OptionError("{seed} is the seed of {sample}: give {sample:K} too")
    if o.resolver != "strategic" and not o.oracle:
        for name in ("solver", "time_limit"):
            if getattr(o, name) is not None:
                raise OptionError(f"{{{name}}} is for the strategic resolver and {{oracle}} only")
    if o.holds and o.resolver not in HOLDS_RESOLVERS:
        raise OptionError(f"{{holds}} is for the {', '.join(HOLDS_RESOLVERS)} resolvers, not {o.resolver!r}"
                                + (" (the implicit rules hold by the rules file's key hold = \"fallback\" or "
                                   "\"give_way\", SPEC §11)" if o.resolver == "implicit" else ""))
    if o.min_distance is not None:
        from models.geometry import parse_min_distance

        limits.number(o.min_distance, name="min_distance")  # a number, not its text
        o = replace(o, min_distance=parse_min_distance(o.min_distance, name="{min_distance}"))
    equipage = _check_equipage(o) if o.equipped is not None or o.lost_messages is not None else None
    disturbance = None
    if o.delays is not None or o.noncompliant is not None or _worst_case_13(o):
        disturbance = _disturbance(o)
        if o.delays is not None:
            limits.check_delays(o.delays, n=o.n, fuel=o.fuel)
        which = ("{delays}" if o.delays is not None else "{noncompliant}" if o.noncompliant is not None
                 else "{lost_messages}" if o.lost_messages is not None else "{equipped} mixed")
        for name in ("all_priorities", "oracle"):
            if getattr(o, name):
                raise OptionError(f"{which} checks the canonical priorities in an imperfect world: it takes "
                                        f"no {{{name}}}")
        for name in ("margins", "min_distance"):  # no disturbance engine measures continuous distances yet
            if getattr(o, name):
                raise OptionError(f"{which} is checked on the lattice's separation only: it takes no "
                                        f"{{{name}}} (continuous margins are measured in a perfect world)")
    if o.all_priorities:
        for name in ("results", "store", "scheduler", "workers", "oracle", "margins", "min_distance"):
            if getattr(o, name):
                raise OptionError(f"{{all_priorities}} runs the explicit-state explorer in this process: it "
                                        f"takes no {{{name}}} (it has no per-configuration records and no campaign "
                                        "layer)")
    if o.scheduler is not None:
        from checkers.campaigns.executors import parse_scheduler_address

        parse_scheduler_address(o.scheduler)
        if o.workers is not None:
            raise OptionError("{workers} and {scheduler} are exclusive: the cluster decides its workers")
    if o.workers is not None:
        from checkers.campaigns.executors import MAX_LOCAL_WORKERS

        if o.workers > MAX_LOCAL_WORKERS:
            raise OptionError(f"{{workers}} {o.workers}: at most {MAX_LOCAL_WORKERS} local processes")
    return replace(o, **{k: v for k, v in DEFAULTS.items() if getattr(o, k) is None}), disturbance, equipage


def _check_outputs(o: SafetyOptions) -> None:
    """Every output path refused now, not after the run: a directory, a missing or read-only
    directory, a store that is not ours or is in use, two outputs that are one file, an output
    that is an input (``store X, results X``, ``results rules.toml``)."""
    from checkers.atomic import check_distinct, check_output_dir, check_output_file

    if o.results is not None:
        check_output_file(o.results, option="{results}")
    if o.traces is not None:
        check_output_dir(o.traces, option="{traces}")
    if o.store is not None:
        from checkers.campaigns.store import check_store_path

        check_store_path(o.store)
    path_like = (str, Path)
    check_distinct(outputs={"{results}": o.results, "{store}": o.store,
                            "{traces}": o.traces},
                   inputs={"{rules}": o.rules if isinstance(o.rules, path_like) else None,
                           "{lattice}": o.lattice if isinstance(o.lattice, path_like) else None})




def _resolver_object(value: Any) -> bool:
    """Whether ``resolver=`` is an object, not a name: a :class:`~resolvers.base.Resolver` or
    a plug-in instance (anything with a ``decide`` method, SPEC §12)."""
    return not isinstance(value, str) and callable(getattr(value, "decide", None))


def _rules(o: SafetyOptions) -> Any:
    """The :class:`~resolvers.rules.RightOfWay` of ``rules`` (a file is read once), ``None`` without."""
    from resolvers.rules import RightOfWay, load_rules

    if _resolver_object(o.resolver) and o.rules is not None:  # SPEC §12: an instance brings its own
        raise OptionError("rules are for the implicit resolver, not a resolver object")
    if o.rules is None or isinstance(o.rules, RightOfWay):
        return o.rules
    if isinstance(o.rules, (str, Path)):
        return load_rules(str(o.rules))
    raise OptionError(f"rules must be a rules file or a RightOfWay, not {type(o.rules).__name__}")


def _resolver(o: SafetyOptions, rules: Any, equipage: tuple[int, ...] | str | None) -> Any:
    """The resolver of the options, its ``rules`` loaded and its ``equipage`` checked (:func:`_checked`)."""
    from resolvers.base import Resolver
    from resolvers.plugin import wrap_plugin
    from resolvers.registry import make_resolver

    if _resolver_object(o.resolver):  # SPEC §12: an instance, checked like a named plug-in
        return o.resolver if isinstance(o.resolver, Resolver) else wrap_plugin(o.resolver)
    options: dict[str, Any] = {} if rules is None else {"rules": rules}
    if o.resolver == "strategic":  # the planner must know the fuel it plans within
        options.update(fuel=o.fuel, solver=o.solver, time_limit=o.time_limit)
    if o.holds:
        options["holds"] = True
    if equipage is not None:  # SPEC §13: a mixed fleet (lost rounds alone: everyone equipped)
        # "mixed": the baseline fleet is nobody equipped (the undisturbed outcomes); each set is tried in turn.
        return make_resolver("mixed", equipped=[] if equipage == "mixed" else list(equipage), **options)
    return make_resolver(o.resolver, **options)


#: The resolvers a mixed fleet mixes (SPEC §13): ``--equipped`` defines the fleet with either.
EQUIPAGE_RESOLVERS = ("implicit", "collaborative")


def _worst_case_13(o: SafetyOptions) -> bool:
    """A worst case of SPEC §13 is asked for: lost rounds, or every mixed equipage."""
    return o.lost_messages is not None or o.equipped == "mixed"


def equipped_list(equipped: Any, n: int) -> tuple[int, ...] | str:
    """``equipped`` (``"mixed"`` or a list of aircraft indices) checked against ``n`` aircraft.

    Raises
    ------
    OptionError
        An empty list, a duplicate, an index that is not an aircraft of N = ``n``, or anything else.
    """
    if equipped == "mixed":
        return "mixed"
    if isinstance(equipped, (str, bytes)) or not isinstance(equipped, (list, tuple)):
        raise OptionError(f"{{equipped}} {limits.brief(equipped)}: give 'mixed' or a list of aircraft "
                                f"numbers 0..{n - 1} such as 0,2")
    if not equipped:
        raise OptionError("{equipped}: the list is empty (name at least one aircraft, or leave the option out "
                                "for the implicit resolver)")
    seen: list[int] = []
    for k in equipped:
        i = _as_int(k)
        if i is None or not 0 <= i < n:
            raise OptionError(f"{{equipped}} {limits.brief(k)}: not an aircraft of N={n} (aircraft are "
                                    f"numbered 0..{n - 1})")
        if i in seen:
            raise OptionError(f"{{equipped}}: aircraft {i} is listed twice")
        seen.append(i)
    return tuple(sorted(seen))


def _check_equipage(o: SafetyOptions) -> tuple[int, ...] | str:
    """The options of SPEC §13 (``equipped``, ``lost_messages``) with the rest, one line each; the
    equipped aircraft (sorted indices, or ``"mixed"``; everyone with the collaborative resolver)."""
    def fail(reason: str) -> NoReturn:
        raise OptionError(reason)

    equipage: tuple[int, ...] | str = tuple(range(o.n))  # lost rounds alone: the collaborative fleet
    if o.equipped is not None:
        equipage = equipped_list(o.equipped, o.n)
        if o.equipped == "mixed" and o.n < 2:
            fail("{equipped} mixed tries every non-empty proper subset of the aircraft: N=1 has none (give N >= 2)")
        if o.resolver not in EQUIPAGE_RESOLVERS:
            fail(f"{{equipped}} defines a fleet of implicit and collaborative aircraft (SPEC §13): it takes "
                 f"{{resolver}} implicit (the default) or collaborative, not {o.resolver!r}")
        if o.all_priorities:
            fail("{equipped} names aircraft by their canonical priority: it takes no {all_priorities}")
    if o.holds and (o.equipped is not None or o.lost_messages is not None):
        fail("{holds} is not defined for a mixed fleet: SPEC §13 gives each unequipped aircraft one fixed option "
             "in the round and §11 no hold among them; check the collaborative round with {holds} alone")
    if o.lost_messages is not None:
        budget = _as_int(o.lost_messages)
        if budget is None or budget < 1:
            fail(f"{{lost_messages}} {limits.brief(o.lost_messages)}: K must be an integer >= 1 (at most K lost "
                 "rounds per schedule)")
        limits.check_delays(budget, n=o.n, fuel=o.fuel, name="lost_messages")
        if o.equipped is None and o.resolver != "collaborative":
            fail("{lost_messages} loses coordination messages, which only equipped aircraft send: give "
                 "{resolver} collaborative or {equipped} LIST")
        if o.equipped == "mixed":
            fail("{lost_messages} takes one equipped set ({equipped} LIST), not mixed: the worst case over "
                 "equipage and over lost rounds are two searches, run them one at a time")
        if o.delays is not None or o.noncompliant is not None:
            fail("{lost_messages} is not combined with {delays} or {noncompliant}: SPEC §13 does not define a "
                 "schedule of lost rounds and delays together; check one disturbance at a time")
    if o.equipped == "mixed" and (o.delays is not None or o.noncompliant is not None):
        fail("{equipped} mixed is a worst case over equipage: it is not combined with {delays} or {noncompliant} "
             "(give {equipped} LIST for one fleet under a disturbance)")
    if o.smc and _worst_case_13(o):
        fail("{smc} samples configurations of one fleet in a perfect world or under delays: it takes no "
             "{lost_messages} or {equipped} mixed")
    return equipage


def _disturbance(o: SafetyOptions) -> Disturbance | None:
    """The request's disturbance of every option (SPEC §10 and §13)."""
    return disturbance_from(o.delays, o.noncompliant, o.n, lost_messages=o.lost_messages,
                            equipped=o.equipped)


def disturbance_from(delays: Any, noncompliant: Any, n: int, *,
                     lost_messages: Any = None, equipped: Any = None) -> Disturbance | None:
    """The disturbance of the options ``delays`` (K, an ``int`` >= 1) and ``noncompliant``
    (``"any"`` or an aircraft number, an ``int``), ``None`` for neither.

    :class:`~models.errors.OptionError` (one line, options named in braces: by their names here,
    by their flags in a command, see :func:`models.errors.name_options`) for K < 1, K not an integer
    (text such as ``"1"`` included: the command parses its text first), an aircraft that
    is not one of the ``n``, or both options.  K's upper bound (N·F) is
    :func:`checkers.limits.check_delays`'.

    Parameters
    ----------
    delays : int or None
        K, the most delays an adversary may impose (SPEC §10).
    noncompliant : int, "any" or None
        The aircraft that ignores its resolver, or every one in turn.
    n : int
        The number of aircraft (the aircraft a schedule may name).
    lost_messages, equipped : optional
        K lost coordination rounds, and the equipped aircraft (SPEC §13).

    Returns
    -------
    models.disturbance.Disturbance or None
        The disturbance the engines explore, ``None`` for a nominal check.

    Raises
    ------
    OptionError
        As above: a bad K, an aircraft that is not one of the ``n``, two disturbances.

    Examples
    --------
    >>> disturbance_from(None, None, 3) is None
    True
    >>> disturbance_from(1, None, 3).as_dict()["kind"]
    'delay'
    """
    from models.disturbance import Delays, LostRounds, MixedEquipage, NonCompliance

    def fail(reason: str) -> NoReturn:
        raise OptionError(reason)

    if lost_messages is not None:  # SPEC §13; its combinations are _check_equipage's
        return LostRounds(lost_messages)
    if equipped == "mixed" and delays is None and noncompliant is None:
        from resolvers.mixed import equipage_sets

        return MixedEquipage(equipage_sets(n))

    if delays is not None and noncompliant is not None:
        fail("{delays} and {noncompliant} are two disturbances: give one of them")
    if delays is not None:
        budget = _as_int(delays)
        if budget is None:
            fail(f"{{delays}} {limits.brief(delays)}: K must be an integer >= 1")
        if budget < 1:
            fail(f"{{delays}} {delays}: K must be an integer >= 1 (at most K delays per schedule)")
        return Delays(budget)
    if noncompliant is not None:
        if noncompliant == "any":
            return NonCompliance(None)
        i = _as_int(noncompliant)
        if i is None:
            fail(f"{{noncompliant}} {limits.brief(noncompliant)}: give 'any' or an aircraft number 0..{n - 1}")
        if not 0 <= i < n:
            fail(f"{{noncompliant}} {limits.brief(i)}: not an aircraft of N={n} (aircraft are numbered 0..{n - 1})")
        return NonCompliance(i)
    return None


def _as_int(value: Any) -> int | None:
    """``value`` if it is an ``int`` (not a ``bool``, not text), else ``None``."""
    if isinstance(value, bool) or not isinstance(value, int):
        return None
    return value


# -- the report -----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Run:
    """What a :class:`SafetyReport` needs to recompute records and traces (not part of its value)."""

    resolved: SafetyRequest
    indices: Any  # the configurations checked (an smc run: the samples drawn)
    report: Any  # the engine's Report; None when the engine kept nothing of an interrupted run
    summary: dict[str, Any]
    results_path: Path | None
    oracle_errors: tuple[str, ...] = ()

    @property
    def options(self) -> SafetyOptions:
        return self.resolved.options

    @property
    def space(self) -> Any:
        return self.resolved.space

    @property
    def resolver(self) -> Any:
        return self.resolved.resolver

    @property
    def choice(self) -> Any:
        return self.resolved.choice


@dataclass(frozen=True)
class SafetyReport:
    """The result of :func:`check_safety` (the ``--json`` summary of ``check-safety``, as values).

    ``verdict`` is ``"holds"``, ``"violation"``, ``"unknown"`` (an engine could not decide,
    or ``oracle_errors``) or ``"interrupted"``; ``outcomes`` the counts per outcome
    (``safe``, ``loss_of_separation``, ``fuel_emergency``, ``livelock``, ``late``; empty for
    an engine that gives a verdict only, such as ``smt`` or ``spin``); ``configurations`` how
    many were checked; ``first_violation`` the index of the first violating one;
    ``engine`` the engine that ran; ``engine_choice`` which engines ``engine="auto"``
    passed over and why (``{"engine", "auto", "skipped": [{"engine", "reason"}]}``).
    """

    verdict: str
    outcomes: dict[str, int]
    configurations: int
    first_violation: int | None
    engine: str
    engine_choice: dict[str, Any]
    oracle_errors: tuple[str, ...] = ()
    _run: _Run | None = field(default=None, repr=False, compare=False)

    @property
    def _r(self) -> _Run:
        # Every report comes from run_safety, which always attaches its run.
        assert self._run is not None, "a SafetyReport is made by check_safety()"
        return self._run

    @property
    def complete(self) -> bool:
        """Every requested configuration was checked (False for an interrupted run)."""
        return self.verdict != INTERRUPTED and bool(self._r.summary.get("complete", True))

    @property
    def space(self) -> Any:
        """The :class:`~models.traffic.ConfigurationSpace` checked (all of it, or a sample of it)."""
        return self._r.space

    @property
    def checked(self) -> int:
        """How many configurations the check was asked for (the space, or the sample)."""
        return len(self._r.indices)

    @property
    def engine_report(self) -> Any:
        """The engine's own :class:`~checkers.engines.base.Report` (``None``: it kept nothing)."""
        return self._r.report

    @property
    def choice(self) -> Any:
        """The :class:`~checkers.engines.base.EngineChoice` (reasons unspelled)."""
        return self._r.choice

    def engine_lines(self) -> list[str]:
        """The engine's own figures as text lines (kernel, explorer, SMT, SPIN), as ``check-safety``
        prints them: :meth:`~checkers.engines.base.Engine.stats_lines` of the engine that ran."""
        r = self._r
        if r.report is None or r.resolved.engine is None:
            return []
        lines: list[str] = r.choice.engine.stats_lines(r.resolved.engine, r.report)
        return lines

    def engine_headline(self) -> str | None:
        """The engine's own verdict line (a model checker's: bounded, exhaustive, cut short), or
        ``None``: :meth:`~checkers.engines.base.Engine.headline` of the engine that ran."""
        r = self._r
        if r.report is None or r.resolved.engine is None:
            return None
        line: str | None = r.choice.engine.headline(r.resolved.engine, r.report)
        return line

    def to_dict(self) -> dict[str, Any]:
        """The ``check-safety --json`` summary (a copy).

        Equal to the command's for the same options but for :data:`VARYING_KEYS` (times,
        memory, rates) and the spelling of options in ``engine_choice`` reasons (``store``
        here, ``--store`` there).
        """
        summary: dict[str, Any] = json.loads(json.dumps(self._r.summary))
        return summary

    def records(self) -> Iterator[dict[str, Any]]:
        """The ``--results`` records (one dict per configuration, in the order checked).

        Read back from the ``results`` file when the check wrote one (memory :math:`O(1)`);
        otherwise recomputed lazily, chunk by chunk, by the engine's chunk engine (the
        compiled kernel, the explorer or the simulator, which the tests pin to the same
        records), with the oracle's gap fields when ``oracle=True``: memory
        :math:`O(\\text{chunk})`, time that of a second run.  Nothing is kept in the report.
        """
        r = self._r
        if r.results_path is not None and r.results_path.is_file():
            return _read_records(r.results_path)
        if self.options.all_priorities:
            raise OptionError("all_priorities explores every order at once: it has no per-configuration records")
        if self.options.smc:
            raise OptionError("smc keeps no records in the report: give results=FILE.jsonl to write them")
        return _recompute_records(r)

    @property
    def robustness(self) -> dict[str, Any] | None:
        """Under a disturbance (``delays`` or ``noncompliant``, SPEC §10): ``{"configurations",
        "loss_of_separation", "fuel_emergency", "robust"}`` (and ``"by_aircraft"`` for
        non-compliance), the ``robustness`` key of ``--json``; ``None`` without one."""
        found = self._r.summary.get("robustness")
        return None if found is None else json.loads(json.dumps(found))

    @property
    def options(self) -> SafetyOptions:
        """The options of the check, with their defaults."""
        return self._r.options

    def traces(self, kind: str | None = None, limit: int = 5) -> list[dict[str, Any]]:
        """Counterexample documents (``aam-trace/1``) that :func:`check_trace` replays.

        The first violating configurations the engine kept (``max_traces`` per kind, default
        5), re-simulated, in ascending index, then the documents a model checker built; at
        most ``limit``, of ``kind`` (``loss_of_separation``, ``livelock``, ``fuel_emergency``)
        or of any.  Each document costs one simulation (:math:`O(\\text{fuel}·N)`).
        """
        from checkers.traces.writer import counterexample_document

        if kind is not None and kind not in KINDS + ("invalid_move",):
            raise OptionError(f"unknown trace kind {kind!r} (available: {', '.join(KINDS)})")
        r = self._r
        docs: list[dict[str, Any]] = []
        if r.report is None or limit <= 0:
            return docs
        context = dict(lattice=r.space.lattice, resolver=r.resolver, resolver_name=r.resolver.name,
                       fuel=r.options.fuel, min_len=r.options.min_len)
        if self.options.all_priorities:
            for entry in r.summary["failures"]:
                for order in entry["failing_orders"]:
                    if (kind is None or order["violation"] == kind) and len(docs) < limit:
                        docs.append(counterexample_document(configuration=r.space.unrank(entry["index"]),
                                                            priorities=order["priorities"], **context))
            return docs
        if r.report.witnesses:  # a disturbance: the witness traces of SPEC §10, re-flown
            from checkers.traces.writer import witness_runs

            chosen = {k: found for k, found in r.report.witnesses.items() if kind in (None, k)}
            for _, run, fleet in witness_runs(chosen, r.space, r.resolver, fuel=r.options.fuel):
                if len(docs) < limit:
                    docs.append(counterexample_document(configuration=run.scenario.configuration, run=run,
                                                        **{**context, "resolver": fleet, "resolver_name": fleet.name}))
            return docs
        firsts = sorted((int(i), k) for k, idx in r.report.violations.items() for i in idx if kind in (None, k))
        for index, k in firsts[:limit]:
            docs.append(counterexample_document(configuration=r.space.unrank(index), run=r.report.runs.get(index),
                                                **context))
        for ready in r.report.traces:
            if (kind is None or ready.kind == kind) and len(docs) < limit:
                docs.append(ready.document)
        return docs

    def to_dataframe(self) -> Any:
        """:meth:`records` as a pandas ``DataFrame`` (one row per configuration).

        Needs pandas: ``pip install 'aam-verify[notebook]'``.  Memory :math:`O(K)` for K rows.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SafetyReport.to_dataframe needs pandas: pip install 'aam-verify[notebook]' "
                              "(or pip install pandas)") from None
        return pd.DataFrame.from_records(list(self.records()))

    def _repr_html_(self) -> str:
        # A notebook shows the summary table (the counts of --json), not the dataclass fields.
        rows: list[tuple[str, object]] = [("verdict", self.verdict), ("engine", self.engine),
                                          ("configurations", f"{self.configurations:,}")]
        rows += [(kind.replace("_", " "), f"{count:,}") for kind, count in self.outcomes.items()]
        rows.append(("first violation", "none" if self.first_violation is None else self.first_violation))
        for key, value in (self.robustness or {}).items():
            rows.append((f"robustness: {key.replace('_', ' ')}", value))
        rows += [("oracle error", e) for e in self.oracle_errors]
        return _html_table(rows, caption=f"check_safety: {self.verdict}")




def _read_records(path: Path) -> Iterator[dict[str, Any]]:
    with open(path, encoding="utf-8") as f:
        for line in f:
            yield json.loads(line)


def _recompute_records(r: _Run) -> Iterator[dict[str, Any]]:
    from checkers.campaigns.oracle import gap_fields
    from checkers.explore.chunks import CHUNK_ENGINES

    o = r.options
    lattice = r.space.lattice
    indices = r.indices
    if not r.summary.get("complete", True):  # an interrupted run checked a prefix (engines go in order)
        indices = indices[: r.summary.get("configurations", 0)]
    if r.resolved.disturbance is not None:  # SPEC §10, §13: the witnesses too
        from checkers.robustness.engine import robust_stream

        disturbance = r.resolved.disturbance
        confs = iter(r.space) if o.sample is None else (r.space.unrank(i) for i in r.indices)
        for result in robust_stream(lattice, r.resolver, confs, disturbance, fuel=o.fuel, n=o.n):
            yield record_json(result, lattice)
        return
    # The chunk engine of the engine that ran (the summary engine's explorer streams as ``explicit``).
    name = {"summary": "explicit"}.get(r.choice.engine.name, r.choice.engine.name)
    engine, _ = CHUNK_ENGINES[name if name in CHUNK_ENGINES else "simulate"]
    exhaustive = o.sample is None and len(indices) == r.space.count
    confs = iter(r.space) if exhaustive else (r.space.unrank(i) for i in indices)
    results = engine(lattice=lattice, configurations=confs, resolver=r.resolver, fuel=o.fuel)
    optima = _optima(o, r.space, indices, r.resolver) if o.oracle else None
    for result in results:
        record = record_json(result, lattice, margins=bool(o.margins))
        if optima is not None:
            record.update(gap_fields(result, next(optima)))
        yield record


def record_json(result: Any, lattice: Any, *, margins: bool = False) -> dict[str, Any]:
    """One ``--results`` line (JSON Lines record) for a :class:`~checkers.results.ConfigResult`.

    ``margins``: with the run's ``min_distance`` (``--margins``).  Under a disturbance
    (``result.robust`` set) it adds ``"witness"`` (delays) or ``"noncompliant"`` (one outcome
    per aircraft): :func:`checkers.robustness.engine.robust_record`.

    Parameters
    ----------
    result : checkers.results.ConfigResult
        One configuration's outcome.
    lattice : models.lattice.Lattice
        The lattice it flew on (vertices are written as coordinates).
    margins : bool, default False
        Add the closest approach (``check-safety --margins``).

    Returns
    -------
    dict
        The record, ready for ``json.dumps``.

    Raises
    ------
    KeyError
        A result whose vertices are not the lattice's (a record of another lattice).

    Examples
    --------
    >>> from checkers.results import run_configuration
    >>> from models.lattice import hex_lattice
    >>> from models.traffic import ConfigurationSpace
    >>> from resolvers.registry import make_resolver
    >>> lattice = hex_lattice(2)
    >>> result = run_configuration(lattice, ConfigurationSpace(lattice, 2).unrank(0), make_resolver("implicit"), fuel=20)
    >>> record = record_json(result, lattice)
    >>> record["index"], record["outcome"]
    (0, 'safe')
    """
    from checkers.robustness.engine import robust_record
    from checkers.traces.format import los_json

    conf = result.configuration
    return {**_plain_record(result, conf, lattice, los_json, margins=margins),
            **robust_record(getattr(result, "robust", None))}


def _plain_record(result: Any, conf: Any, lattice: Any, los_json: Callable[..., Any], *,
                  margins: bool = False) -> dict[str, Any]:
    return {
        "index": conf.index,
        "aircraft": [
            {"origin": list(lattice.coords[p.origin]), "destination": list(lattice.coords[p.destination]), "priority": k}
            for k, p in enumerate(conf.plans)
        ],
        "outcome": result.outcome,
        "subkind": result.subkind,
        "flown": list(result.flown),
        "los": None if result.los is None else los_json(lattice, result.los),
        **({"min_distance": result.min_distance} if margins else {}),
    }


def _optima(o: SafetyOptions, space: Any, indices: Any, resolver: Any) -> Any:
    """The oracle records of ``indices``, in order, on as many local processes as the campaign would use."""
    from checkers.campaigns.executors import INLINE_BELOW, local_cores
    from checkers.campaigns.oracle import may_hold, oracle_stream

    k = local_cores() if o.workers is None else o.workers
    workers = 1 if o.scheduler is None and (k <= 1 or len(indices) < INLINE_BELOW) else k
    return oracle_stream(space, indices, fuel=o.fuel, solver=_filled(o.solver), time_limit=o.time_limit,
                         workers=max(1, workers), holds=may_hold(resolver))


@dataclass(frozen=True)
class SafetyHelp:
    """What ``check-safety --help`` says of the toolkit: the names and thresholds it lists.

    ``resolvers`` (the built-in names), ``recheck_one_in`` (a plug-in's re-asked states),
    ``engines`` (``(name, description, automatic)`` in auto's order), ``kernel_from`` and
    ``explorer_max`` (auto's thresholds in configurations), ``smc_max_samples`` and
    ``smc_chunk`` (``--smc``'s default budget and chunk size).
    """

    resolvers: tuple[str, ...]
    recheck_one_in: int
    engines: tuple[tuple[str, str, bool], ...]
    kernel_from: int
    explorer_max: int
    smc_max_samples: int
    smc_chunk: int


def safety_help() -> SafetyHelp:
    """The facts ``check-safety --help`` lists (:class:`SafetyHelp`), from their one definition each.

    Examples
    --------
    >>> "kernel" in [name for name, _, _ in safety_help().engines]
    True
    """
    from resolvers.plugin import RECHECK_ONE_IN
    from resolvers.registry import RESOLVERS

    from checkers.engines.base import ENGINES, EXPLORER_MAX_CONFIGURATIONS, load_builtin
    from checkers.engines.kernel import SMALL
    from checkers.smc.run import DEFAULT_MAX_SAMPLES
    from checkers.smc.sampler import CHUNK

    load_builtin()
    return SafetyHelp(resolvers=tuple(sorted(RESOLVERS)), recheck_one_in=RECHECK_ONE_IN,
                      engines=tuple((name, e.description, e.automatic) for name, e in ENGINES.items()),
                      kernel_from=SMALL, explorer_max=EXPLORER_MAX_CONFIGURATIONS,
                      smc_max_samples=DEFAULT_MAX_SAMPLES, smc_chunk=CHUNK)


def show_progress(asked: bool | None, *, json_output: bool = False) -> bool:
    """Whether a progress bar shows (``progress=``): the one rule of :func:`checkers.progress.show_progress`.

    ``asked`` (``--progress`` / ``--no-progress``) if given, else when stderr is a terminal,
    unless a JSON summary goes to a pipe or file.
    """
    from checkers.progress import show_progress as rule

    shown: bool = rule(asked, json_output=json_output)
    return shown


# -- check_safety ---------------------------------------------------------------------------
def check_safety(n: int = 3, **options: Any) -> SafetyReport:
    """Check every configuration of ``n`` aircraft (or a sample) for loss of separation and
    fuel emergency: ``check-safety`` as a function.

    Keyword-only options are those of :class:`SafetyOptions` (the command's long options
    with underscores): ``lattice="hex:2"``, ``resolver="implicit"`` (a built-in name, a plug-in
    named ``module:Class``, ``path/to/file.py:Class`` or by its entry point, or a plug-in
    instance: SPEC §12, docs/plugins.md), ``rules=None``,
    ``fuel=20``, ``min_len=4``, ``engine="auto"``, ``sample=None``, ``seed=None``,
    ``workers=None``, ``scheduler=None``, ``store=None``, ``results=None``, ``traces=None``,
    ``max_traces=None`` (5), ``all_priorities=False``, ``oracle=False``, ``solver=None``,
    ``time_limit=None``, ``progress=False``, ``depth=None``, ``smt_search=None``, ``margins=False``,
    ``min_distance=None`` (docs/margins.md),
    ``delays=None`` (K: worst case under every schedule of at most K delays, SPEC §10),
    ``noncompliant=None`` (``"any"`` or an aircraft number: one aircraft ignores its
    resolver).  With a disturbance the verdict is about robustness
    (:attr:`SafetyReport.robustness`), records carry ``witness`` / ``noncompliant`` and
    :meth:`SafetyReport.traces` gives the witness traces.

    Parameters
    ----------
    n : int
        The number of aircraft (2 or more); every configuration of ``n`` aircraft on the
        lattice is checked, or a seeded ``sample`` of them.
    **options
        The fields of :class:`SafetyOptions`, keyword-only, as listed above.

    Returns
    -------
    SafetyReport
        The verdict, the outcome counts, the first violation and the records and traces;
        ``to_dict()`` is ``check-safety --json``.  A Ctrl-C during the run returns the
        partial report (``verdict == "interrupted"`` unless a violation was already found).

    Raises
    ------
    OptionError, ConfigurationError, LatticeError, RulesError, ResolverError
        For bad input, as the command refuses it (before any file is written).

    Examples
    --------
    >>> report = check_safety(n=2)
    >>> report.verdict, report.configurations
    ('holds', 1050)
    """
    known = {f.name for f in fields(SafetyOptions)} - {"n"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise OptionError(f"check_safety() takes no option {unknown[0]!r} (options: {', '.join(sorted(known))})")
    return run_safety(SafetyOptions(n=n, **options))


def _filled(value: _T | None) -> _T:
    """An option :func:`safety_options` has given its default (:data:`DEFAULTS`): never ``None`` after it."""
    assert value is not None
    return value


def _signature() -> Any:
    """``check_safety(n=3, *, lattice="hex:2", ...)``: the keyword-only options of :class:`SafetyOptions`
    as the function's signature (``help()``, tab completion), from the one list of options."""
    import inspect

    params = [inspect.Parameter("n", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=3, annotation="int")]
    params += [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default, annotation=f.type)
               for f in fields(SafetyOptions) if f.name != "n"]
    return inspect.Signature(params, return_annotation="SafetyReport")


setattr(check_safety, "__signature__", _signature())


# -- the options of --smc (docs/smc.md) --------------------------------------------------------
def _fraction(value: Any, name: str, *, closed_high: bool = False) -> float:
    """``value`` as a number strictly between 0 and 1 (1 allowed with ``closed_high``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise OptionError(f"{{{name}}} must be a number in (0, 1), not {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(x) or not (0 < x < 1 or closed_high and x == 1):
        raise OptionError(f"{{{name}}} {value}: must be strictly between 0 and 1")
    return x


def _smc_options(o: SafetyOptions) -> Any:
    """The :class:`~checkers.smc.run.SmcOptions` of the checked options ``o`` (``None`` without ``smc``).

    Raises
    ------
    OptionError
        One line: a mode option without ``smc``, ``smc`` with ``sample``, not exactly one mode,
        a value out of range (``epsilon 0``, ``confidence 1``, ``max_p_los 2``, an
        indifference region outside ``(0, 1)``), an Okamoto size beyond ``max_samples``, or an
        option ``smc`` does not take.
    """
    from checkers.smc.run import DEFAULT_CONFIDENCE, DEFAULT_MAX_SAMPLES, MODES, SmcOptions

    given = [m for m in MODES if getattr(o, m) is not None]
    extras = [m for m in ("confidence", "indifference", "max_samples") if getattr(o, m) is not None]
    if not o.smc:
        if given or extras:
            raise OptionError(f"{{{(given + extras)[0]}}} is an option of {{smc}}: give {{smc}} too")
        return None
    if o.sample is not None:
        raise OptionError("{smc} draws its own independent samples: it takes no {sample} "
                                "(use {seed} for the seed)")
    for name in ("all_priorities", "oracle", "margins", "min_distance"):
        if getattr(o, name):
            raise OptionError(f"{{smc}} takes no {{{name}}}")
    if o.store is not None and (o.results is not None or o.traces is not None):
        raise OptionError("{smc} with {store} keeps chunk figures only: it takes no {results} or {traces}")
    if len(given) != 1:
        raise OptionError("{smc} needs exactly one of {epsilon}, {max_p_los}, {relative_error}"
                                + (f" (got {', '.join('{' + g + '}' for g in given)})" if given else ""))
    mode = given[0]
    confidence = DEFAULT_CONFIDENCE if o.confidence is None else _fraction(o.confidence, "confidence")
    max_samples = DEFAULT_MAX_SAMPLES if o.max_samples is None else o.max_samples
    if isinstance(max_samples, bool) or not isinstance(max_samples, int) or max_samples < 1:
        raise OptionError(f"{{max_samples}} must be a whole number of at least 1, not {max_samples!r}")
    if o.indifference is not None and mode != "max_p_los":
        raise OptionError("{indifference} is the half-width of {max_p_los}'s indifference region")
    values: dict[str, Any] = {}
    if mode == "epsilon":
        values["epsilon"] = _fraction(o.epsilon, "epsilon")
    elif mode == "relative_error":
        values["relative_error"] = _fraction(o.relative_error, "relative_error")
    else:
        r = _fraction(o.max_p_los, "max_p_los")
        d = r / 10 if o.indifference is None else _fraction(o.indifference, "indifference")
        if not 0 < r - d and r + d < 1:
            raise OptionError(f"{{max_p_los}} {r} with {{indifference}} {d}: the region [{r - d:g}, {r + d:g}] "
                                    "must lie strictly inside (0, 1)")
        values.update(max_p_los=r, indifference=d)
    out = SmcOptions(mode=mode, confidence=confidence, max_samples=max_samples, **values)
    if mode == "epsilon" and out.planned() > max_samples:
        raise OptionError(f"{{epsilon}} {out.epsilon} at confidence {confidence} needs {out.planned():,} "
                                f"samples, more than {{max_samples}} {max_samples:,}")
    return out


@dataclass(frozen=True, kw_only=True)
class SafetyRequest:
    """A check's options resolved once (:func:`resolve_safety`): what the engines, the writers
    and the report receive, so that nothing downstream reads or checks an option again.

    ``options`` are the :class:`SafetyOptions` checked, with their defaults; ``lattice``,
    ``space`` (N and the minimum plan length), ``rules`` (the loaded table, ``None`` for the
    resolver's own), ``resolver``, ``disturbance`` (SPEC §10, §13; ``None`` for a perfect
    world) and ``equipage`` (the equipped aircraft, ``"mixed"``, or ``None``) are built from
    them; ``indices`` are the configurations asked for (the space or its sample).  ``smc``
    holds the checked :class:`~checkers.smc.run.SmcOptions` of a statistical check (then
    ``engine`` is ``None``), else ``engine`` is the engines'
    :class:`~checkers.engines.base.Request`; ``choice`` says which engine runs it and why.
    The outputs (``options.results``, ``options.traces``, ``options.store``) have been
    refused or accepted, and none of them is opened yet.
    """

    options: SafetyOptions
    lattice: Any
    space: Any
    rules: Any
    resolver: Any
    disturbance: Disturbance | None
    equipage: tuple[int, ...] | str | None
    indices: Any
    smc: Any
    engine: Any
    choice: Any


def resolve_safety(options: SafetyOptions) -> SafetyRequest:
    """Every option of a check checked and built, once, before anything runs or is written.

    Both :func:`check_safety` and ``check-safety`` go through here (by :func:`run_safety`).

    Parameters
    ----------
    options : SafetyOptions
        The options as given (``None``: the default).

    Returns
    -------
    SafetyRequest
        The resolved check: lattice, space, rules, resolver, disturbance, equipage, the
        configurations, the engine that will run it (or the ``smc`` options).

    Raises
    ------
    OptionError, ConfigurationError, LatticeError, RulesError, ResolverError
        The first problem, one line, options named in braces (``{sample}``); no file is
        created or changed.

    Examples
    --------
    >>> resolved = resolve_safety(SafetyOptions(n=2, engine="summary"))
    >>> resolved.space.count, resolved.choice.engine.name, resolved.disturbance is None
    (1050, 'summary', True)
    """
    from models.traffic import SAMPLE_RANGE_LIMIT, ConfigurationSpace

    from checkers.engines import Request, choose, engine_options
    o, disturbance, equipage = _checked(options)
    smc = _smc_options(o)
    _check_outputs(o)  # before any input is read at length, any file opened or created
    lattice = _lattice(o.lattice)
    space = ConfigurationSpace(lattice, o.n, min_len=o.min_len)
    rules = _rules(o)
    resolver = _resolver(o, rules, equipage)
    common = dict(options=o, lattice=lattice, space=space, rules=rules, resolver=resolver, disturbance=disturbance,
                  equipage=equipage)
    if smc is not None:
        from checkers.engines.base import EngineChoice, engine_named
        from checkers.smc.run import smc_engine

        name = smc_engine(o, resolver=resolver, lattice=lattice, disturbance=disturbance)
        return SafetyRequest(**common, indices=None, smc=smc, engine=None,
                             choice=EngineChoice(engine_named(name), automatic=o.engine == "auto"))
    if space.count >= SAMPLE_RANGE_LIMIT and (o.store is not None or o.scheduler is not None):
        which = "{store}" if o.store is not None else "{scheduler}"
        raise OptionError(f"{which}: the campaign layer keeps 64-bit indices, and this space has "
                          f"{space.count:,} configurations (2**63 or more); use {{smc}}, whose chunks are "
                          "numbered, with {store} or {scheduler}")
    indices = range(space.count) if o.sample is None else space.sample_indices(o.sample, _filled(o.seed))
    engine_opts = {k: v for k in engine_options() if (v := getattr(o, k, None)) is not None and v is not False}
    request = Request(space=space, resolver=resolver, fuel=o.fuel, indices=indices,
                      records=o.results is not None or o.oracle, store=o.store, scheduler=o.scheduler,
                      workers=o.workers, progress=bool(o.progress), max_violations=_filled(o.max_traces),
                      options=engine_opts, margins=bool(o.margins), min_distance=o.min_distance,
                      disturbance=disturbance)
    choice = choose(request, o.engine)  # refuses before any file is opened or created
    return SafetyRequest(**common, indices=indices, smc=None, engine=request, choice=choice)


def run_safety(options: SafetyOptions) -> SafetyReport:
    """:func:`check_safety` of ``options``: :func:`resolve_safety`, then the run and its report.

    Parameters
    ----------
    options : SafetyOptions
        The check's options (what ``check-safety`` parses into).

    Returns
    -------
    SafetyReport
        As :func:`check_safety` returns it.

    Raises
    ------
    OptionError, ConfigurationError, LatticeError, RulesError, ResolverError
        For bad input, before anything runs or is written.

    Examples
    --------
    >>> run_safety(SafetyOptions(n=2)).outcomes["safe"]
    1050
    """
    started = time.perf_counter()
    return _run(resolve_safety(options), started)


def run_safety_series(options: SafetyOptions, ns: Any) -> tuple[SafetyReport, ...]:
    """One check per N of ``ns`` (``check-safety --n 2-12``), each N's traces in ``traces/nN``.

    Every N is resolved (:func:`resolve_safety`) before the first runs, so a bad option at
    the last N changes nothing; the series stops after a check that was interrupted.

    Parameters
    ----------
    options : SafetyOptions
        The options of every check (``n`` is replaced by each of ``ns``).
    ns : sequence of int
        The numbers of aircraft, in order.

    Returns
    -------
    tuple of SafetyReport
        One report per N run, in order.

    Examples
    --------
    >>> [r.verdict for r in run_safety_series(SafetyOptions(n=2), [2, 3])]
    ['holds', 'holds']

    Raises
    ------
    OptionError, ConfigurationError
        ``results``, ``store``, ``oracle`` or ``all_priorities`` (one N at a time), or the
        first N's problem (a ``ConfigurationError`` names its N).
    """
    from models.errors import ConfigurationError

    for option in ("results", "store", "oracle", "all_priorities"):
        if getattr(options, option):
            raise OptionError(f"{{{option}}} takes one N at a time, not a list of N")
    resolved = []
    for n in ns:  # every N is valid before anything runs
        traces = None if options.traces is None else str(Path(options.traces) / f"n{n}")
        try:
            resolved.append(resolve_safety(replace(options, n=n, traces=traces)))
        except ConfigurationError as exc:
            raise ConfigurationError(f"N={n}: {exc.args[0]}") from None
    reports: list[SafetyReport] = []
    for one in resolved:
        reports.append(_run(one, time.perf_counter()))
        if not reports[-1].complete:
            break
    return tuple(reports)


def _run(resolved: SafetyRequest, started: float) -> SafetyReport:
    return _run_smc(resolved, started) if resolved.smc is not None else _execute(resolved, started)


def _execute(resolved: SafetyRequest, started: float) -> SafetyReport:
    """Run the engine of ``resolved`` with the writers it asks for (records, traces, store, oracle)."""
    from checkers.atomic import AtomicText
    from checkers.campaigns.oracle import OracleTally, gap_fields
    from checkers.traces.writer import TraceWriter, traces_folder

    o, request, choice = resolved.options, resolved.engine, resolved.choice
    space, resolver, lattice = resolved.space, resolved.resolver, resolved.lattice
    store = _open_store(o.store)
    try:
        results_file = AtomicText(o.results, option="{results}") if o.results is not None else None
        traces = TraceWriter(traces_folder(o.traces, option="{traces}"), lattice=lattice,
                             resolver=resolver, resolver_name=resolver.name, fuel=o.fuel, min_len=o.min_len,
                             max_per_kind=_filled(o.max_traces), min_distance=o.min_distance)
    except BaseException:
        if store is not None:
            store.close()
        raise
    oracle = OracleTally() if o.oracle else None
    on_result = None
    if request.records:
        optima = _optima(o, space, request.indices, resolver) if oracle is not None else None

        def on_result(result: Any) -> None:
            record = None
            if optima is not None and oracle is not None:  # (optima exist for the oracle only)
                record = next(optima)
                oracle.add(result, record)
            if results_file is not None:
                line = record_json(result, lattice, margins=bool(o.margins))
                if record is not None:
                    line.update(gap_fields(result, record))
                results_file.write(json.dumps(line) + "\n")

    failed = True
    report = None
    try:
        report = choice.engine.run(request if store is None else replace(request, store=store), on_result=on_result)
        failed = False
    except KeyboardInterrupt:  # an engine that keeps no partial figures (ours return them)
        failed = False  # the records written so far are kept, as for any interrupted run
    finally:
        if results_file is not None:
            results_file.discard() if failed else results_file.commit()
        if store is not None:
            store.close()
    results_path = None if results_file is None or results_file.broken else Path(o.results)
    context = dict(resolved=resolved, indices=request.indices, results_path=results_path)
    if report is None:
        summary = {"engine": choice.engine.name, "verdict": INTERRUPTED, "configurations": 0, "complete": False}
        return SafetyReport(INTERRUPTED, {}, 0, None, choice.engine.name, choice.as_dict(),
                            _run=_Run(report=None, summary=summary, **context))
    if o.all_priorities:  # a summary of its own (failing orders, not outcomes)
        summary = _all_priorities_summary(o, report, traces, space, resolver, started)
        return SafetyReport(report.verdict, {}, summary["configurations"], report.first_violation, choice.engine.name,
                            choice.as_dict(), _run=_Run(report=report, summary=summary, **context))
    else:
        traces.add_report(report, space)
        traces.add_robust(report.witnesses, space)
        summary = _summary(o, lattice, space, resolver, choice, report, traces, oracle, started)
        if report.complete:  # a verdict engine that does not count them covered the request
            summary.setdefault("configurations", len(request.indices))
        elif report.verdict != VIOLATION:  # never a "holds" for a run that did not finish
            summary["verdict"] = INTERRUPTED
    errors = tuple(oracle.errors) if oracle is not None else ()
    return SafetyReport(summary["verdict"], dict(summary.get("outcomes", {})), summary.get("configurations", 0),
                        summary.get("first_violation"), choice.engine.name, choice.as_dict(),
                        oracle_errors=errors, _run=_Run(report=report, summary=summary, oracle_errors=errors, **context))


def _run_smc(resolved: SafetyRequest, started: float) -> SafetyReport:
    """``smc``: :func:`checkers.smc.run.run_smc`, its records and traces written as for any check."""
    from checkers.atomic import AtomicText
    from checkers.smc.run import run_smc
    from checkers.traces.writer import TraceWriter, traces_folder

    o, space, resolver = resolved.options, resolved.space, resolved.resolver
    results_file = AtomicText(o.results, option="{results}") if o.results is not None else None
    traces = TraceWriter(traces_folder(o.traces, option="{traces}"), lattice=space.lattice,
                         resolver=resolver, resolver_name=resolver.name, fuel=o.fuel, min_len=o.min_len,
                         max_per_kind=_filled(o.max_traces))
    try:
        got = run_smc(options=o, smc=resolved.smc, engine=resolved.choice.engine.name, space=space,
                      resolver=resolver, disturbance=resolved.disturbance, started=started, traces=traces,
                      on_record=None if results_file is None else
                      lambda r: results_file.write(json.dumps(record_json(r, space.lattice)) + "\n"))
    except BaseException:
        if results_file is not None:
            results_file.discard()
        raise
    if results_file is not None:
        results_file.commit()
    summary = got.summary
    summary.update(fuel_note(space.lattice, o.fuel))
    summary.update(traces=traces.written, traces_dir=None if traces.folder is None else str(traces.folder),
                   engine_choice={"engine": summary["engine"], "auto": o.engine == "auto", "skipped": []})
    run = _Run(resolved=resolved, indices=range(summary["configurations"]), report=None, summary=summary,
               results_path=None if o.results is None else Path(o.results))
    return SafetyReport(summary["verdict"], dict(summary.get("outcomes", {})), summary["configurations"],
                        summary["first_violation"], summary["engine"], summary["engine_choice"], _run=run)


def _summary(o: SafetyOptions, lattice: Any, space: Any, resolver: Any, choice: Any, report: Any, traces: Any, oracle: Any,
             started: float) -> dict[str, Any]:
    """The ``--json`` summary: the run's parameters, the engine's figures, what was written."""
    rules_doc = resolver.describe()
    return {
        "lattice": lattice.spec,
        "n": o.n,
        "resolver": o.resolver if isinstance(o.resolver, str) else resolver.name,
        "fuel": o.fuel,
        "min_len": o.min_len,
        **_metrics(report.tally, margins=bool(o.margins)),
        **({"min_distance_rule": o.min_distance} if o.min_distance is not None else {}),
        "elapsed_seconds": time.perf_counter() - started,
        "vertices": lattice.size,
        "engine": choice.engine.name,
        "engine_choice": choice.as_dict(),
        "verdict": report.verdict,
        "rules": rules_doc.get("name") if isinstance(rules_doc, dict) else None,
        "space": space.count,
        "sample": None if o.sample is None else {"k": o.sample, "seed": o.seed},
        "first_violation": report.first_violation,
        "traces": traces.written,
        "traces_dir": None if traces.folder is None else str(traces.folder),
        "complete": report.complete,
        **fuel_note(lattice, o.fuel),
        **report.stats,
        **({"oracle": oracle.summary()} if oracle is not None else {}),
        **_equipage(o),
    }


def _equipage(o: SafetyOptions) -> dict[str, Any]:
    """``{"equipage": {"equipped": [...] | "mixed"}}`` for a mixed fleet (SPEC §13), else ``{}``."""
    if o.equipped is None and o.lost_messages is None:
        return {}
    eq = list(range(o.n)) if o.equipped is None else o.equipped
    return {"equipage": {"equipped": eq if eq == "mixed" else sorted(eq)}}


def fuel_note(lattice: Any, fuel: int) -> dict[str, Any]:
    """``{"fuel_note": text}`` when the lattice's diameter exceeds ``fuel`` (plans longer than the
    fuel cannot land even alone: a fuel emergency by construction), else ``{}`` (issue 34)."""
    diameter = max(lattice.distances)
    if diameter <= fuel:
        return {}
    return {"fuel_note": f"fuel {fuel} is below the diameter {diameter} of {lattice.spec}: plans longer than {fuel} "
                         "edges cannot land even alone (a fuel emergency by construction); raise the fuel"}


def _metrics(tally: Any, *, margins: bool) -> dict[str, Any]:
    """The tally's SPEC §8 metrics; ``min_distance`` / ``min_distance_count`` only with ``margins``."""
    if tally is None:
        return {}
    out: dict[str, Any] = tally.metrics()
    if not margins:
        out.pop("min_distance", None)
        out.pop("min_distance_count", None)
    return out


def _all_priorities_summary(o: SafetyOptions, report: Any, traces: Any, space: Any, resolver: Any,
                            started: float) -> dict[str, Any]:
    """The ``--all-priorities`` summary; a trace per failing order (``traces``)."""
    a = report.stats["all_priorities"]
    for entry in a["failures"]:
        for order in entry["failing_orders"]:
            traces.add(order["violation"], space.unrank(entry["index"]), priorities=order["priorities"])
    return {
        "lattice": space.lattice.spec,
        "n": o.n,
        "resolver": o.resolver if isinstance(o.resolver, str) else resolver.name,
        "fuel": o.fuel,
        "all_priorities": True,
        "configurations": a["configurations"],
        "failing_configurations": a["failing_configurations"],
        "failing_orders": a["failing_orders"],
        "shortest": a["shortest"],
        "failures": a["failures"],
        "explorer": report.stats["explorer"],
        "traces": traces.written,
        "elapsed_seconds": time.perf_counter() - started,
    }


def _open_store(path: Any) -> Any:
    if path is None:
        return None
    from checkers.campaigns.store import ResultStore

    return ResultStore(path)


