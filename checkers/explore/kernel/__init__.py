"""The compiled kernel: the implicit resolver flown in native code (numba), in constant memory.

``checkers.explore.kernel`` runs whole ranges of configurations of the implicit resolver
(``lookahead`` 1 or 2) and the collaborative rounds without a Python object per
configuration or per state: the configurations are unranked in native code, flown,
classified and tallied there, chunk by chunk, so memory does not grow with the number of
configurations.  Results are those of the reference simulator configuration by
configuration (``tests/test_kernel.py``).  Disturbances (SPEC §10) are in
:mod:`checkers.explore.kernel.disturbance`.

Entry points:

* :func:`unavailable` / :func:`refuses` — why the kernel cannot run here / this request;
* :func:`summarise` — the :class:`~checkers.results.Tally` and the first violating
  indices of every kind, over ``workers`` threads (the kernel releases the GIL);
* :func:`results` — one :class:`~checkers.results.ConfigResult` per configuration, in
  the order given, streamed chunk by chunk (``--results``, the campaign layer);
* :func:`kernel_engine` — the chunk engine of :mod:`checkers.explore.chunks`.

The first call in a fresh install compiles the kernel (about ten seconds) and says so
on stderr; numba caches the machine code (``cache=True``) so later processes load it.

May import: ``models``, ``resolvers``, :mod:`checkers.results`.
"""

from __future__ import annotations

import itertools
import math
import os
import signal
import sys
import threading
import time
import weakref
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE, LossOfSeparation
from models.traffic import Configuration, ConfigurationSpace

from checkers.explore.kernel.tables import MAX_SPACE
from checkers.results import ConfigResult, Tally, closest_of_safe, run_configuration

__all__ = [
    "unavailable",
    "refuses",
    "KernelSummary",
    "summarise",
    "results",
    "kernel_engine",
    "fly_configurations",
    "summarise_slice",
    "merge_slices",
    "ensure_compiled",
    "compile_announced",
    "resolver_tables",
    "index_chunks",
    "thread_count",
    "CHUNK",
    "Margins",
    "signals_to_the_main_thread",
    "beyond_types",
    "unrank_rows",
    "MAX_SPACE",
    "MAX_VERTICES",
    "MAX_AIRCRAFT",
    "MAX_FUEL",
    "worker_pool",
    "Block",
    "fly_block",
]

#: Configurations per chunk: the unit of memory (about 40 bytes + 4·N per configuration)
#: and of progress reporting.
CHUNK = 1 << 17
#: The kernel's data-type bounds (:func:`beyond_types`).  ``6·V`` must fit a packed slot of
#: 20 bits (:func:`~checkers.explore.kernel.tables.build_tables`), and the navigation table
#: takes ``6·V²`` bytes (25 MB at this bound, hex:23 has 1,657 vertices).
MAX_VERTICES = 2048
#: Aircraft per configuration: every per-aircraft array is int64 and the collective state
#: ``⌈N / per_word⌉`` packed words; 255 keeps a run's history under 8 MB per thread.
MAX_AIRCRAFT = 255
#: ``flown`` is int16 (a landing time is at most the fuel).
MAX_FUEL = 32_767

_CODES = (SAFE, LOSS_OF_SEPARATION, LIVELOCK, LATE)


