"""The exhaustive small-N property: every configuration, not a sample — the testing kit, part 3.

Random examples miss rare faults (a table that loses separation in 60 of 13,840
three-aircraft configurations passes hundreds of hypothesis examples).  On the paper's
``hex:2`` every configuration of up to three aircraft is checked in well under a second by
the explorer's vectorised path, so a suite can simply check them all:

>>> from checkers.testing.exhaustive import assert_exhaustively_safe
>>> assert_exhaustively_safe(ImplicitResolver(rules=my_rules), hex_lattice(2), max_n=3)  # doctest: +SKIP

It fails (:class:`~checkers.testing.properties.PropertyFailure`) with the counterexample that
has the **fewest aircraft**, and among those the **fewest steps** to the violation (a loss
of separation at ``t``; a livelock when its cycle closes; a late landing at the fuel), ties
by configuration index — written as a replayable ``aam-trace/1`` trace, as every property of
the kit.  Complexity: one exhaustive exploration per ``N`` (N = 3 on ``hex:2``: ~0.15 s with
the vectorised path; a resolver without it goes through a slower engine, seconds),
then one simulation per violating configuration of the smallest failing ``N`` (at most
``max_replays`` of them, in index order).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION, Run, simulate
from models.errors import ConfigurationError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.base import Resolver
from resolvers.registry import as_resolver

from checkers.testing.properties import _fail, _rules_name, _run_trace

__all__ = ["ExhaustiveReport", "violating_indices", "shortest_counterexample", "assert_exhaustively_safe"]


@dataclass(frozen=True)
class ExhaustiveReport:
    """What one N contributed: its size and its violating indices per kind (ascending)."""

    n: int
    configurations: int
    violations: dict[str, tuple[int, ...]]
    engine: str

    @property
    def count(self) -> int:
        return sum(len(v) for v in self.violations.values())


def violating_indices(resolver: Resolver, lattice: Lattice, n: int, *, fuel: int = 20, min_len: int = 4) -> ExhaustiveReport:
    """Every configuration of ``n`` aircraft checked by the fastest engine that applies.

    The engine registry's choice for an exhaustive, summary-only, in-process check (as
    ``check-safety --engine auto``): the vectorised ``summary`` engine when the resolver has
    a batch decision (the implicit rules with ``lookahead = 1``), else a slower one with the
    same results.  A faster engine registered later (the compiled kernel) is used as is.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    from checkers.engines.base import Request, choose

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    request = Request(space=space, resolver=resolver, fuel=fuel, max_violations=len(space))
    choice = choose(request)
    report = choice.engine.run(request)
    if report.tally is None or not report.complete:
        raise RuntimeError(f"engine {choice.engine.name} gave no complete tally")
    viol = {kind: tuple(sorted(int(i) for i in report.violations.get(kind, ())))
            for kind in (LOSS_OF_SEPARATION, LIVELOCK, FUEL_EMERGENCY)}
    assert sum(map(len, viol.values())) == report.tally.violations  # every violation listed, none lost
    return ExhaustiveReport(n, len(space), viol, choice.engine.name)


def _steps(run: Run) -> int:
    """Steps until the violation shows: the loss's time, the cycle's closing, or the fuel."""
    if run.outcome == LOSS_OF_SEPARATION:
        return run.los.t
    if run.subkind == LIVELOCK:
        return run.end_t
    return run.fuel


def shortest_counterexample(
    resolver: Resolver, lattice: Lattice, report: ExhaustiveReport, *, fuel: int = 20, min_len: int = 4,
    max_replays: int = 5000,
) -> Run | None:
    """The violating run of ``report`` with the fewest steps (ties: the lowest index)."""
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    space = ConfigurationSpace(lattice, report.n, min_len=min_len)
    indices = sorted({i for v in report.violations.values() for i in v})[:max_replays]
    best: tuple[int, int, Run] | None = None
    for index in indices:
        scenario = Scenario.of(lattice, space.unrank(index))
        run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
        key = (_steps(run), index)
        if best is None or key < best[:2]:
            best = (*key, run)
    return None if best is None else best[2]


def assert_exhaustively_safe(
    resolver: Resolver,
    lattice: Lattice,
    *,
    max_n: int = 3,
    min_n: int = 1,
    fuel: int = 20,
    min_len: int = 4,
    trace_dir: str | Path | None = None,
) -> list[ExhaustiveReport]:
    """Every configuration of ``min_n..max_n`` aircraft is safe (no loss, no fuel emergency).

    ``N`` larger than the lattice allows is skipped (never silently: the returned reports
    list exactly the N checked, so a caller can assert how much was covered).

    Raises
    ------
    PropertyFailure
        At the smallest failing N, with its shortest counterexample as a trace.
    """
    resolver = as_resolver(resolver)  # a name, a plug-in spec or instance too (SPEC §12)
    reports = []
    for n in range(min_n, max_n + 1):
        try:
            report = violating_indices(resolver, lattice, n, fuel=fuel, min_len=min_len)
        except ConfigurationError:
            break  # the lattice has no room for n aircraft, nor for more
        reports.append(report)
        if not report.count:
            continue
        run = shortest_counterexample(resolver, lattice, report, fuel=fuel, min_len=min_len)
        counts = ", ".join(f"{len(v):,} {k}" for k, v in report.violations.items() if v)
        what = (f"aircraft {run.los.aircraft[0]} and {run.los.aircraft[1]} lose separation at t={run.los.t}"
                if run.outcome == LOSS_OF_SEPARATION
                else f"fuel emergency ({run.subkind}{f', state of t={run.cycle_start} repeats at t={run.end_t}' if run.subkind == LIVELOCK else ''})")
        _fail(
            "assert_exhaustively_safe",
            f"{report.count:,} of {report.configurations:,} configurations of N={n} on {lattice.spec} violate "
            f"({counts}) under the {resolver.name} resolver{_rules_name(resolver)}; the shortest, configuration "
            f"{run.scenario.configuration.index}: {what}",
            run.scenario,
            run.states[0],
            trace=_run_trace(run, resolver),
            trace_dir=trace_dir,
        )
    return reports

