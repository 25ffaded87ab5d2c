"""Campaigns: run many configurations on local cores or a Dask cluster, resumably.

A campaign is a :class:`Job` (lattice, N, fuel, resolver, engine: everything a worker
needs, picklable) plus a list of configuration indices.  It is cut into chunks of
indices; an :class:`Executor` runs chunks (in this process, on a local process pool, or
on a Dask distributed cluster) and hands them back in whatever order they finish.
:func:`run_campaign` writes every finished chunk to the :class:`~checkers.campaigns.store.ResultStore`
at once (so a killed run loses only chunks in flight) and yields results in canonical
index order, so the output is the same byte for byte whatever the workers.

Complexity: the main process holds at most ``window`` chunks of results at a time,
plus those finished early and waiting for their turn.
"""

from __future__ import annotations

import math
import os
import re
import signal
import sys
import threading
from dataclasses import dataclass
from typing import Iterable, Iterator, Protocol, Sequence

from models.errors import OptionError

from checkers.campaigns.jobs import Job, _context, robust_chunk, run_chunk, tally_chunk
from checkers.campaigns.store import ResultStore
from checkers.progress import progress_bar
from checkers.results import ConfigResult, Tally

__all__ = [
    "Executor",
    "InlineExecutor",
    "LocalExecutor",
    "DaskExecutor",
    "make_executor",
    "local_cores",
    "run_campaign",
    "default_chunk_size",
    "parse_scheduler_address",
    "die_with_parent",
    "MAX_LOCAL_WORKERS",
    "TallyCampaign",
    "run_tally_campaign",
    "tally_chunk_size",
    "chunk_digest",
]

#: Below this many configurations a pool costs more than it saves: run in-process.
INLINE_BELOW = 3000

#: How long to wait for a Dask scheduler to answer before "cannot connect" (distributed
#: retries a refused connection until then).
CONNECT_SECONDS = 10


# -- executors ----------------------------------------------------------------------
Task = tuple[int, Sequence[int]]  # (chunk number, indices)


class Executor(Protocol):
    """Runs :func:`run_chunk` over tasks; yields ``(chunk number, results)`` as they finish."""

    workers: int

    def map_unordered(self, job: Job, tasks: Iterable[Task], *, fn=run_chunk) -> Iterator[tuple[int, object]]:
        """``fn(job, indices)`` of every task (default :func:`run_chunk`), as they finish."""
        ...

    def close(self) -> None: ...


class InlineExecutor:
    """Chunks run one after the other in this process (tests, small runs, profiling).

    With ``ahead`` the next chunk is computed on a helper thread while the caller handles
    the one yielded (the kernel's stored summaries: its native threads release the GIL,
    so they fly chunk ``k+1`` while chunk ``k`` is committed to the store).  Results still
    come in task order; closing the iterator early waits for the chunk in flight, whose
    result is dropped.
    """

    workers = 1

    def __init__(self, *, ahead: bool = False) -> None:
        self.ahead = ahead

    def map_unordered(self, job: Job, tasks: Iterable[Task], *, fn=run_chunk) -> Iterator[tuple[int, object]]:
        if not self.ahead:
            for no, indices in tasks:
                yield no, fn(job, indices)
            return
        from checkers.explore.kernel import worker_pool

        it = iter(tasks)
        with worker_pool(1, "chunk-ahead") as helper:
            task = next(it, None)
            pending = None if task is None else (task[0], helper.submit(fn, job, task[1]))
            while pending is not None:
                no, future = pending
                result = future.result()
                task = next(it, None)
                pending = None if task is None else (task[0], helper.submit(fn, job, task[1]))
                yield no, result

    def close(self) -> None:
        pass


