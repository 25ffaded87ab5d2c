"""Disturbances on the compiled kernel (SPEC §10): delays and non-compliant aircraft at speed.

For every configuration, :func:`robust_results` gives the answer of
:func:`models.disturbance.canonical_witnesses` (``Delays(K)``: the canonical LoS and
fuel-emergency witnesses over every schedule of at most ``K`` delays, found independently)
or of :func:`models.disturbance.fly` with each aircraft non-compliant in turn
(``NonCompliance``), as a :class:`~models.disturbance.RobustResult`.  The resolvers are
those the kernel compiles (implicit, ``lookahead`` 1 or 2; collaborative with and
without backtracking) under any rule table; decisions under a disturbance are made from
the state as in a perfect world, by the same compiled code as the undisturbed kernel.

The run before a delay is shared: the walk over schedules (see
:mod:`checkers.explore.kernel.disturbed`) keeps the states of each run and flies only
the steps after the last delay.  Configurations are unranked and flown in native code,
chunk by chunk, on ``workers`` threads (the kernel releases the GIL), so memory does not
grow with the space.  ``tests/test_kernel_disturbance.py`` pins every figure to the
reference.

Entry points: :func:`refuses_disturbance`, :func:`robust_results` (records, streamed),
:func:`robust_summary` (the ``robustness`` figures without a Python object per
configuration) and :func:`kernel_robustness` (the plain function the engine calls).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import numpy as np

from models.disturbance import Delays, Disturbance, NonCompliance, RobustResult, Witnesses
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE
from models.errors import OptionError
from models.traffic import ConfigurationSpace

__all__ = [
    "refuses_disturbance",
    "robust_results",
    "robust_summary",
    "RobustSummary",
    "kernel_robustness",
    "ensure_disturbance_compiled",
    "MAX_BUDGET",
]

#: Outcome strings of the compiled codes (:data:`.disturbed.R_SAFE` ..).
OUTCOMES = (SAFE, LOSS_OF_SEPARATION, FUEL_EMERGENCY)
#: The largest delay budget the kernel takes: the walk is exponential in K (about
#: ``(T·N)^K / K!`` schedules per configuration); past this a run would not finish.
MAX_BUDGET = 8


def refuses_disturbance(disturbance: Disturbance | None, *, n: int) -> str | None:
    """Why the kernel cannot run ``disturbance`` with ``n`` aircraft, else ``None``."""
    if disturbance is None:
        return None
    if isinstance(disturbance, Delays):
        if disturbance.budget > MAX_BUDGET:
            return f"the kernel takes at most {MAX_BUDGET} delays, not {disturbance.budget}"
        return None
    if isinstance(disturbance, NonCompliance):
        if disturbance.aircraft is not None and disturbance.aircraft >= n:
            return f"non-compliant aircraft {disturbance.aircraft} is not one of the {n} aircraft"
        return None
    return f"the kernel does not know the disturbance {type(disturbance).__name__}"


# -- compilation ------------------------------------------------------------------------
_COMPILED = threading.Lock()
_ready = False


def ensure_disturbance_compiled(*, announce: bool = True) -> float:
    """Compile (or load from numba's cache) the disturbance kernel once per process; seconds."""
    global _ready
    with _COMPILED:
        if _ready:
            return 0.0
        from models.lattice import hex_lattice
        from resolvers.rules import DEFAULT_RULES

        from checkers.explore.kernel import compile_announced, ensure_compiled
        from checkers.explore.kernel.tables import build_tables

        seconds = ensure_compiled(announce=announce)

        def warm() -> None:
            tables = build_tables(ConfigurationSpace(hex_lattice(1), 1, min_len=1), DEFAULT_RULES)
            for d in (Delays(1), NonCompliance(None)):
                _fly(tables, np.zeros(1, dtype=np.int64), 1, d, _Block.empty(1, 1, 1))

        from checkers.explore.kernel import disturbed

        seconds += compile_announced("disturbance kernel", ("witness_rows", "noncompliant_rows"), warm,
                                     announce=announce, module=disturbed)
        _ready = True
        return seconds


# -- one block --------------------------------------------------------------------------
@dataclass
class _Block:
    """Per-configuration outputs of one chunk (reused from chunk to chunk)."""

    plans: np.ndarray
    code0: np.ndarray  # undisturbed outcome, SPEC §10 (fuel counts steps)
    lsize: np.ndarray  # LoS witness size, -1 none
    lw: np.ndarray  # (C, K, 2) its delays
    fsize: np.ndarray
    fw: np.ndarray
    nco: np.ndarray  # (C, N) non-compliant outcome per aircraft, -1 not tried
    work: np.ndarray  # (C, 2) one-delay schedules, schedules flown

    @classmethod
    def empty(cls, size: int, n: int, budget: int) -> "_Block":
        k = max(budget, 1)
        return cls(np.zeros((size, n), np.int32), np.zeros(size, np.int8), np.zeros(size, np.int8),
                   np.zeros((size, k, 2), np.int32), np.zeros(size, np.int8), np.zeros((size, k, 2), np.int32),
                   np.full((size, n), -1, np.int8), np.zeros((size, 2), np.int64))

    def view(self, a: int, b: int) -> "_Block":
        return _Block(*(getattr(self, f)[a:b] for f in ("plans", "code0", "lsize", "lw", "fsize", "fw", "nco", "work")))


def _fly(tables, indices: np.ndarray, fuel: int, disturbance: Disturbance, block: _Block) -> None:
    """Unrank ``indices`` into ``block.plans`` and answer ``disturbance`` for each (GIL released)."""
    from checkers.explore.kernel import unrank_rows
    from checkers.explore.kernel.disturbed import noncompliant_rows, witness_rows

    unrank_rows(tables, indices, block.plans)
    common = (block.plans, tables.plan_o, tables.plan_d, tables.n, tables.prio, fuel, tables.V, tables.nbrs,
              tables.nav, tables.init, tables.gw, tables.turn, tables.rech, tables.fb, tables.mode, tables.copt,
              tables.ccnt, tables.look)
    if isinstance(disturbance, Delays):
        witness_rows(*common, disturbance.budget, block.code0, block.lsize, block.lw, block.fsize, block.fw, block.work)
    else:
        cand = disturbance.candidates(tables.n)
        noncompliant_rows(*common, cand.start, cand.stop, block.nco)


def _fly_parallel(pool, tables, indices: np.ndarray, fuel: int, disturbance: Disturbance, block: _Block,
                  workers: int) -> None:
    """``_fly`` on ``workers`` threads: many small slices, so a slow one does not idle a core."""
    C = len(indices)
    if pool is None or workers <= 1 or C < 256:
        _fly(tables, indices, fuel, disturbance, block)
        return
    cuts = np.linspace(0, C, 8 * workers + 1).astype(np.int64)
    futures = [pool.submit(_fly, tables, indices[a:b], fuel, disturbance, block.view(a, b))
               for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
    for f in futures:
        f.result()


def _blocks(space: ConfigurationSpace, resolver, *, fuel: int, disturbance: Disturbance,
            indices: Sequence[int] | None, workers: int | None, priorities: Sequence[int] | None,
            chunk: int) -> Iterator[tuple[np.ndarray, _Block]]:
    """``(indices, block)`` chunk by chunk; the block is reused, so consume it before the next."""
    from checkers.explore import kernel

    why = kernel.unavailable() or kernel.refuses(resolver=resolver, lattice=space.lattice, n=space.n,
                                                 space_size=space.count) or refuses_disturbance(disturbance, n=space.n)
    if why is not None:
        raise OptionError(why)
    ensure_disturbance_compiled()
    tables = kernel.resolver_tables(space, resolver, priorities=priorities)
    total = space.count if indices is None else len(indices)
    budget = disturbance.budget if isinstance(disturbance, Delays) else 0
    block = _Block.empty(min(chunk, max(total, 1)), space.n, budget)
    k = kernel.thread_count(workers)
    pool = kernel.worker_pool(k, "kernel-disturbance") if k > 1 else None
    try:
        for idx in kernel.index_chunks(indices, space.count, chunk):
            b = block.view(0, len(idx))
            b.nco[:] = -1
            _fly_parallel(pool, tables, idx, fuel, disturbance, b, k)
            yield idx, b
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def _witness(size: int, delays: np.ndarray):
    return None if size < 0 else tuple((int(t), int(i)) for t, i in delays[:size].tolist())


def robust_results(
    space: ConfigurationSpace,
    resolver,
    *,
    fuel: int,
    disturbance: Disturbance,
    indices: Sequence[int] | None = None,
    workers: int | None = 1,
    priorities: Sequence[int] | None = None,
    chunk: int = 1 << 14,
) -> Iterator[RobustResult]:
    """One :class:`RobustResult` per configuration of ``indices`` (default: all), in that order.

    Equal to :func:`models.disturbance.canonical_witnesses` (``Delays``) or to the
    outcomes of :func:`models.disturbance.fly` with each candidate aircraft non-compliant
    (``NonCompliance``; ``None`` for an aircraft not tried).  Memory
    :math:`O(\\text{chunk}·(N + K))`.  Raises :class:`OptionError` for a request the kernel
    refuses (:func:`refuses_disturbance`, :func:`checkers.explore.kernel.refuses`).
    """
    delays = isinstance(disturbance, Delays)
    for idx, b in _blocks(space, resolver, fuel=fuel, disturbance=disturbance, indices=indices, workers=workers,
                          priorities=priorities, chunk=chunk):
        if delays:
            lsize, fsize = b.lsize.tolist(), b.fsize.tolist()
            for c, index in enumerate(idx.tolist()):
                yield RobustResult(index, witnesses=Witnesses(_witness(lsize[c], b.lw[c]), _witness(fsize[c], b.fw[c])))
        else:
            for index, row in zip(idx.tolist(), b.nco.tolist()):
                yield RobustResult(index, noncompliant=tuple(OUTCOMES[x] if x >= 0 else None for x in row))


def kernel_robustness(space: ConfigurationSpace, indices: Sequence[int] | None, resolver, fuel: int,
                      disturbance: Disturbance, *, workers: int | None = None) -> Iterator[RobustResult]:
    """The kernel's answer per configuration under ``disturbance`` (what a disturbance engine streams).

    ``indices`` ``None`` means the whole space.  See :func:`robust_results`.
    """
    return robust_results(space, resolver, fuel=fuel, disturbance=disturbance, indices=indices, workers=workers)


@dataclass
class RobustSummary:
    """The ``robustness`` figures of SPEC §10 / issue 19, and the first non-robust indices.

    ``loss_of_separation`` / ``fuel_emergency``: configurations with a LoS (fuel-emergency)
    witness, or where some non-compliant aircraft leads to one; ``robust``: neither.
    ``by_aircraft`` (non-compliance): per aircraft tried, ``(LoS, fuel emergency)`` counts.
    ``witness_sizes`` (delays): ``{kind: [configurations whose witness has s delays, s = 0..K]}``.
    ``first``: the first ``max_violations`` indices of each kind, ascending.
    ``one_delay_schedules`` (delays): schedules of exactly one delay over the configurations;
    ``schedules_flown``: the schedules the walk flew (fewer: it stops where a shorter
    witness is known).  ``undisturbed``: outcome -> configurations, SPEC §10 (fuel counts steps).
    """

    configurations: int = 0
    loss_of_separation: int = 0
    fuel_emergency: int = 0
    robust: int = 0
    by_aircraft: list[list[int]] | None = None
    witness_sizes: dict[str, list[int]] | None = None
    first: dict[str, list[int]] = field(default_factory=dict)
    first_violation: int | None = None
    one_delay_schedules: int = 0
    schedules_flown: int = 0
    undisturbed: dict[str, int] | None = None
    seconds: float = 0.0
    complete: bool = True

    def as_dict(self) -> dict:
        """The ``--json`` ``robustness`` object (and ``by_aircraft`` for non-compliance)."""
        out = {"configurations": self.configurations, "loss_of_separation": self.loss_of_separation,
               "fuel_emergency": self.fuel_emergency, "robust": self.robust}
        if self.by_aircraft is not None:
            out["by_aircraft"] = [{"loss_of_separation": a, "fuel_emergency": b} for a, b in self.by_aircraft]
        return out


def robust_summary(
    space: ConfigurationSpace,
    resolver,
    *,
    fuel: int,
    disturbance: Disturbance,
    indices: Sequence[int] | None = None,
    workers: int | None = None,
    priorities: Sequence[int] | None = None,
    max_violations: int = 5,
    chunk: int = 1 << 15,
    on_finished: Callable[[int], None] | None = None,
) -> RobustSummary:
    """The robustness figures over ``indices`` (default: all) with no Python object per configuration.

    Counted with NumPy per chunk, so memory is :math:`O(\\text{chunk}·(N+K))` whatever
    the space.  ``on_finished(k)``: ``k`` more configurations are decided.  A
    ``KeyboardInterrupt`` ends the run after the chunk in flight (``complete = False``).
    """
    delays = isinstance(disturbance, Delays)
    out = RobustSummary()
    cand = None if delays else disturbance.candidates(space.n)
    if delays:
        out.witness_sizes = {LOSS_OF_SEPARATION: [0] * (disturbance.budget + 1),
                             FUEL_EMERGENCY: [0] * (disturbance.budget + 1)}
        out.undisturbed = dict.fromkeys(OUTCOMES, 0)
    else:
        out.by_aircraft = [[0, 0] for _ in cand]
    out.first = {LOSS_OF_SEPARATION: [], FUEL_EMERGENCY: []}
    start = time.perf_counter()
    try:
        for idx, b in _blocks(space, resolver, fuel=fuel, disturbance=disturbance, indices=indices, workers=workers,
                              priorities=priorities, chunk=chunk):
            if delays:
                los, fe = b.lsize >= 0, b.fsize >= 0
                out.one_delay_schedules += int(b.work[:, 0].sum())
                out.schedules_flown += int(b.work[:, 1].sum())
                for code, x in enumerate(np.bincount(b.code0.astype(np.int64), minlength=3).tolist()):
                    out.undisturbed[OUTCOMES[code]] += x
                for kind, sizes in ((LOSS_OF_SEPARATION, b.lsize), (FUEL_EMERGENCY, b.fsize)):
                    counts = np.bincount(sizes[sizes >= 0].astype(np.int64), minlength=disturbance.budget + 1)
                    for s, x in enumerate(counts.tolist()):
                        out.witness_sizes[kind][s] += x
            else:
                tried = b.nco[:, cand.start:cand.stop]
                los = (tried == 1).any(axis=1)
                fe = (tried == 2).any(axis=1)
                for a in range(len(cand)):
                    out.by_aircraft[a][0] += int((tried[:, a] == 1).sum())
                    out.by_aircraft[a][1] += int((tried[:, a] == 2).sum())
            out.configurations += len(idx)
            out.loss_of_separation += int(los.sum())
            out.fuel_emergency += int(fe.sum())
            out.robust += int((~(los | fe)).sum())
            for kind, hit in ((LOSS_OF_SEPARATION, los), (FUEL_EMERGENCY, fe)):
                need = max_violations - len(out.first[kind])
                if need > 0:
                    out.first[kind].extend(idx[np.flatnonzero(hit)[:need]].tolist())
            if on_finished is not None:
                on_finished(len(idx))
    except KeyboardInterrupt:
        out.complete = False
    out.seconds = time.perf_counter() - start
    firsts = [v[0] for v in out.first.values() if v]
    out.first_violation = min(firsts) if firsts else None
    return out