def unavailable() -> str | None:
    """Why the kernel cannot run on this machine (numba missing or broken), else ``None``."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return "numba is not installed (pip install numba)"
    except Exception as exc:  # pragma: no cover - a broken numba / llvmlite install
        return f"numba cannot be imported: {exc}"
    return None


def refuses(*, resolver, lattice, n: int, space_size: int | None = None, fuel: int | None = None) -> str | None:
    """Why the kernel cannot run ``resolver`` on ``lattice`` with ``n`` aircraft, else ``None``.

    The kernel implements the implicit resolver of SPEC §5 (``lookahead`` 1 and 2, every
    ``hold`` option of §11) and the collaborative rounds; it reads any rule table, and any lattice, N and fuel within its
    data types (:func:`beyond_types`), in spaces of any size (``space_size`` is not a bound).
    """
    mode = _mode(resolver)
    if mode is None:
        return ("the kernel runs the implicit and collaborative resolvers only, not "
                f"{getattr(resolver, 'name', type(resolver).__name__)}")
    rules = getattr(resolver, "rules", None)
    if mode in (0, 3) and getattr(rules, "following", "legal") != "legal":
        return (f"rules {rules.name!r} use following = {rules.following!r} (no following, SPEC §5); "
                "the kernel implements following = 'legal' only")
    if mode in (1, 2) and getattr(resolver, "holds", False):
        return ("the collaborative resolver with {holds} (SPEC §11) is not compiled: "
                "the kernel implements its rounds without holds only")
    return beyond_types(lattice=lattice, n=n, fuel=fuel)


def beyond_types(*, lattice, n: int, fuel: int | None = None) -> str | None:
    """Why ``lattice``, ``n`` (and ``fuel``) exceed the kernel's data types, else ``None``.

    The bounds (docs/kernel.md, "Bounds"): at most :data:`MAX_VERTICES` vertices (a packed
    slot holds ``6·V`` in 20 bits; the navigation table is ``6·V²`` bytes), at most
    :data:`MAX_AIRCRAFT` aircraft, and a fuel of at most :data:`MAX_FUEL` (``flown`` is
    int16).  Spaces of any size are flown: from :data:`MAX_SPACE` configurations on the
    indices are unranked in Python (exact integers) and the kernel flies the plan rows.
    """
    if lattice.size > MAX_VERTICES:
        return (f"lattice {lattice.spec} has {lattice.size:,} vertices, more than the kernel's {MAX_VERTICES:,} "
                "(packed states, 6·V² navigation table)")
    if n > MAX_AIRCRAFT:
        return f"N={n} is more than the kernel's {MAX_AIRCRAFT} aircraft"
    if fuel is not None and fuel > MAX_FUEL:
        return f"fuel {fuel} is more than the kernel's {MAX_FUEL} (flown is a 16-bit count)"
    return None


def _mode(resolver) -> int | None:
    """The kernel's decision for ``resolver`` (exact classes: a subclass may decide otherwise)."""
    from resolvers.collaborative import CollaborativeGreedyResolver, CollaborativeResolver
    from resolvers.implicit import ImplicitResolver
    from resolvers.mixed import MixedResolver

    return {ImplicitResolver: 0, CollaborativeResolver: 1, CollaborativeGreedyResolver: 2,
            MixedResolver: 3}.get(type(resolver))


def _emask(resolver) -> int:
    """The equipped aircraft of a mixed fleet (SPEC §13) as a bit mask (0 for any other resolver)."""
    return sum(1 << k for k in getattr(resolver, "equipped", ()))


#: Tables already built per space (weakly: they go with it), keyed by mode, rules and priorities.
#: A stored campaign summarises its chunks one call each: at hex:2 N = 6 a chunk is 54,201
#: configurations, 33 ms of kernel, and rebuilding the tables cost 11 ms of it.
_BUILT: "weakref.WeakKeyDictionary[ConfigurationSpace, dict]" = weakref.WeakKeyDictionary()


def _tables(space, resolver, **kwargs):
    from resolvers.rules import DEFAULT_RULES

    from checkers.explore.kernel.tables import build_tables

    mode = _mode(resolver)
    rules = resolver.rules if mode in (0, 3) else DEFAULT_RULES
    emask = _emask(resolver) if mode == 3 else 0
    if space is None or set(kwargs) - {"priorities"}:
        return build_tables(space, rules, mode=mode, emask=emask, **kwargs)
    prio = kwargs.get("priorities")
    key = (mode, rules, None if prio is None else tuple(prio), emask)
    built = _BUILT.setdefault(space, {})
    if key not in built:
        built[key] = build_tables(space, rules, mode=mode, emask=emask, **kwargs)
    return built[key]


# -- compilation ---------------------------------------------------------------------
_COMPILED = threading.Lock()
_ready = False


def _cache_present(names: Sequence[str], module=None) -> bool:
    """Whether numba's cache holds machine code of every compiled function in ``names``."""
    if module is None:
        from checkers.explore.kernel import nominal as module
    try:
        from pathlib import Path

        path = Path(getattr(module, names[0])._cache.cache_path)
        return all(any(path.glob(f"*{name}*.nbi")) for name in names)
    except Exception:  # pragma: no cover - numba internals moved: announce to be safe
        return False