def _windowed(submit, wait_one, tasks: Iterable[Task], window: int):
    """Keep at most ``window`` tasks in flight; yield results as they complete.

    ``submit(task) -> handle``; ``wait_one(handles) -> (handle, result)`` removes and
    returns one finished handle.  Shared by the process-pool and Dask executors.
    """
    it = iter(tasks)
    inflight: dict = {}
    for task in it:
        inflight[submit(task)] = task[0]
        if len(inflight) >= window:
            break
    while inflight:
        handle, result = wait_one(inflight)
        no = inflight.pop(handle)
        nxt = next(it, None)
        if nxt is not None:
            inflight[submit(nxt)] = nxt[0]
        yield no, result


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None = None) -> None:
    """Make this (child) process die when its parent does, even by SIGKILL; ignore Ctrl-C.

    A worker of a killed ``check-safety`` would otherwise run on (re-parented to init)
    until its chunk — and, for a pool, its queue — is done.  On Linux the kernel sends
    SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``); elsewhere a daemon thread
    polls ``os.getppid()``.  Ctrl-C reaches every process of the terminal's group: the
    parent handles it (closes the pool, prints the partial summary), so the workers ignore
    it instead of printing a traceback each, and SIGTERM (how a pool is shut down) kills it
    outright.  Used as the pool's ``initializer``.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A fork inherits the command's handlers (SIGTERM/SIGHUP -> interrupt, checkers.cli.common):
    # a worker the pool terminates must just die, not print a KeyboardInterrupt traceback.
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    parent = os.getppid() if parent is None else parent
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            armed = False
    if os.getppid() != parent:  # the parent died before the prctl took effect
        os._exit(1)
    if not armed:  # pragma: no cover - not Linux
        def watch() -> None:
            import time

            while os.getppid() == parent:
                time.sleep(0.5)
            os._exit(1)

        threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


class LocalExecutor:
    """A process pool on the local cores (fork start: workers inherit loaded modules).

    Workers die with the parent (:func:`die_with_parent`), whatever kills it.
    """

    def __init__(self, *, workers: int) -> None:
        import concurrent.futures as cf
        import multiprocessing

        self.workers = workers
        self._pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                                            initializer=die_with_parent, initargs=(os.getpid(),))

    def map_unordered(self, job: Job, tasks: Iterable[Task], *, fn=run_chunk) -> Iterator[tuple[int, object]]:
        import concurrent.futures as cf

        def wait_one(inflight):
            done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
            fut = min(done, key=inflight.__getitem__)  # deterministic pick among finished ones
            return fut, fut.result()

        return _windowed(lambda t: self._pool.submit(fn, job, t[1]), wait_one, tasks, 4 * self.workers)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """The same chunks on a Dask distributed cluster (``tcp://HOST:PORT``)."""

    def __init__(self, *, address: str) -> None:
        address = parse_scheduler_address(address)
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - dask is a declared dependency
            raise OptionError("{scheduler} needs the Python package 'distributed' (pip install 'dask[distributed]')") from None
        try:
            self._client = Client(address, timeout=CONNECT_SECONDS)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            text = " ".join(str(exc).split()) or type(exc).__name__
            raise OptionError(f"cannot connect to Dask scheduler {address}: {text}") from None
        try:
            _check_workers_import_the_toolkit(self._client, address)
        except BaseException:
            self._client.close()
            raise
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map_unordered(self, job: Job, tasks: Iterable[Task], *, fn=run_chunk) -> Iterator[tuple[int, object]]:
        from distributed import wait

        client = self._client
        # One copy of the job on the cluster, not one per chunk.
        job_f = client.scatter(job, broadcast=True, hash=False)

        def submit(task):
            indices = task[1] if isinstance(task[1], range) else list(task[1])  # a range ships as three numbers
            return client.submit(fn, job_f, indices, pure=False)

        def wait_one(inflight):
            done = wait(list(inflight), return_when="FIRST_COMPLETED").done
            fut = min(done, key=inflight.__getitem__)
            return fut, fut.result()

        return _windowed(submit, wait_one, tasks, 4 * self.workers)

    @property
    def client(self):
        """The ``distributed.Client`` of the cluster (the kernel engine submits summary tasks to it)."""
        return self._client

    def close(self) -> None:
        self._client.close()


#: What a worker must import to run a chunk (the job's classes and the chunk functions).
_WORKER_IMPORT = "import checkers.campaigns.jobs"


def _check_workers_import_the_toolkit(client, address: str) -> None:
    """:class:`OptionError` (one line) unless every worker of ``client`` imports the toolkit.

    Why: a worker without ``checkers`` cannot unpickle a chunk; Dask then printed its
    traceback and the run ended in exit 3, or, when the scattered job failed to
    deserialise, waited for ever.  The probe is the builtin ``exec`` of an import
    statement, so that sending it needs nothing of the toolkit on the worker.
    """
    try:
        client.run(exec, _WORKER_IMPORT)
    except ImportError as exc:
        raise OptionError(f"{{scheduler}} {address}: a worker of the cluster cannot import the toolkit "
                          f"({' '.join(str(exc).split())}); install aam-verify where the workers run "
                          "(the same version as here), or start them from this checkout") from None


_ADDRESS = re.compile(r"(?P<scheme>[a-z]+)://(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(?P<port>[^/]*)")


def parse_scheduler_address(text: str) -> str:
    """``tcp://HOST:PORT`` (or ``tls://``) checked before Dask sees it.

    Dask answers ``garbage``, ``tcp://``, ``http://…`` or a port that is not a number with
    a ``ValueError`` traceback; here each is one line (:class:`OptionError`).
    """
    text = text.strip()
    m = _ADDRESS.fullmatch(text)
    if m is None:
        raise OptionError(f"{{scheduler}} {text!r}: expected tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)")
    if m["scheme"] not in ("tcp", "tls"):
        raise OptionError(f"{{scheduler}} {text!r}: scheme {m['scheme']}:// is not a Dask scheduler's; use tcp:// or tls://")
    port = m["port"]
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise OptionError(f"{{scheduler}} {text!r}: port {port!r} is not a number in 1..65535")
    return text


#: More local processes than this is a typo (``--workers 100000``), not a machine.
MAX_LOCAL_WORKERS = 512


def local_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def make_executor(*, workers: int | None = None, scheduler: str | None = None, total: int = 0) -> Executor:
    """The executor for the command-line options ``--workers`` / ``--scheduler``.

    ``scheduler`` wins; otherwise ``workers`` processes (default: the local cores), run
    in-process when there is one worker or fewer than :data:`INLINE_BELOW` configurations.
    """
    if scheduler is not None:
        if workers is not None:
            raise OptionError("{workers} and {scheduler} are exclusive: the cluster decides its workers")
        return DaskExecutor(address=scheduler)
    if workers is not None and workers > MAX_LOCAL_WORKERS:
        raise OptionError(f"{{workers}} {workers}: at most {MAX_LOCAL_WORKERS} local processes")
    k = local_cores() if workers is None else workers
    # No more processes than chunks: each would fork for nothing.
    k = min(k, max(1, math.ceil(total / default_chunk_size(total, k))))
    if k <= 1 or total < INLINE_BELOW:
        return InlineExecutor()
    return LocalExecutor(workers=k)


def default_chunk_size(total: int, workers: int) -> int:
    """About 16 chunks per worker, each of 50..2000 configurations (a chunk is a commit)."""
    return max(50, min(2000, math.ceil(total / (16 * max(1, workers)))))


def _chunks(indices: Sequence[int], size: int) -> list[Sequence[int]]:
    return [indices[k : k + size] for k in range(0, len(indices), size)]


def run_campaign(
    job: Job,
    indices: Sequence[int],
    *,
    executor: Executor | None = None,
    store: ResultStore | None = None,
    chunk_size: int | None = None,
    show_progress: bool = False,
    desc: str = "",
) -> Iterator[ConfigResult]:
    """Every result of ``indices`` (ascending), in that order, computing only what is new.

    Results already in ``store`` for this job are read back, not recomputed; every
    freshly computed chunk is committed to ``store`` as soon as it arrives.  The
    progress bar (rate, remaining time) counts stored results as already done.  The
    caller owns ``executor`` (and closes it); without one, chunks run in-process.
    """
    if store is not None and store.has_tallies(job):
        raise OptionError(f"{store.option} {store.path}: this campaign was stored without per-configuration records "
                          "(a run without {records}); resume it without them, or give a new {store} file")
    own = executor is None  # a caller's executor outlives this campaign
    executor = executor or InlineExecutor()
    size = chunk_size or default_chunk_size(len(indices), executor.workers)
    space = _context(job)[1]
    session = None
    plans: list[tuple[int, Sequence[int], list[int]]] = []
    done_total = 0
    for no, chunk in enumerate(_chunks(indices, size)):
        have = store.done_in(job, chunk[0], chunk[-1]) if store is not None else set()
        missing = [i for i in chunk if i not in have]
        done_total += len(chunk) - len(missing)
        plans.append((no, chunk, missing))
    if store is not None:
        session = store.begin_session(job, planned=len(indices), already=done_total)
    bar = progress_bar(total=len(indices), initial=done_total, enabled=show_progress, desc=desc)
    arrivals = executor.map_unordered(job, ((no, m) for no, _, m in plans if m))
    early: dict[int, list[ConfigResult]] = {}
    try:
        for no, chunk, missing in plans:
            while missing and no not in early:
                got_no, results = next(arrivals)
                if store is not None:
                    store.add(job, results, session=session)
                bar.update(len(results))
                early[got_no] = results
            fresh = early.pop(no, [])
            if len(missing) == len(chunk):
                yield from fresh
                continue
            stored = store.load(job, space, chunk[0], chunk[-1], wanted=set(chunk) - set(missing))
            yield from sorted(stored + fresh, key=lambda r: r.index)
    finally:
        bar.close()
        if own:
            executor.close()
        if store is not None and session is not None:
            store.end_session(session)


# -- stored summaries (the kernel's tally chunks) ----------------------------------------
def tally_chunk_size(total: int) -> int:
    """Configurations per stored tally chunk: a function of the request's size only.

    Never of the worker count, so a resume on other cores (or on a cluster) plans the same
    chunks and skips those done.  About 64 chunks, each 10,000..1,000,000 configurations
    (hex:3 N = 4: 3,345 chunks, a commit every second or so per core).
    """
    return max(10_000, min(1_000_000, math.ceil(total / 64)))


def chunk_digest(indices: Sequence[int]) -> str:
    """A chunk's identity in the store: its indices (a contiguous range by its bounds). :math:`O(C)`, ``O(1)`` for a range."""
    import hashlib

    if isinstance(indices, range) and indices.step == 1:
        return f"range:{indices.start}:{indices.stop}"
    import numpy as np

    return "sha256:" + hashlib.sha256(np.asarray(indices, dtype=np.int64).tobytes()).hexdigest()[:32]


@dataclass
class TallyCampaign:
    """The merged outcome of a stored tally campaign.

    ``violations``: the first ``max_violations`` indices of each kind, ascending, over the
    chunks in canonical order (stored and fresh alike).  ``resumed``: chunks read back from
    the store; ``computed``: chunks flown in this run; ``seconds``: their kernel time.
    ``robust`` (a robustness campaign, :func:`~checkers.campaigns.jobs.robust_chunk`): the
    chunks' robustness figures added up, ``None`` otherwise; its first non-robust indices
    are in ``violations`` under ``robust_loss_of_separation`` / ``robust_fuel_emergency``.
    """

    tally: Tally
    violations: dict[str, list[int]]
    complete: bool
    chunks: int
    resumed: int
    computed: int
    seconds: float
    overflow: int
    stored_violations: int
    robust: dict | None = None


def _add_robust(total: dict | None, part: dict) -> dict:
    """``total`` + one chunk's robustness figures (counts add; ``by_aircraft`` pairs add)."""
    if total is None:
        total = {k: (None if v is None else [[0, 0] for _ in v]) if k == "by_aircraft" else 0 for k, v in part.items()}
    for k, v in part.items():
        if k == "by_aircraft":
            if v is not None:
                total[k] = [[a + c, b + d] for (a, b), (c, d) in zip(total[k], v)]
        else:
            total[k] += v
    return total


def run_tally_campaign(
    job: Job,
    indices: Sequence[int],
    *,
    store: ResultStore | None,
    executor: Executor,
    threads: int = 1,
    max_violations: int = 5,
    show_progress: bool = False,
    desc: str = "",
    check=None,
) -> TallyCampaign:
    """Summarise ``indices`` with the kernel in stored chunks; skip the chunks ``store`` has.

    Each finished chunk is committed at once (its tally and its violations, packed: one
    transaction), so a run killed by any signal resumes from its last commit.  Chunks run
    in this process on ``threads`` kernel threads (an :class:`InlineExecutor`) or as tasks on
    a Dask cluster (one thread each).  ``check()`` is called after every chunk (raises
    ``KeyboardInterrupt`` to stop: the chunks committed so far are the partial result).
    A ``job`` with a ``disturbance`` runs :func:`~checkers.campaigns.jobs.robust_chunk`
    chunks (the robustness figures too).  ``store`` ``None``: the same chunks, kept in
    memory only (a robustness check on ``--scheduler`` without ``--store``).

    Complexity: memory :math:`O(\\text{chunk}·N + V_c)` for the violations ``V_c`` of one chunk;
    the store grows by one row per chunk and one packed row per kind of violation in it.
    """
    from functools import partial

    m = max(0, max_violations)
    chunk_fn = tally_chunk if job.disturbance is None else robust_chunk
    chunks = _chunks(indices, tally_chunk_size(len(indices)))
    known = store.tallies(job) if store is not None else {}
    plans = [(no, chunk, chunk_digest(chunk)) for no, chunk in enumerate(chunks)]
    have = {no: known[d] for no, _, d in plans if d in known}
    already = sum(len(chunk) for no, chunk, _ in plans if no in have)
    session = store.begin_session(job, planned=len(indices), already=already) if store is not None else None
    bar = progress_bar(total=len(indices), initial=already, enabled=show_progress, desc=desc)
    fn = partial(chunk_fn, threads=threads) if isinstance(executor, InlineExecutor) else chunk_fn
    fresh: dict[int, tuple[dict, dict[str, list[int]]]] = {}
    seconds, overflow, complete, fresh_violations = 0.0, 0, True, 0
    try:
        for no, part in executor.map_unordered(job, ((no, c) for no, c, _ in plans if no not in have), fn=fn):
            if not part["complete"]:  # a Ctrl-C reached the kernel inside the chunk: not a whole chunk
                raise KeyboardInterrupt
            _, chunk, digest = plans[no]
            fields = dict(part["tally"])
            violations = dict(part["violations"])
            if "robust" in part:
                fields["robust"] = part["robust"]
                violations.update(part["robust_violations"])
            if store is not None:
                store.add_tally(job, digest=digest, lo=chunk[0], hi=chunk[-1], count=len(chunk), tally=fields,
                                violations=violations, seconds=part["seconds"], session=session)
            fresh_violations += sum(len(v) for v in violations.values())
            fresh[no] = (fields, {k: v[:m] for k, v in violations.items()})
            seconds += part["seconds"]
            overflow += part["overflow"]
            bar.update(len(chunk))
            if check is not None:
                check()
    except KeyboardInterrupt:
        complete = False
    finally:
        bar.close()
        if store is not None:
            store.end_session(session)
    tally = Tally(_context(job)[0])
    kinds = ["loss_of_separation", "livelock", "fuel_emergency"]
    if job.disturbance is not None:
        kinds += ["robust_loss_of_separation", "robust_fuel_emergency"]
    firsts: dict[str, list[int]] = {kind: [] for kind in kinds}
    robust = None
    for no, _, _ in plans:
        if no in have:
            cid, fields = have[no]
            found = store.first_violations(cid, limit=m) if any(len(v) < m for v in firsts.values()) else {}
        elif no in fresh:
            fields, found = fresh[no]
        else:
            continue  # not done (interrupted)
        fields = dict(fields)
        if job.disturbance is not None:
            robust = _add_robust(robust, fields.pop("robust"))
        tally.merge(**fields)
        for kind, idx in found.items():
            if kind in firsts:
                firsts[kind] = (firsts[kind] + list(idx))[:m]
    return TallyCampaign(tally, {k: v for k, v in firsts.items() if v}, complete and len(have) + len(fresh) == len(plans),
                         len(plans), len(have), len(fresh), seconds, overflow,
                         store.violation_count(job) if store is not None else fresh_violations, robust)
