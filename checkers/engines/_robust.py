"""What the ``explicit`` engine runs for a request with a disturbance (SPEC §10), as a :class:`Report`.

The configurations stream through :func:`checkers.robustness.engine.robust_stream` (the
undisturbed result and the :class:`~models.disturbance.RobustResult` of each); here they
are totalled (the undisturbed :class:`~checkers.results.Tally`, the
:class:`~checkers.results.RobustTally`) into the engine's report.  Not an engine.
"""

from __future__ import annotations

from typing import Callable

from checkers.engines.base import HOLDS, VIOLATION, Recorder, Report
from checkers.results import RobustTally

__all__ = ["run_robust"]


def run_robust(request, on_result: Callable | None = None):
    """Run a disturbance request (``request.disturbance`` set) in this process; a ``Report``.

    ``Report.tally`` is the undisturbed tally, ``verdict`` ``violation`` when some
    configuration is not robust, ``first_violation`` the first such index,
    ``witnesses`` the first non-robust results per kind, ``stats`` holds
    ``disturbance``, ``robustness`` and the searches' counters (``robust_search``).
    """
    from checkers.explore.explorer import Stats
    from checkers.progress import progress_bar
    from checkers.robustness.engine import _Searches, robust_stream

    disturbance = request.disturbance
    space = request.space
    recorder = Recorder(request, on_result)
    tally = RobustTally(disturbance, request.n, limit=request.max_violations)
    searches = _Searches(request.lattice, request.resolver, disturbance, fuel=request.fuel, n=request.n)
    explorer = Stats()
    what = {"delay": "delays", "noncompliant": "non-compliance", "lost": "lost rounds",
            "equipage": "mixed equipage"}[disturbance.as_dict()["kind"]]
    bar = progress_bar(total=request.total, enabled=request.progress,
                       desc=f"N={request.n} {request.resolver_name} {what}")
    confs = iter(space) if request.exhaustive else (space.unrank(i) for i in request.indices)
    complete = True
    try:
        for result in robust_stream(request.lattice, request.resolver, confs, disturbance, fuel=request.fuel,
                                    n=request.n, explorer=explorer, searches=searches):
            tally.add(result.robust)
            recorder.add(result)
            bar.update(1)
    except KeyboardInterrupt:
        complete = False
    finally:
        bar.close()
    stats = {"disturbance": disturbance.as_dict(), "robustness": tally.as_dict(),
             "robust_search": searches.stats(tally.configurations), "explorer": explorer.as_dict()}
    return Report(recorder.tally, tally.first, {}, stats=stats, complete=complete,
                  verdict=VIOLATION if tally.configurations > tally.robust else HOLDS,
                  witnesses={kind: found for kind, found in tally.witnesses.items() if found})