def _drop_cache(module) -> int:
    """Delete numba's cache files of ``module`` (index and machine code); how many."""
    from pathlib import Path

    dropped = 0
    for name in dir(module):
        cache = getattr(getattr(module, name), "_cache", None)
        path = getattr(cache, "cache_path", None)
        if path is None:
            continue
        stem = Path(module.__file__).stem
        for file in Path(path).glob(f"{stem}.*.nb[ic]"):
            try:
                file.unlink()
                dropped += 1
            except OSError:
                pass
        break  # one cache directory per module
    return dropped


def _inlined_sources(module) -> set[str]:
    """The source files of the compiled functions ``module`` calls from other modules, transitively.

    ``inline="always"`` copies a callee into its caller's machine code (the nominal flight holds
    :func:`.decision.decide`), and numba's cache checks only the caller's own file.
    """
    from numba.core.registry import CPUDispatcher

    files: set[str] = set()
    seen: set[str] = {module.__name__}
    todo = [vars(module)]
    while todo:
        for value in list(todo.pop().values()):
            if not isinstance(value, CPUDispatcher):
                continue
            owner = sys.modules.get(value.py_func.__module__)
            if owner is None or owner.__name__ in seen:
                continue
            seen.add(owner.__name__)
            files.add(owner.__file__)
            todo.append(vars(owner))
    return files


def _drop_stale(module) -> int:
    """Drop ``module``'s numba cache if a module it inlines from is newer than it; files dropped."""
    from pathlib import Path

    try:
        path = next(Path(getattr(module, name)._cache.cache_path) for name in dir(module)
                    if getattr(getattr(module, name), "_cache", None) is not None)
        indices = list(path.glob(f"{Path(module.__file__).stem}.*.nbi"))
        if not indices:
            return 0
        built = min(f.stat().st_mtime for f in indices)
        newest = max((Path(f).stat().st_mtime for f in _inlined_sources(module)), default=0.0)
    except (StopIteration, OSError, AttributeError, ImportError):  # pragma: no cover - no cache to judge
        return 0
    return _drop_cache(module) if newest > built else 0


def _cache_misses(names: Sequence[str], module) -> int:
    """Compiles of ``names`` that found no usable cache, so far in this process."""
    try:
        return sum(sum(getattr(module, name).stats.cache_misses.values()) for name in names)
    except AttributeError:  # pragma: no cover - numba internals moved
        return 0


def compile_announced(what: str, names: Sequence[str], warm: Callable[[], None], *, announce: bool,
                      module=None) -> float:
    """Run ``warm()`` (the first calls of the compiled functions ``names`` of ``module``,
    by default the nominal flight's, :mod:`.nominal`); seconds spent.

    A cache older than a module whose compiled functions ``module`` inlines (:mod:`.decision`,
    :mod:`._margins`) is dropped first: numba would load it, since it checks only
    ``module``'s own source file.

    A compilation (no cache yet: first run after install or after the kernel changed) is
    announced on stderr before it starts, since it takes about ten seconds, and its time
    after it ends (also when a stale cache was recompiled).

    Ctrl-C, SIGTERM and SIGHUP are held until ``warm()`` returns (:func:`deferred_interrupts`):
    an exception raised inside numba's compiler leaves the function broken for the rest of
    the process.  If ``warm()`` fails all the same (an unreadable cache file), the module's
    cache files are dropped and it is tried once more, which compiles from the source.
    A held interrupt is raised when the compile is done (and cached); the caller's "ready"
    flag stays unset, so the next call loads the cache (no announcement) and goes on.
    """
    from checkers.interrupts import deferred_interrupts

    if module is None:
        from checkers.explore.kernel import nominal as module
    with deferred_interrupts():  # from before the announcement: a signal after it is held too
        _drop_stale(module)  # e.g. decision.py changed since nominal.py's cache was written
        cached = _cache_present(names, module)
        if announce and not cached:
            print(f"aam-verify: compiling the {what} (first run only, 10 s to 2 min; numba caches it)...",
                  file=sys.stderr, flush=True)
        misses_before = _cache_misses(names, module)
        start = time.perf_counter()
        try:
            warm()
        except Exception:
            if not _drop_cache(module):
                raise
            warm()
        seconds = time.perf_counter() - start
        # a stale cache (the kernel changed since) is recompiled: say so afterwards
        missed = _cache_misses(names, module) > misses_before
        if announce and (not cached or missed):
            print(f"aam-verify: {what} compiled in {seconds:.1f} s (cached for later runs)", file=sys.stderr,
                  flush=True)
    return seconds


