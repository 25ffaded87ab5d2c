"""The ``kernel`` engine: the implicit and collaborative resolvers compiled (numba), in constant memory.

First in ``--engine auto``'s order: it takes every implicit (``lookahead`` 1 or 2) and
collaborative request on any lattice when numba is installed, and says why otherwise
(numba missing, another resolver), so auto takes the next engine.  With a disturbance
(``--delays`` / ``--noncompliant``, SPEC §10) it runs
:mod:`checkers.engines._kernel_disturbance`.

* Local runs (with or without ``--workers K``: K threads, default every local core) fly
  chunks of configurations in native code in this process; summaries never build a
  Python object per configuration and ``--results`` streams chunk by chunk, so memory
  does not grow with the space.
* ``--store`` without records keeps per chunk its tally and its violations' indices, packed
  (:func:`checkers.campaigns.executors.run_tally_campaign`): chunks run here on the
  kernel's threads, or as tasks on a Dask cluster with ``--scheduler``; resumable, at
  kernel speed.
* Records (``--results``, ``--oracle``) with ``--store`` or ``--scheduler`` run the same
  configurations as campaign chunks through the kernel's chunk engine
  (:mod:`checkers.explore.chunks`), one stored record per configuration.
* An exhaustive summary on ``--scheduler`` without ``--store`` or records goes to the
  cluster as summary tasks (slices of indices in, a few numbers out): the path for
  spaces of billions (hex:3, N = 4).
"""

from __future__ import annotations

import resource

from checkers.engines._campaign import exclusive_options, run_as_campaign, run_tally_chunks, store_stats
from checkers.engines.base import (
    ENGINES,
    ChunkInterrupts,
    Engine,
    OnResult,
    Recorder,
    Report,
    Request,
    plugin_refusal,
    register,
)
from checkers.progress import progress_bar
from checkers.results import Tally

__all__ = ["KernelEngine", "SMALL"]


#: Below this many configurations a local run goes to the vectorised explorer (``--help``
#: of check-safety reads it from here): measured
#: whole-process CPU time, N = 3: summary 0.48 s, kernel 1.55 s; N = 4: 1.59 s and 1.70 s.
SMALL = 50_000


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


