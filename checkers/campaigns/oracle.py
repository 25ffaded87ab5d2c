"""The optimality oracle: the strategic optimum of every configuration, and each run's gap to it.

The strategic optimum (SPEC §7, :func:`resolvers.strategic.strategic_optimum`) is a lower
bound of the sum of flight times of *every* resolver's safe run: a safe run lands
everyone within the fuel without losing separation, so it is itself a feasible plan.
Hence, per configuration:

* ``gap = Σ flown − optimum`` (≥ 0) and ``ratio = Σ flown / optimum`` (≥ 1) for a safe run;
* a safe run with ``Σ flown < optimum``, or a safe run of a configuration the MIP calls
  infeasible, is a bug in the resolver, the dynamics or the MIP — reported as an
  inconsistency, never silently averaged in;
* runs that lost separation or ran out of fuel get no gap (their ``flown`` is truncated).

:func:`oracle_stream` computes the optima on a local process pool (fork), in the order
of the input, so its output is the same whatever the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from dataclasses import dataclass, field
from typing import Iterator, Sequence

from models.dynamics import SAFE
from models.lattice import Lattice
from models.traffic import Configuration, ConfigurationSpace
from resolvers.strategic import INFEASIBLE, OPTIMAL, UNKNOWN, strategic_optimum

from checkers.results import ConfigResult

__all__ = ["OracleRecord", "oracle_of", "may_hold", "oracle_stream", "gap_fields", "OracleTally"]


@dataclass(frozen=True)
class OracleRecord:
    """The optimum of one configuration: ``optimal_sum`` (``None`` unless optimal) and status.

    ``method`` says how it was proved (``shortest-paths``, ``bound`` or ``mip``);
    ``upper`` is the best known plan total (equal to ``optimal_sum`` when optimal);
    ``seconds`` the whole oracle time, ``mip_seconds`` the MIP's part.
    """

    index: int | None
    optimal_sum: int | None
    optimal_status: str
    method: str
    upper: int | None
    seconds: float
    mip_seconds: float


def may_hold(resolver) -> bool:
    """Whether ``resolver`` may decide holds (SPEC §11): then its oracle is the MIP with waiting arcs.

    The optimum with holds is never above the one without, so it bounds both; it is used only
    where holds can occur, so that the oracle of the paper's resolvers is unchanged.
    """
    from resolvers.plugin import PluginResolver

    if isinstance(resolver, PluginResolver):  # a plug-in may answer "hold" (SPEC §12)
        return True
    rules = getattr(resolver, "rules", None)
    return bool(getattr(resolver, "holds", False)) or getattr(rules, "hold", "never") != "never"


def oracle_of(
    lattice: Lattice, configuration: Configuration, *, fuel: int, solver: str = "cbc", time_limit: float | None = 60.0,
    holds: bool = False,
) -> OracleRecord:
    """The oracle record of one configuration (one :func:`strategic_optimum`; ``holds``: with waiting arcs)."""
    start = time.perf_counter()
    opt = strategic_optimum(lattice, configuration, fuel=fuel, solver=solver, time_limit=time_limit, holds=holds)
    return OracleRecord(
        index=configuration.index,
        optimal_sum=opt.total if opt.status == OPTIMAL else None,
        optimal_status=opt.status,
        method=opt.method,
        upper=opt.total,
        seconds=time.perf_counter() - start,
        mip_seconds=opt.mip_seconds,
    )


# -- the pool -------------------------------------------------------------------------
_WORKER: dict = {}


def _init_worker(spec: str, coords: tuple, n: int, min_len: int, options: dict, parent: int | None = None) -> None:
    from checkers.campaigns.executors import die_with_parent

    die_with_parent(parent)  # no orphan solving on after the command is killed
    # Each worker rebuilds the lattice once (its tables are O(V^2)) and unranks indices.
    lattice = Lattice(spec, coords)
    _WORKER.update(lattice=lattice, space=ConfigurationSpace(lattice, n, min_len=min_len), options=options)


def _task(index: int) -> OracleRecord:
    return oracle_of(_WORKER["lattice"], _WORKER["space"].unrank(index), **_WORKER["options"])


def oracle_stream(
    space: ConfigurationSpace,
    indices: Sequence[int],
    *,
    fuel: int,
    solver: str = "cbc",
    time_limit: float | None = 60.0,
    workers: int = 1,
    chunk_size: int = 64,
    holds: bool = False,
) -> Iterator[OracleRecord]:
    """Oracle records of the configurations ``indices`` of ``space``, in that order.

    ``workers > 1`` runs a fork process pool (each worker solves whole chunks of
    ``chunk_size`` indices: the shortcuts take milliseconds, so finer tasks would cost
    more in messages than they save).
    """
    options = {"fuel": fuel, "solver": solver, "time_limit": time_limit, "holds": holds}
    lattice = space.lattice
    if workers <= 1 or len(indices) < 2 * chunk_size:
        for i in indices:
            yield oracle_of(lattice, space.unrank(i), **options)
        return
    ctx = multiprocessing.get_context("fork")
    initargs = (lattice.spec, tuple(lattice.coords), space.n, space.min_len, options, os.getpid())
    with ctx.Pool(workers, initializer=_init_worker, initargs=initargs) as pool:
        yield from pool.imap(_task, indices, chunksize=chunk_size)


# -- gaps -------------------------------------------------------------------------------
def gap_fields(result: ConfigResult, record: OracleRecord) -> dict:
    """The per-configuration oracle fields of a ``--results`` record.

    ``gap`` and ``ratio`` are given for safe runs of configurations with a proven
    optimum, ``None`` otherwise.
    """
    flown = sum(result.flown)
    known = result.outcome == SAFE and record.optimal_sum is not None
    return {
        "optimal_sum": record.optimal_sum,
        "optimal_status": record.optimal_status,
        "optimal_method": record.method,
        "flown_sum": flown,
        "gap": flown - record.optimal_sum if known else None,
        "ratio": flown / record.optimal_sum if known else None,
    }


@dataclass
class OracleTally:
    """Running oracle statistics over (result, record) pairs, and the inconsistencies found."""

    configurations: int = 0
    statuses: dict = field(default_factory=lambda: {OPTIMAL: 0, INFEASIBLE: 0, UNKNOWN: 0})
    methods: dict = field(default_factory=dict)
    mip_count: int = 0
    mip_seconds: float = 0.0
    oracle_seconds: float = 0.0
    optimal_sum_total: int = 0
    compared: int = 0
    gap_total: int = 0
    gap_max: int = 0
    at_optimum: int = 0
    ratio_total: float = 0.0
    #: Human-readable descriptions of runs that contradict the oracle (bugs).
    errors: list = field(default_factory=list)

    def add(self, result: ConfigResult, record: OracleRecord) -> None:
        """Count one configuration; record an error if the run beats the optimum."""
        if record.index != result.index:
            raise ValueError(f"oracle record {record.index} paired with result {result.index}")
        self.configurations += 1
        self.statuses[record.optimal_status] += 1
        self.methods[record.method] = self.methods.get(record.method, 0) + 1
        self.oracle_seconds += record.seconds
        if record.method == "mip":
            self.mip_count += 1
            self.mip_seconds += record.mip_seconds
        if record.optimal_sum is not None:
            self.optimal_sum_total += record.optimal_sum
        if result.outcome != SAFE:
            return
        flown = sum(result.flown)
        if record.optimal_status == INFEASIBLE:
            self.errors.append(
                f"configuration {result.index}: the run is safe (flown {flown}) but the MIP proved "
                "no conflict-free plan within the fuel exists"
            )
            return
        if record.optimal_sum is None:
            return  # unknown: an unproven incumbent may be beaten, and gives no gap
        if flown < record.optimal_sum:
            self.errors.append(
                f"configuration {result.index}: the run's sum of flight times {flown} beats "
                f"the proven optimum {record.optimal_sum} ({record.method})"
            )
            return
        gap = flown - record.optimal_sum
        self.compared += 1
        self.gap_total += gap
        self.gap_max = max(self.gap_max, gap)
        self.at_optimum += gap == 0
        self.ratio_total += flown / record.optimal_sum

    def summary(self) -> dict:
        """The ``"oracle"`` section of the JSON summary."""
        c = self.compared
        return {
            "configurations": self.configurations,
            "statuses": dict(self.statuses),
            "methods": dict(sorted(self.methods.items())),
            "mip_solves": self.mip_count,
            "mip_seconds_mean": self.mip_seconds / self.mip_count if self.mip_count else 0.0,
            "oracle_seconds_total": self.oracle_seconds,
            "optimal_sum_total": self.optimal_sum_total,
            "compared": c,
            "gap_mean": self.gap_total / c if c else None,
            "gap_max": self.gap_max if c else None,
            "ratio_mean": self.ratio_total / c if c else None,
            "at_optimum": self.at_optimum,
            "errors": list(self.errors),
        }