def ensure_compiled(*, announce: bool = True) -> float:
    """Compile (or load from numba's cache) the kernel once per process; seconds spent."""
    global _ready
    with _COMPILED:
        if _ready:
            return 0.0
        from models.lattice import hex_lattice
        from resolvers.rules import DEFAULT_RULES

        from checkers.explore.kernel import nominal
        from checkers.explore.kernel.tables import build_tables

        def warm() -> None:
            space = ConfigurationSpace(hex_lattice(1), 1, min_len=1)
            tables = build_tables(space, DEFAULT_RULES)
            block = _Block.empty(1, 1)
            _fly(tables, np.zeros(1, dtype=np.int64), 1, block, Margins().args(space.lattice))
            nominal.tally_block(block.code, block.flown, block.plans, tables.plan_len, np.zeros(5, np.int64),
                                  np.zeros(8, np.int64))

        seconds = compile_announced("native kernel", ("fly_rows", "unrank_block", "tally_block"), warm,
                                    announce=announce)
        _ready = True
        return seconds


# -- one block ------------------------------------------------------------------------
@dataclass
class _Block:
    """Per-configuration outputs of one chunk (reused from chunk to chunk)."""

    code: np.ndarray
    flown: np.ndarray
    los: np.ndarray
    plans: np.ndarray
    #: squared min_distance per configuration (``inf``: none or not asked for), :mod:`._margins`
    mind: np.ndarray = None

    @classmethod
    def empty(cls, size: int, n: int) -> "_Block":
        from checkers.explore.kernel.nominal import LOS_FIELDS

        return cls(np.zeros(size, np.int8), np.zeros((size, n), np.int16), np.zeros((size, LOS_FIELDS), np.int32),
                   np.zeros((size, n), np.int32), np.full(size, np.inf))

    def view(self, size: int) -> "_Block":
        return self.part(0, size)

    def part(self, a: int, b: int) -> "_Block":
        return _Block(self.code[a:b], self.flown[a:b], self.los[a:b], self.plans[a:b], self.mind[a:b])


@dataclass(frozen=True)
class Margins:
    """What the kernel measures and enforces beyond lattice separation (:mod:`._margins`).

    ``measure``: compute each configuration's ``min_distance`` (``--margins``);
    ``min_distance``: the min-distance rule ``D`` (``--min-distance``), if any.
    """

    measure: bool = False
    min_distance: float | None = None

    def args(self, lattice) -> tuple:
        """The trailing ``fly_rows`` arguments: margins flag, ``D²`` (0: no rule), coordinates."""
        from checkers.explore.kernel._margins import coordinate_tables

        thr = 0.0 if self.min_distance is None else self.min_distance * self.min_distance
        return (self.measure, thr, *coordinate_tables(lattice))


def unrank_rows(tables, indices: np.ndarray, plans: np.ndarray) -> None:
    """``plans[c]``: the plan ids of configuration ``indices[c]``.

    In native code for int64 ``indices``; an object array (a space of :data:`MAX_SPACE` or
    more configurations, :func:`index_chunks`) is unranked in Python with exact integers.
    """
    from checkers.explore.kernel.nominal import unrank_block

    if indices.dtype == object:
        unrank = tables.plan_ids()
        plans[:] = [unrank(int(i)) for i in indices]
    else:
        unrank_block(indices, tables.n, tables.ways, tables.gstart, tables.glen, plans)


def _fly(tables, indices: np.ndarray, fuel: int, block: _Block, margins: tuple) -> None:
    """Unrank ``indices`` into ``block.plans`` and fly them (native code, GIL released)."""
    from checkers.explore.kernel.nominal import NO_LOST, fly_rows

    unrank_rows(tables, indices, block.plans)
    fly_rows(block.plans, tables.plan_o, tables.plan_d, *tables.rules_args(fuel), block.code, block.flown, block.los,
             *margins, block.mind, tables.emask, NO_LOST, NO_LOST)