class KernelEngine(Engine):
    name = "kernel"
    disturbances = frozenset({"delay", "noncompliant", "lost", "equipage"})
    description = ("compiled kernel (numba) for the implicit and collaborative resolvers: native code, constant "
                   "memory, local threads "
                   "(--workers), or campaign chunks with --store / --scheduler")

    def unavailable(self) -> str | None:
        from checkers.explore import kernel

        return kernel.unavailable()

    def refuses(self, request: Request) -> str | None:
        from checkers.explore import kernel

        why = exclusive_options(request) or plugin_refusal(request, "compiled kernel") or kernel.refuses(
            resolver=request.resolver, lattice=request.lattice, n=request.n, space_size=request.space.count, fuel=request.fuel)
        if why is None and request.disturbance is not None:
            from checkers.engines._kernel_disturbance import refuses_request

            why = refuses_request(request)
        return why

    def declines(self, request: Request) -> str | None:
        from checkers.explore.scenarios import fast_batch

        if request.disturbance is not None:  # the worst case costs far more than loading numba
            return None
        if request.total < SMALL and request.local and fast_batch(request.lattice, request.resolver, request.n):
            return (f"{request.total:,} configurations: the vectorised explorer finishes first "
                    "(the kernel's fixed cost is loading numba, about 0.8 s of CPU)")
        return None

    def run(self, request: Request, *, on_result: OnResult | None = None) -> Report:
        if request.disturbance is not None:
            from checkers.engines._kernel_disturbance import run_disturbed

            return run_disturbed(request, on_result)
        if request.scheduler is not None and request.store is None and not request.records and request.exhaustive:
            return self._on_cluster(request)
        if request.store is not None and not request.records:
            return self._stored_summary(request)
        if request.store is not None or request.scheduler is not None:
            return run_as_campaign(request, "kernel", on_result)
        from checkers.explore import kernel

        threads = kernel.thread_count(request.workers)
        indices = None if request.exhaustive else request.indices
        margins = kernel.Margins(request.margins, request.min_distance)
        bar = None
        compile_seconds = 0.0
        # Signals are held to the end of a chunk (records): the records written are those counted.
        with ChunkInterrupts() as interrupts:
            try:
                compile_seconds = kernel.ensure_compiled()
                interrupts.check()
                bar = progress_bar(total=request.total, enabled=request.progress,
                                   desc=f"N={request.n} {request.resolver_name} kernel")
                if not request.records:
                    def finished(k: int) -> None:  # the kernel calls it after each chunk
                        bar.update(k)
                        interrupts.check()

                    s = kernel.summarise(request.space, request.resolver, fuel=request.fuel, indices=indices,
                                         workers=threads, max_violations=request.max_violations,
                                         on_finished=finished, margins=margins)
                    report = Report(s.tally, s.first_violation, {k: v for k, v in s.violations.items() if v},
                                    complete=s.complete)
                    fallbacks, seconds = s.overflow, s.seconds
                else:
                    recorder = Recorder(request, on_result)
                    complete = True
                    stream = kernel.results(request.space, request.resolver, fuel=request.fuel, indices=indices,
                                            workers=threads, margins=margins)
                    try:
                        for r in stream:
                            recorder.add(r)
                            bar.update(1)
                            interrupts.check()
                    except KeyboardInterrupt:
                        complete = False
                    finally:
                        stream.close()  # its thread pool, now
                    report = recorder.report(complete=complete)
                    fallbacks, seconds = None, recorder.tally.compute_seconds
            except KeyboardInterrupt:  # before the first chunk (loading or compiling the kernel)
                report = Report(Tally(request.lattice), complete=False)
                fallbacks, seconds = None, 0.0
            finally:
                if bar is not None:
                    bar.close()
        done = report.tally.configurations
        figures = {
            "threads": threads,
            "us_per_configuration": 1e6 * seconds / done if done else None,
            "compile_seconds": round(compile_seconds, 3),
            "peak_memory_mb": round(_peak_mib(), 1),
        }
        if fallbacks:
            figures["simulator_fallbacks"] = fallbacks
        report.stats = {"kernel": figures}
        return report

    def _stored_summary(self, request: Request) -> Report:
        """A summary through the store: per chunk its tally and its violations, resumable.

        Local chunks fly on the kernel's threads in this process; with ``--scheduler`` each
        chunk is a Dask task.  Signals are held to the end of a chunk, so what is committed
        is what is counted.
        """
        from checkers.campaigns.jobs import Job
        from checkers.explore import kernel

        job = Job.of(lattice=request.lattice, n=request.n, min_len=request.min_len, fuel=request.fuel,
                     resolver_name=request.resolver_name, resolver=request.resolver, engine="kernel",
                     min_distance=request.min_distance, margins=request.margins)
        got, figures = run_tally_chunks(request, job, compile=kernel.ensure_compiled,
                                        desc=f"N={request.n} {request.resolver_name} kernel/store")
        if got is None:
            return Report(Tally(request.lattice), complete=False)
        first = min((v[0] for v in got.violations.values() if v), default=None)
        report = Report(got.tally, first, got.violations, complete=got.complete)
        if got.overflow:
            figures["simulator_fallbacks"] = got.overflow
        report.stats = {"kernel": figures, "store": store_stats(got)}
        return report

    def _on_cluster(self, request: Request) -> Report:
        """An exhaustive summary on a Dask cluster: slices of indices as summary tasks.

        Each task (:func:`checkers.explore.kernel.summarise_slice`) takes plain values and
        returns a few numbers, so the cluster ships kilobytes per slice instead of one
        record per configuration (the campaign path, used with ``--store``, records or
        samples).  Slices finish in any order; the merged tally is the same.
        """
        from checkers.campaigns.executors import DaskExecutor
        from checkers.explore import kernel

        executor = DaskExecutor(address=request.scheduler)  # one-line OptionError if unreachable
        client = executor.client
        total = request.total
        step = max(10_000, min(5_000_000, -(-total // (16 * executor.workers))))
        lattice = request.lattice
        common = dict(vertices=lattice.coords, lattice_spec=lattice.spec, n=request.n, min_len=request.min_len,
                      fuel=request.fuel, resolver=request.resolver, max_violations=request.max_violations,
                      margins=request.margins, min_distance=request.min_distance)
        bar = progress_bar(total=total, enabled=request.progress, desc=f"N={request.n} {request.resolver_name} kernel/dask")
        done: list[dict] = []
        complete = True
        futures = []
        try:
            from distributed import as_completed

            futures = [client.submit(kernel.summarise_slice, **common, start=a, stop=min(a + step, total), pure=False)
                       for a in range(0, total, step)]
            for future in as_completed(futures):
                part = future.result()
                done.append(part)
                bar.update(part["stop"] - part["start"])
        except KeyboardInterrupt:
            complete = False
            client.cancel(futures)
        finally:
            bar.close()
            executor.close()
        merged = kernel.merge_slices(lattice, done, max_violations=request.max_violations)
        if not complete:  # the first violations of a partial run are only those of the slices that finished
            merged.violations = {}
        report = Report(merged.tally, merged.first_violation, {k: v for k, v in merged.violations.items() if v},
                        complete=complete)
        report.stats = {"kernel": {"cluster_workers": executor.workers, "tasks": len(futures), "slice": step,
                                   "us_per_configuration": 1e6 * merged.seconds / max(1, merged.tally.configurations)}}
        return report

    def stats_lines(self, request: Request, report: Report) -> list[str]:
        k = report.stats.get("kernel")
        if k is None:
            return []
        if "tasks" in k:  # summary tasks on a Dask cluster
            return [f"  kernel on Dask       {k['tasks']} summary tasks of {k['slice']:,} on {k['cluster_workers']} "
                    f"worker thread(s), {k['us_per_configuration']:.2f} µs / configuration in the tasks"]
        us = ("no configuration" if k["us_per_configuration"] is None
              else f"{k['us_per_configuration']:.2f} µs / configuration")
        fallbacks = k.get("simulator_fallbacks")
        return [f"  kernel               {us}, {k['threads']} thread(s), peak memory {k['peak_memory_mb']:.0f} MiB"
                + (f", {fallbacks} run(s) handed to the simulator" if fallbacks else "")]


# First in the order of preference, whichever engine module was imported first.
register(KernelEngine(), before=next(iter(ENGINES), None))
