"""The ``explicit`` engine: the explicit-state explorer, every configuration's record streamed.

In this process, all configurations share one visited set (:mod:`checkers.explore.scenarios`:
the vectorised path when the resolver has a batch decision, else the generic explorer).
Asked for by name without records it runs its vectorised explorer and tallies the
explorer's arrays (:func:`checkers.engines.summary.explorer_tally`, no record built per
configuration); with ``--store`` or ``--scheduler`` it runs as campaign chunks.
``--engine auto`` takes it for local runs with records, a vectorised step and a space
that fits in memory.
"""

from __future__ import annotations

from checkers.engines._campaign import exclusive_options, run_as_campaign
from checkers.engines.base import HOLDS, VIOLATION, Engine, OnResult, Recorder, Report, Request, register
from checkers.engines.summary import explorer_lines, explorer_tally, too_big
from checkers.progress import progress_bar

__all__ = ["ExplicitEngine"]


class ExplicitEngine(Engine):
    name = "explicit"
    description = ("explicit-state explorer: one shared visited set, vectorised where it can; streams records; "
                   "with --delays/--noncompliant/--lost-messages it branches on every disturbance, with --equipped mixed "
                   "it flies every equipped set (checkers.robustness)")
    #: ``all_priorities``: every priority order of every configuration (the only engine that explores them).
    options = frozenset({"all_priorities"})
    disturbances = frozenset({"delay", "noncompliant", "lost", "equipage"})

    def refuses(self, request: Request) -> str | None:
        if request.disturbance is not None:
            from checkers.robustness.search import refuses_resolver

            if request.options.get("all_priorities"):
                return "a disturbance is checked with the canonical priorities: no {all_priorities}"
            if not request.local:
                return "with a disturbance it runs in this process: no {store}, {scheduler} or {workers}"
            return refuses_resolver(request.resolver, request.resolver_name)
        if request.options.get("all_priorities") and (request.records or not request.local):
            return ("{all_priorities} explores every order in this process: no per-configuration records, no "
                    "{store}, {scheduler} or {workers}")
        return exclusive_options(request)

    def declines(self, request: Request) -> str | None:
        from checkers.explore.scenarios import fast_batch

        if request.disturbance is not None:  # the branching explorer bounds its own memory
            return None
        if request.options.get("all_priorities"):
            return None  # no other engine explores every order
        if not request.local:
            return "{store}, {scheduler} or {workers} ask for the campaign layer"
        if fast_batch(request.lattice, request.resolver, request.n) is None and not _memoised(request):
            return f"no vectorised step for the {request.resolver_name} resolver: no faster than simulate"
        return too_big(request)

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        if request.disturbance is not None:
            from checkers.engines._robust import run_robust

            return run_robust(request, on_result)
        if request.options.get("all_priorities"):
            return self._all_priorities(request)
        if not request.local:  # store, scheduler or workers: honoured by the campaign layer
            return run_as_campaign(request, "explicit", on_result)
        if not request.records:  # its own explorer, tallied from its arrays: no record to stream
            report = explorer_tally(request)
            if report is not None:
                return report
        return self._stream(request, on_result)

    def _all_priorities(self, request: Request) -> Report:
        """Every priority order of every configuration (one shared visited set).

        ``stats["all_priorities"]``: ``configurations``, ``failing_configurations``,
        ``failing_orders``, ``shortest`` (the failing order whose violation comes first) and
        ``failures`` (per failing configuration, its failing orders, shortest first).
        """
        from math import factorial

        from checkers.explore.explorer import Stats
        from checkers.explore.scenarios import check_all_priorities

        stats = Stats()
        failing_orders = 0
        shortest = None
        listed: list[dict] = []
        space = request.space
        configurations = iter(space) if request.exhaustive else (space.unrank(i) for i in request.indices)
        # The bar counts scenarios (configuration x order): that is what the explorer finishes.
        bar = progress_bar(total=request.total * factorial(request.n), enabled=request.progress,
                           desc=f"N={request.n} {request.resolver_name} all orders")
        try:
            for conf, failures in check_all_priorities(request.lattice, configurations, request.resolver,
                                                       fuel=request.fuel, stats=stats, on_finished=bar.update):
                if not failures:
                    continue
                failing_orders += len(failures)
                order, first = failures[0]
                t = first.los.t if first.los is not None else request.fuel
                entry = {
                    "index": conf.index,
                    "failing_orders": [{"priorities": list(p), "violation": r.violation} for p, r in failures],
                    "shortest": {"priorities": list(order), "violation": first.violation, "t": t},
                }
                listed.append(entry)
                if shortest is None or t < shortest["t"]:
                    shortest = {"index": conf.index, **entry["shortest"]}
        finally:
            bar.close()
        figures = {"configurations": request.total, "failing_configurations": len(listed),
                   "failing_orders": failing_orders, "shortest": shortest, "failures": listed}
        return Report(None, min((e["index"] for e in listed), default=None), stats={
            "all_priorities": figures, "explorer": stats.as_dict()}, verdict=VIOLATION if listed else HOLDS)

    def _stream(self, request: Request, on_result: OnResult | None) -> Report:
        from checkers.explore.explorer import Stats
        from checkers.explore.scenarios import explicit_engine

        stats = Stats()
        recorder = Recorder(request, on_result)
        bar = progress_bar(total=request.total, enabled=request.progress,
                           desc=f"N={request.n} {request.resolver_name} explorer")
        space = request.space
        confs = iter(space) if request.exhaustive else (space.unrank(i) for i in request.indices)
        complete = True
        try:
            for result in explicit_engine(lattice=request.lattice, configurations=confs, resolver=request.resolver,
                                          fuel=request.fuel, stats=stats, on_finished=bar.update,
                                          min_distance=request.min_distance, margins=request.margins):
                recorder.add(result)
        except KeyboardInterrupt:
            complete = False
        finally:
            bar.close()
        figures = stats.as_dict()
        return recorder.report(complete=complete, stats={"explorer": figures})

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        return explorer_lines(report.stats)


def _memoised(request: Request) -> bool:
    """A plug-in resolver (SPEC §12) memoises its decisions per view: the explorer asks it once
    per distinct state, where the simulator would ask the memo once per step."""
    from resolvers.plugin import PluginResolver

    return isinstance(request.resolver, PluginResolver) and too_big(request) is None

register(ExplicitEngine())