def _fly_submit(pool, tables, indices: np.ndarray, fuel: int, block: _Block, workers: int, margins: tuple) -> list:
    """Start flying ``indices`` into ``block`` on the pool's threads; the futures to wait for.

    Without a pool (one thread) or for a small block it flies here and now (no futures).
    """
    C = len(indices)
    if pool is None or workers <= 1 or C < 2048:
        _fly(tables, indices, fuel, block, margins)
        return []
    # Many small slices (at least 4 per thread, at most about 4,096 configurations each), so a
    # slow slice (long runs cluster by index) does not leave a core idle at the block's end.
    cuts = np.linspace(0, C, max(4 * workers, C // 4096) + 1).astype(np.int64)
    return [
        pool.submit(_fly, tables, indices[a:b], fuel, block.part(a, b), margins)
        for a, b in zip(cuts[:-1], cuts[1:]) if b > a
    ]


def _fly_parallel(pool, tables, indices: np.ndarray, fuel: int, block: _Block, workers: int, margins: tuple) -> None:
    """Fly ``indices`` into ``block`` on ``workers`` threads (the kernel holds no GIL)."""
    for f in _fly_submit(pool, tables, indices, fuel, block, workers, margins):
        f.result()


def _chunks(indices: Sequence[int] | None, total: int, size: int) -> Iterator[np.ndarray]:
    """int64 arrays of indices; object arrays (Python integers) for a space of :data:`MAX_SPACE` or more."""
    dtype = object if total >= MAX_SPACE else np.int64
    if indices is None or isinstance(indices, range) and indices.step == 1:
        lo, hi = (0, total) if indices is None else (indices.start, indices.stop)
        for a in range(lo, hi, size):
            yield np.array(range(a, min(a + size, hi)), dtype=dtype)
        return
    arr = np.asarray(indices, dtype=dtype)
    for a in range(0, len(arr), size):
        yield arr[a : a + size]


# -- summaries --------------------------------------------------------------------------
@dataclass
class KernelSummary:
    """The tally of the configurations flown, and the first violating indices of each kind.

    ``violations`` maps ``loss_of_separation``, ``livelock`` and ``fuel_emergency`` (late)
    to at most ``max_violations`` indices each, ascending.  ``overflow`` counts runs
    handed to the reference simulator (too long for the kernel's history).
    """

    tally: Tally
    violations: dict[str, list[int]] = field(default_factory=dict)
    overflow: int = 0
    seconds: float = 0.0
    compile_seconds: float = 0.0
    complete: bool = True

    @property
    def first_violation(self) -> int | None:
        firsts = [v[0] for v in self.violations.values() if v]
        return min(firsts) if firsts else None


def signals_to_the_main_thread() -> None:
    """Block SIGINT, SIGTERM and SIGHUP in the calling (worker) thread.

    A signal sent to the process goes to any thread that does not block it.  Python runs
    its handler in the main thread in any case, but only a signal delivered to the main
    thread wakes it from a wait (``future.result()``): with kernel threads that outlive a
    call, a Ctrl-C could land on one of them and be noticed only when the chunk ended.
    The initializer of every kernel worker thread.
    """
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM, signal.SIGHUP})


def worker_pool(k: int, name: str) -> ThreadPoolExecutor:
    """A pool of ``k`` threads that leave the process's signals to the main thread."""
    return ThreadPoolExecutor(max_workers=k, thread_name_prefix=name, initializer=signals_to_the_main_thread)


_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def _pool(k: int) -> ThreadPoolExecutor | None:
    """The process's pool of ``k`` kernel threads (``None`` for one: it flies in the caller).

    Kept from call to call: a stored campaign summarises each of its chunks in a call of
    its own, and should not pay for new threads and a drained pool every time.  Calls may
    share it (each waits for its own slices only).
    """
    if k <= 1:
        return None
    with _POOLS_LOCK:
        pool = _POOLS.get(k)
        if pool is None:
            pool = _POOLS[k] = worker_pool(k, f"kernel-{k}")
        return pool


def _threads(workers: int | None) -> int:
    """``workers`` threads, default every core this process may run on."""
    if workers is not None:
        return max(1, workers)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


#: The public name of the thread rule: the kernel engine reports the count it flew on.
thread_count = _threads
#: The kernel's tables for a resolver (``build_tables`` with the resolver's mode and rules).
resolver_tables = _tables
#: ``indices`` (``None``: the whole space) as int64 arrays of at most ``size`` indices.
index_chunks = _chunks
#: One chunk's per-configuration outputs (``code``, ``flown``, ``los``, ``plans``, ``mind``):
#: ``Block.empty(size, n)``, reused from chunk to chunk (bench scripts, notebooks).
Block = _Block
#: ``fly_block(tables, indices, fuel, block, margins)``: unrank ``indices`` into ``block.plans`` and
#: fly them on this thread (``margins``: :meth:`Margins.args`).
fly_block = _fly


