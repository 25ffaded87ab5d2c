"""A disturbance request (SPEC §10) run on the compiled kernel: what the ``kernel`` engine runs for it.

:func:`run_disturbed` answers an engine :class:`~checkers.engines.base.Request`
whose ``disturbance`` is set (``check-safety --delays K`` / ``--noncompliant any|I``) with
the same :class:`~checkers.engines.base.Report` as the branching explorer
(:func:`checkers.robustness.engine.run_robust`): the undisturbed tally as always, the
``robustness`` figures, the first non-robust configuration, the first non-robust
:class:`~models.disturbance.RobustResult` of each kind (the command re-flies them as
witness traces) and, with records, one :class:`~checkers.results.ConfigResult` per
configuration with ``robust`` set.

Without records nothing is built per configuration: the undisturbed summary
(:func:`checkers.explore.kernel.summarise`) and :func:`robust_summary` count chunk by
chunk in native code and NumPy, so memory does not grow with the space.  With ``--store``
and/or ``--scheduler`` the same figures come from campaign chunks
(:func:`checkers.campaigns.jobs.robust_chunk`), committed as they finish and resumable.
"""

from __future__ import annotations

import resource
import time
from dataclasses import replace
from typing import Callable

from models.disturbance import Delays, LostRounds, MixedEquipage, NonCompliance
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION

from checkers.explore.kernel.disturbance import RobustSummary, refuses_disturbance, robust_results, robust_summary

__all__ = ["refuses_request", "run_disturbed"]

KINDS = (LOSS_OF_SEPARATION, FUEL_EMERGENCY)


def refuses_request(request) -> str | None:
    """Why the kernel cannot run this disturbance request, else ``None`` (the resolver is checked apart)."""
    if (request.store is not None or request.scheduler is not None) and request.records:
        return ("with a disturbance, {store} and {scheduler} keep summaries (per chunk its figures and its "
                "non-robust configurations): no {records}")
    d = request.disturbance
    if isinstance(d, (MixedEquipage, LostRounds)):  # SPEC §13: checkers.explore.kernel.mixed
        if not request.local:
            return "a mixed fleet's worst case runs in this process: no {store}, {scheduler} or {workers}"
        from checkers.explore.kernel.mixed import refuses_mixed

        return refuses_mixed(d)
    if request.resolver.name == "mixed":
        return "the kernel's disturbance search does not fly a mixed fleet under {delays} or {noncompliant}"
    return refuses_disturbance(d, n=request.n)


def _tally(disturbance, n: int, limit: int):
    from checkers.results import RobustTally  # the one definition of the figures' shape

    return RobustTally(disturbance, n, limit=limit)


