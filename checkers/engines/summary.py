"""The ``summary`` engine: the vectorised explorer, tally only, no Python object per configuration.

For summary-only runs (no ``--results``, no ``--oracle``) with a resolver that has the
explorer's batch decision (:func:`checkers.explore.scenarios.fast_batch`): the fastest
in-process engine (:mod:`checkers.explore.vector_summary`).  It keeps the first violating
indices per kind; traces are re-simulated from them.
"""

from __future__ import annotations

from checkers.engines import base
from checkers.engines.base import Engine, OnResult, Report, Request, register
from checkers.progress import progress_bar
from checkers.results import Tally

__all__ = ["explorer_lines", "SummaryEngine", "too_big", "explorer_tally"]


def too_big(request: Request) -> str | None:
    """The memory reason for ``--engine auto`` to leave a space to the simulator."""
    if request.total > base.EXPLORER_MAX_CONFIGURATIONS:
        return (f"{request.total:,} configurations > {base.EXPLORER_MAX_CONFIGURATIONS:,}: the explorer keeps "
                "every state in memory")
    return None


class SummaryEngine(Engine):
    name = "summary"
    description = "vectorised explorer, summary only (no per-configuration records), in this process"

    def refuses(self, request: Request) -> str | None:
        from checkers.explore.scenarios import fast_batch

        if request.records:
            return "summary only: no per-configuration records ({records})"
        if request.store is not None or request.scheduler is not None:
            return "runs in this process: no {store} or {scheduler}"
        if request.workers is not None:
            return "runs in this process: no {workers}"
        hold = getattr(getattr(request.resolver, "rules", None), "hold", "never")
        if hold != "never":
            return (f"the vectorised step does not encode holds (hold = {hold!r}, SPEC §11): "
                    "the kernel and the explicit explorer fly them")
        if fast_batch(request.lattice, request.resolver, request.n) is None:
            return f"no vectorised step for the {request.resolver_name} resolver on this lattice and N"
        return None

    def declines(self, request: Request) -> str | None:
        return too_big(request)

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        report = explorer_tally(request)
        # None: no fast path, which refuses() has ruled out
        return report if report is not None else Report(Tally(request.lattice), complete=False)


def explorer_tally(request: Request) -> Report | None:
    """The vectorised explorer's run of ``request`` tallied from its arrays (no record per configuration).

    What the summary engine runs, and the explicit engine when no record is asked for:
    building a :class:`~checkers.results.ConfigResult` per configuration only to tally it
    made more than half of the explicit engine's time at N = 4 (whole process 3.75 s of CPU
    before, 1.60 s without; docs/explorer.md).  ``None`` if the resolver has no
    vectorised step (:func:`checkers.explore.scenarios.fast_batch`).  Ctrl-C ends it with
    ``complete = False`` and an empty tally.
    """
    from checkers.explore.explorer import Stats
    from checkers.explore.scenarios import fast_batch
    from checkers.explore.vector_summary import summarise

    if fast_batch(request.lattice, request.resolver, request.n) is None:
        return None
    stats = Stats()
    bar = progress_bar(total=request.total, enabled=request.progress,
                       desc=f"N={request.n} {request.resolver_name} explorer")
    try:
        fast = summarise(request.space, request.resolver, fuel=request.fuel,
                         indices=None if request.exhaustive else request.indices, stats=stats,
                         on_finished=bar.update, min_distance=request.min_distance,
                         margins=request.margins)
    except KeyboardInterrupt:
        fast = None
    finally:
        bar.close()
    figures = stats.as_dict()
    if fast is None:  # interrupted (the fast path was checked above)
        return Report(Tally(request.lattice), stats={"explorer": figures}, complete=False)
    violations = {kind: [int(i) for i in idx[: request.max_violations]] for kind, idx in fast.violations.items()
                  if idx.size}
    return Report(fast.tally, fast.first_violation, violations, stats={"explorer": figures})

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        return explorer_lines(report.stats)


def explorer_lines(stats: dict) -> list[str]:
    """The explorer's figures (``stats["explorer"]``, of this engine and ``explicit``) as text lines."""
    ex = stats.get("explorer")
    if ex is None:
        return []
    return [
        f"  states generated     {ex['states_generated']:>10,}  distinct {ex['distinct_states']:,} "
        f"({ex.get('path', 'generic')} path)",
        f"  states / second      {ex['states_per_second']:>10,.0f}  peak memory {ex['peak_memory_mb']:.0f} MiB",
    ]


register(SummaryEngine())