def summarise(
    space: ConfigurationSpace,
    resolver,
    *,
    fuel: int,
    indices: Sequence[int] | None = None,
    workers: int | None = None,
    max_violations: int = 5,
    priorities: Sequence[int] | None = None,
    chunk: int = CHUNK,
    on_finished: Callable[[int], None] | None = None,
    margins: Margins = Margins(),
) -> KernelSummary:
    """The summary of ``space`` (or of ``indices`` in it) under ``resolver``.

    ``margins``: measure min_distance (the tally's smallest over the safe configurations)
    and/or apply a min-distance rule.

    Memory is :math:`O(\\text{chunk}·N)` whatever the size of the space; the tally keeps
    integer totals (flown per plan length), so it equals the per-configuration
    :class:`Tally` exactly.  ``on_finished(k)``: ``k`` more configurations are decided.
    A ``KeyboardInterrupt`` ends the run after the chunk in flight (``complete = False``).
    """
    from checkers.explore.kernel import nominal

    compile_seconds = ensure_compiled()
    start = time.perf_counter()
    lattice = space.lattice
    tables = _tables(space, resolver, priorities=priorities)
    total = space.count if indices is None else len(indices)
    k = _threads(workers)
    size = min(chunk, max(total, 1))
    # Two blocks: the threads fly the next chunk while this one is tallied, so no core waits
    # at the end of a chunk for the other's last slice.
    blocks = (_Block.empty(size, space.n), _Block.empty(size, space.n))
    counts = np.zeros(5, np.int64)
    flown_by_dist = np.zeros(int(tables.plan_len.max()) + 1, np.int64)
    firsts: dict[str, list[int]] = {LOSS_OF_SEPARATION: [], LIVELOCK: [], FUEL_EMERGENCY: []}
    kinds = ((1, LOSS_OF_SEPARATION), (2, LIVELOCK), (3, FUEL_EMERGENCY))
    fallback: list[ConfigResult] = []
    complete = True
    pool = _pool(k)
    margin_args = margins.args(lattice)
    closest = Tally(lattice)  # only its min_distance / min_distance_count

    def count(idx: np.ndarray, b: _Block, futures: list) -> None:
        for f in futures:
            f.result()
        nominal.tally_block(b.code, b.flown, b.plans, tables.plan_len, counts, flown_by_dist)
        if margins.measure:
            closest.add_closest(**_closest_of_safe(b))
        for code, kind in kinds:
            if len(firsts[kind]) < max_violations:
                hit = np.flatnonzero(b.code == code)[: max_violations - len(firsts[kind])]
                firsts[kind].extend(idx[hit].tolist())
        if counts[4]:  # runs too long for the kernel: the reference simulator decides them
            for c in np.flatnonzero(b.code == 4):
                fallback.append(run_configuration(lattice, space.unrank(int(idx[c])), resolver, fuel=fuel,
                                                  min_distance=margins.min_distance, margins=margins.measure))
            counts[4] = 0
        if on_finished is not None:
            on_finished(len(idx))

    in_flight = started = None
    try:
        for turn, idx in enumerate(_chunks(indices, space.count, chunk)):
            b = blocks[turn % 2].view(len(idx))
            started = (idx, b, _fly_submit(pool, tables, idx, fuel, b, k, margin_args))
            if in_flight is not None:
                count(*in_flight)
            in_flight = started
        if in_flight is not None:
            count(*in_flight)
    except KeyboardInterrupt:  # the chunk in flight is flown (waited for below) but not counted
        complete = False
    finally:
        for part in (in_flight, started):  # nothing of this call left running on the shared threads
            for f in part[2] if part is not None else ():
                f.exception()
    seconds = time.perf_counter() - start
    tally = Tally(lattice)
    kept = int(counts[0] + counts[2] + counts[3])
    tally.merge(
        configurations=int(counts[:4].sum()),
        outcomes={SAFE: int(counts[0]), LOSS_OF_SEPARATION: int(counts[1]), FUEL_EMERGENCY: int(counts[2] + counts[3]),
                  LIVELOCK: int(counts[2]), LATE: int(counts[3])},
        flown_by_dist={d: int(f) for d, f in enumerate(flown_by_dist.tolist()) if f},
        aircraft=kept * space.n,
        compute_seconds=seconds,
        min_distance=closest.min_distance,
        min_distance_count=closest.min_distance_count,
    )
    for r in fallback:
        tally.add(r)
        kind = r.violation
        if kind is not None:
            firsts[kind] = sorted(firsts[kind] + [r.index])[: max(max_violations, 0)]
    return KernelSummary(tally, firsts, overflow=len(fallback), seconds=seconds, compile_seconds=compile_seconds,
                         complete=complete)