def run_disturbed(request, on_result: Callable | None = None):
    """Run ``request`` (``request.disturbance`` set) on the kernel in this process; a ``Report``.

    ``stats``: ``disturbance``, ``robustness`` (the figures of issue 19) and ``kernel``
    (threads, µs per configuration, schedules flown, peak memory).  A ``KeyboardInterrupt``
    ends the run after the chunk in flight (``complete = False``).
    """
    from checkers.engines.base import HOLDS, VIOLATION, Recorder, Report
    from checkers.explore import kernel
    from checkers.explore.kernel.disturbance import ensure_disturbance_compiled
    from checkers.progress import progress_bar

    if request.store is not None or request.scheduler is not None:
        return _run_campaign(request)
    d = request.disturbance
    if isinstance(d, (MixedEquipage, LostRounds)):
        return _run_mixed(request, on_result)
    space, resolver, fuel = request.space, request.resolver, request.fuel
    threads = kernel.thread_count(request.workers)
    compile_seconds = kernel.ensure_compiled() + ensure_disturbance_compiled()
    indices = None if request.exhaustive else request.indices
    what = "delays" if isinstance(d, Delays) else "non-compliance"
    bar = progress_bar(total=request.total, enabled=request.progress,
                       desc=f"N={request.n} {request.resolver_name} kernel, {what}")
    tally = _tally(d, request.n, request.max_violations)
    figures: dict = {"threads": threads, "compile_seconds": round(compile_seconds, 3)}
    try:
        if not request.records:
            u = kernel.summarise(space, resolver, fuel=fuel, indices=indices, workers=threads,
                                 max_violations=request.max_violations)
            if u.complete:
                s = robust_summary(space, resolver, fuel=fuel, disturbance=d, indices=indices, workers=threads,
                                   max_violations=request.max_violations, on_finished=bar.update)
            else:  # interrupted during the undisturbed pass: stop there, the figures are partial
                s = RobustSummary(by_aircraft=[[0, 0] for _ in d.candidates(request.n)]
                                  if isinstance(d, NonCompliance) else None, first={k: [] for k in KINDS},
                                  complete=False)
            undisturbed, complete, seconds = u.tally, u.complete and s.complete, u.seconds + s.seconds
            _fill(tally, request, configurations=s.configurations, robust=s.robust, los=s.loss_of_separation,
                  fe=s.fuel_emergency, by_aircraft=s.by_aircraft, first=s.first)
            if isinstance(d, Delays):
                figures["one_delay_schedules"] = s.one_delay_schedules
                figures["schedules_flown"] = s.schedules_flown
        else:
            recorder = Recorder(request, on_result)
            start = time.perf_counter()
            complete = _record_pairs(zip(kernel.results(space, resolver, fuel=fuel, indices=indices, workers=threads),
                                         robust_results(space, resolver, fuel=fuel, disturbance=d, indices=indices,
                                                        workers=threads)), tally, recorder, bar)
            undisturbed, seconds = recorder.tally, time.perf_counter() - start
    finally:
        bar.close()
    done = tally.configurations
    figures["us_per_configuration"] = 1e6 * seconds / done if done else None
    figures["peak_memory_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    stats = {"disturbance": d.as_dict(), "robustness": tally.as_dict(), "kernel": figures}
    return Report(undisturbed, tally.first, {}, stats=stats, complete=complete,
                  verdict=VIOLATION if tally.configurations > tally.robust else HOLDS,
                  witnesses={kind: found for kind, found in tally.witnesses.items() if found})


def _record_pairs(pairs, tally, recorder, bar) -> bool:
    """Count and record each ``(undisturbed result, RobustResult)``; ``False`` if interrupted."""
    try:
        for result, robust in pairs:
            tally.add(robust)
            recorder.add(replace(result, robust=robust))
            bar.update(1)
    except KeyboardInterrupt:
        return False
    return True


def _fill(tally, request, *, configurations: int, robust: int, los: int, fe: int, by_aircraft, first: dict) -> None:
    """Put the robustness figures into ``tally`` (a :class:`~checkers.results.RobustTally`).

    ``first[kind]``: the first non-robust indices of each kind, ascending; their
    :class:`~models.disturbance.RobustResult` (the witnesses the command re-flies) are
    computed here, on the kernel.  ``by_aircraft``: ``[LoS, fuel emergency]`` per aircraft tried.
    """
    d = request.disturbance
    tally.configurations, tally.robust = configurations, robust
    tally.counts = {LOSS_OF_SEPARATION: los, FUEL_EMERGENCY: fe}
    firsts = [v[0] for v in first.values() if v]
    tally.first = min(firsts) if firsts else None
    if tally.by_aircraft is not None and by_aircraft is not None:
        for i, (a, b) in zip(d.candidates(request.n), by_aircraft):
            tally.by_aircraft[i] = {LOSS_OF_SEPARATION: a, FUEL_EMERGENCY: b}
    wanted = sorted({i for kind in KINDS for i in first[kind]})
    found = {r.index: r for r in robust_results(request.space, request.resolver, fuel=request.fuel, disturbance=d,
                                                indices=wanted)} if wanted else {}
    tally.witnesses = {kind: [found[i] for i in first[kind]] for kind in KINDS}


def _run_campaign(request):
    """A disturbance summary through the campaign layer: ``--store`` (resumable) and/or ``--scheduler``.

    The chunks are :func:`checkers.campaigns.jobs.robust_chunk` (the undisturbed tally and
    the robustness figures of each chunk, on the kernel): on this machine's threads, or as
    tasks on a Dask cluster; with a store, each finished chunk is committed, so a rerun with
    the same options skips it.  Signals are held to the end of a chunk.  The report is the
    in-process one's (:func:`run_disturbed` without records).
    """
    from checkers.campaigns.jobs import Job
    from checkers.engines._campaign import run_tally_chunks, store_stats
    from checkers.engines.base import HOLDS, VIOLATION, Report
    from checkers.explore import kernel
    from checkers.explore.kernel.disturbance import ensure_disturbance_compiled
    from checkers.results import Tally

    d = request.disturbance
    job = Job.of(lattice=request.lattice, n=request.n, min_len=request.min_len, fuel=request.fuel,
                 resolver_name=request.resolver_name, resolver=request.resolver, engine="kernel", disturbance=d)
    what = "delays" if isinstance(d, Delays) else "non-compliance"
    got, figures = run_tally_chunks(request, job, compile=lambda: kernel.ensure_compiled() + ensure_disturbance_compiled(),
                                    desc=f"N={request.n} {request.resolver_name} kernel/store, {what}")
    if got is None:
        return Report(Tally(request.lattice), complete=False)
    tally = _tally(d, request.n, request.max_violations)
    r = got.robust or {}
    _fill(tally, request, configurations=r.get("configurations", 0), robust=r.get("robust", 0),
          los=r.get("loss_of_separation", 0), fe=r.get("fuel_emergency", 0), by_aircraft=r.get("by_aircraft"),
          first={kind: got.violations.get(f"robust_{kind}", []) for kind in KINDS})
    if isinstance(d, Delays):
        figures["one_delay_schedules"] = r.get("one_delay_schedules", 0)
        figures["schedules_flown"] = r.get("schedules_flown", 0)
    stats = {"disturbance": d.as_dict(), "robustness": tally.as_dict(), "kernel": figures}
    if request.store is not None:
        stats["store"] = store_stats(got)
    return Report(got.tally, tally.first, {}, stats=stats, complete=got.complete,
                  verdict=VIOLATION if tally.configurations > tally.robust else HOLDS,
                  witnesses={kind: w for kind, w in tally.witnesses.items() if w})


def _run_mixed(request, on_result: Callable | None):
    """A worst case of SPEC §13 (every mixed equipage, or one lost round) on the kernel.

    The undisturbed ``outcomes`` are the kernel's for ``request.resolver`` (the baseline
    fleet: nobody equipped for ``--equipped mixed``, the fleet itself for lost rounds);
    the figures are :func:`checkers.explore.kernel.mixed.robust_figures` (numpy, no object
    per configuration) or, with records, one result per configuration.
    """
    from checkers.engines.base import HOLDS, VIOLATION, Recorder, Report
    from checkers.explore import kernel
    from checkers.explore.kernel import mixed
    from checkers.progress import progress_bar

    d = request.disturbance
    space, resolver, fuel = request.space, request.resolver, request.fuel
    indices = None if request.exhaustive else request.indices
    compile_seconds = kernel.ensure_compiled()
    tally = _tally(d, request.n, request.max_violations)
    what = "mixed equipage" if isinstance(d, MixedEquipage) else "lost rounds"
    bar = progress_bar(total=request.total, enabled=request.progress, desc=f"N={request.n} kernel, {what}")
    complete = True
    start = time.perf_counter()
    try:
        if not request.records:
            u = kernel.summarise(space, resolver, fuel=fuel, indices=indices, workers=1,
                                 max_violations=request.max_violations)
            undisturbed = u.tally
            try:
                f = mixed.robust_figures(space, resolver, fuel=fuel, disturbance=d, indices=indices,
                                         limit=request.max_violations, on_finished=bar.update)
            except KeyboardInterrupt:
                f, complete = mixed.Figures(), False
            tally.configurations, tally.robust = f.configurations, f.robust
            tally.counts = {LOSS_OF_SEPARATION: f.loss_of_separation, FUEL_EMERGENCY: f.fuel_emergency}
            firsts = [v[0] for v in f.first.values() if v]
            tally.first = min(firsts) if firsts else None
            if tally.by_set is not None and f.by_set:
                for entry, (a, b) in zip(tally.by_set, f.by_set):
                    entry[LOSS_OF_SEPARATION], entry[FUEL_EMERGENCY] = a, b
            wanted = sorted({i for kind in KINDS for i in f.first[kind]})
            found = {r.index: r for r in mixed.robust_results(space, resolver, fuel=fuel, disturbance=d,
                                                                indices=wanted)} if wanted else {}
            tally.witnesses = {kind: [found[i] for i in f.first[kind]] for kind in KINDS}
        else:
            recorder = Recorder(request, on_result)
            complete = _record_pairs(zip(kernel.results(space, resolver, fuel=fuel, indices=indices, workers=1),
                                         mixed.robust_results(space, resolver, fuel=fuel, disturbance=d,
                                                              indices=indices)), tally, recorder, bar)
            undisturbed = recorder.tally
    finally:
        bar.close()
    seconds = time.perf_counter() - start
    done = tally.configurations
    figures = {"threads": 1, "compile_seconds": round(compile_seconds, 3),
               "us_per_configuration": 1e6 * seconds / done if done else None,
               "peak_memory_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}
    stats = {"disturbance": d.as_dict(), "robustness": tally.as_dict(), "kernel": figures}
    return Report(undisturbed, tally.first, {}, stats=stats, complete=complete,
                  verdict=VIOLATION if tally.configurations > tally.robust else HOLDS,
                  witnesses={kind: found for kind, found in tally.witnesses.items() if found})
