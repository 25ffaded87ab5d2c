"""What the campaign engines share: a request run as a campaign of chunks (not an engine itself).

The ``simulate`` engine always runs this way; the ``explicit`` engine when the request asks
for the campaign layer (``--store``, ``--scheduler``): chunks of configurations on local
cores or a Dask cluster, committed to the store as they finish, results in canonical order.
"""

from __future__ import annotations

import resource
from typing import Callable

from checkers.campaigns.executors import make_executor, run_campaign
from checkers.campaigns.jobs import Job
from checkers.engines.base import ChunkInterrupts, OnResult, Recorder, Report, Request

__all__ = ["exclusive_options", "run_as_campaign", "run_tally_chunks", "store_stats"]


def exclusive_options(request: Request) -> str | None:
    """The campaign layer's own refusal (checked before any file is opened)."""
    if request.workers is not None and request.scheduler is not None:
        return "{workers} and {scheduler} are exclusive: the cluster decides its workers"
    return None


def run_as_campaign(request: Request, chunk_engine: str, on_result: OnResult | None) -> Report:
    """Run ``request`` through :func:`~checkers.campaigns.executors.run_campaign` with ``chunk_engine``."""
    job = Job.of(lattice=request.lattice, n=request.n, min_len=request.min_len, fuel=request.fuel,
                 resolver_name=request.resolver_name, resolver=request.resolver, engine=chunk_engine,
                 min_distance=request.min_distance, margins=request.margins)
    executor = make_executor(workers=request.workers, scheduler=request.scheduler, total=request.total)
    recorder = Recorder(request, on_result)
    complete = True
    try:
        for result in run_campaign(job, request.indices, executor=executor, store=request.store,
                                   show_progress=request.progress, desc=f"N={request.n} {request.resolver_name}"):
            recorder.add(result)
    except KeyboardInterrupt:
        complete = False
    finally:
        executor.close()
    return recorder.report(complete=complete)


def run_tally_chunks(request: Request, job: Job, *, compile: Callable[[], float], desc: str):
    """Run ``job``'s kernel chunks (:func:`~checkers.campaigns.executors.run_tally_campaign`) for ``request``.

    On this machine's kernel threads (the next chunk in flight while one is committed) or as
    Dask tasks with ``--scheduler``; with ``--store`` every finished chunk is committed.
    Signals are held to the end of a chunk.  Returns ``(campaign, figures)``: the
    :class:`~checkers.campaigns.executors.TallyCampaign` (``None`` if interrupted while
    ``compile()`` loaded the kernel) and the ``kernel`` figures of the report.
    """
    from checkers.campaigns.executors import DaskExecutor, InlineExecutor, run_tally_campaign
    from checkers.campaigns.jobs import share_context
    from checkers.explore import kernel

    threads = kernel.thread_count(request.workers)
    if request.scheduler is None:
        share_context(job, request.lattice, request.space)
    with ChunkInterrupts() as interrupts:
        try:
            compile_seconds = compile()
            interrupts.check()
        except KeyboardInterrupt:
            return None, {}
        executor = (DaskExecutor(address=request.scheduler) if request.scheduler is not None
                    else InlineExecutor(ahead=True))
        try:
            got = run_tally_campaign(job, request.indices, store=request.store, executor=executor, threads=threads,
                                     max_violations=request.max_violations, show_progress=request.progress,
                                     desc=desc, check=interrupts.check)
        finally:
            executor.close()
    done = got.tally.configurations
    figures = {
        "threads": threads if request.scheduler is None else None,
        "us_per_configuration": 1e6 * got.seconds / done if done and got.computed else None,
        "compile_seconds": round(compile_seconds, 3),
        "peak_memory_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }
    if request.scheduler is not None:
        figures["cluster_workers"] = executor.workers
    return got, figures


def store_stats(got) -> dict:
    """The ``store`` figures of a stored campaign's report."""
    return {"chunks": got.chunks, "chunks_resumed": got.resumed, "chunks_computed": got.computed,
            "violations_stored": got.stored_violations}