def summarise_slice(
    *, vertices: Sequence[tuple[int, int]], lattice_spec: str, n: int, min_len: int, fuel: int, resolver,
    start: int, stop: int, max_violations: int = 5, margins: bool = False, min_distance: float | None = None,
) -> dict:
    """The summary of configurations ``start..stop-1`` as plain data: a task for a cluster.

    Everything comes in as plain values and the (picklable) resolver; a Dask worker on
    another host rebuilds the lattice and space and goes back as a small dict — ``outcomes``,
    ``flown_by_dist``, ``aircraft``, ``violations``, ``seconds`` — whatever the size of the
    slice, so a cluster ships kilobytes per task, not a record per configuration.
    :func:`merge_slices` adds them into one :class:`Tally`.
    """
    from models.lattice import Lattice

    lattice = Lattice(lattice_spec, tuple(tuple(v) for v in vertices))
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    s = summarise(space, resolver, fuel=fuel, indices=range(start, stop), workers=1, max_violations=max_violations,
                  margins=Margins(margins, min_distance))
    t = s.tally
    return {"start": start, "stop": stop, "configurations": t.configurations, "outcomes": dict(t.outcomes),
            "flown_by_dist": t.flown_by_dist, "aircraft": t.aircraft, "violations": s.violations,
            "seconds": s.seconds, "min_distance": t.min_distance, "min_distance_count": t.min_distance_count}


def merge_slices(lattice, slices: Iterable[dict], *, max_violations: int = 5) -> KernelSummary:
    """One :class:`KernelSummary` from :func:`summarise_slice` results (any order)."""
    tally = Tally(lattice)
    firsts: dict[str, list[int]] = {LOSS_OF_SEPARATION: [], LIVELOCK: [], FUEL_EMERGENCY: []}
    seconds = 0.0
    for part in sorted(slices, key=lambda p: p["start"]):
        tally.merge(configurations=part["configurations"], outcomes=part["outcomes"],
                    flown_by_dist={int(d): f for d, f in part["flown_by_dist"].items()}, aircraft=part["aircraft"],
                    compute_seconds=part["seconds"], min_distance=part.get("min_distance"),
                    min_distance_count=part.get("min_distance_count", 0))
        for kind, idx in part["violations"].items():
            firsts[kind] = (firsts[kind] + list(idx))[:max_violations]
        seconds += part["seconds"]
    return KernelSummary(tally, firsts, seconds=seconds)


def _closest_of_safe(block: _Block) -> dict:
    """The block's smallest squared min_distance over its safe runs, as a distance and a count."""
    got = closest_of_safe(block.mind, block.code == 0)
    return {"value": got["min_distance"], "count": got["min_distance_count"]}


# -- per-configuration results ------------------------------------------------------------
def _los_value(row, lattice) -> LossOfSeparation | None:
    from models.geometry import distance, pair_min_sq

    t, i, j, kind, a, b, c, d = row
    if t < 0:
        return None
    if kind == 0:
        return LossOfSeparation(t, (i, j), "vertex", vertex=a)
    if kind == 1:
        return LossOfSeparation(t, (i, j), "edge", edge=(a, b))
    co = lattice.coords
    return LossOfSeparation(t, (i, j), "distance", distance=distance(pair_min_sq(co[a], co[b], co[c], co[d])),
                            segments=((a, b), (c, d)))


def _to_results(lattice, resolver, fuel, confs: Sequence[Configuration], block: _Block, each: float,
                margins: Margins):
    codes = block.code.tolist()
    flown = block.flown.tolist()
    rows = block.los.tolist()
    closest = block.mind.tolist()
    for c, conf in enumerate(confs):
        code = codes[c]
        if code == 4:  # too long for the kernel's history: the reference simulator decides
            yield run_configuration(lattice, conf, resolver, fuel=fuel, min_distance=margins.min_distance,
                                    margins=margins.measure)
            continue
        outcome = _CODES[code] if code < 2 else FUEL_EMERGENCY
        subkind = None if code < 2 else _CODES[code]
        md = math.sqrt(closest[c]) if margins.measure and closest[c] != math.inf else None
        yield ConfigResult(conf, outcome, subkind, tuple(flown[c]), _los_value(rows[c], lattice), each,
                           min_distance=md)


def results(
    space: ConfigurationSpace,
    resolver,
    *,
    fuel: int,
    indices: Sequence[int] | None = None,
    workers: int | None = 1,
    priorities: Sequence[int] | None = None,
    chunk: int = 1 << 14,
    margins: Margins = Margins(),
) -> Iterator[ConfigResult]:
    """One :class:`ConfigResult` per configuration of ``indices`` (default: all), in that order.

    ``min_distance`` of each result is measured only with ``margins.measure`` (else ``None``).

    Streams chunk by chunk (memory :math:`O(\\text{chunk}·N)`).  ``seconds`` is the
    kernel's time of the chunk spread evenly over its configurations; ``run`` is
    ``None`` (a trace is re-simulated on demand).
    """

    ensure_compiled()
    lattice = space.lattice
    tables = _tables(space, resolver, priorities=priorities)
    plans = space.plans
    total = space.count if indices is None else len(indices)
    block = _Block.empty(min(chunk, max(total, 1)), space.n)
    k = _threads(workers)
    pool = worker_pool(k, "kernel-records") if k > 1 else None
    margin_args = margins.args(lattice)
    try:
        for idx in _chunks(indices, space.count, chunk):
            b = block.view(len(idx))
            start = time.perf_counter()
            _fly_parallel(pool, tables, idx, fuel, b, k, margin_args)
            each = (time.perf_counter() - start) / len(idx)
            confs = [Configuration(tuple(plans[p] for p in row), index)
                     for row, index in zip(b.plans.tolist(), idx.tolist())]
            yield from _to_results(lattice, resolver, fuel, confs, b, each, margins)
    finally:
        if pool is not None:
            pool.shutdown(wait=True)


def fly_configurations(
    lattice, configurations: Iterable[Configuration], resolver, *, fuel: int,
    priorities: Sequence[int] | None = None, chunk: int = 1 << 14, margins: Margins = Margins(),
) -> Iterator[ConfigResult]:
    """The kernel over configurations as given (any, canonical index or not), in order.

    All must have the same ``N``.  Memory :math:`O(\\text{chunk}·N)`.
    """
    from checkers.explore.kernel.nominal import NO_LOST, fly_rows

    it = iter(configurations)
    first = next(it, None)
    if first is None:
        return
    ensure_compiled()
    n, V = first.n, lattice.size
    tables = _tables(None, resolver, lattice=lattice, n=n, priorities=priorities)
    block = _Block.empty(chunk, n)
    margin_args = margins.args(lattice)
    pending = [first]
    while pending:
        for conf in it:
            pending.append(conf)
            if len(pending) == chunk:
                break
        b = block.view(len(pending))
        b.plans[:] = [[p.origin * V + p.destination for p in conf.plans] for conf in pending]
        start = time.perf_counter()
        fly_rows(b.plans, tables.plan_o, tables.plan_d, *tables.rules_args(fuel), b.code, b.flown, b.los,
                 *margin_args, b.mind, tables.emask, NO_LOST, NO_LOST)
        each = (time.perf_counter() - start) / len(pending)
        yield from _to_results(lattice, resolver, fuel, pending, b, each, margins)
        pending = [conf for conf in itertools.islice(it, 1)]  # the next chunk's first, if any


def kernel_engine(
    *, lattice, configurations: Iterable[Configuration], resolver, fuel: int, min_distance: float | None = None,
    margins: bool = False,
) -> Iterator[ConfigResult]:
    """The chunk engine (:mod:`checkers.explore.chunks`): the kernel over the configurations given.

    A request the kernel refuses (another resolver, numba missing)
    goes to the reference simulator, so the engine is total; ``--engine auto`` never
    picks it for such a request (:mod:`checkers.engines.kernel` says why).
    """
    confs = list(configurations)
    if not confs:
        return iter(())
    why = unavailable() or refuses(resolver=resolver, lattice=lattice, n=confs[0].n)
    if why is not None:
        return (run_configuration(lattice, c, resolver, fuel=fuel, min_distance=min_distance, margins=margins)
                for c in confs)
    return fly_configurations(lattice, confs, resolver, fuel=fuel, margins=Margins(margins, min_distance))
