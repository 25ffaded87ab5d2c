"""Which configurations ``check-safety --smc`` flies, and how one chunk of them is flown.

Sample ``s`` (0, 1, 2, …) is in chunk ``c = s // CHUNK``.  Chunk ``c`` draws its
:data:`CHUNK` indices one by one by ``random.Random(f"aam-verify/smc/{S}/{c}").randrange(count)``
(a string seed: the same stream on every host and Python, SPEC §2's canonical index space), so a
chunk's configurations depend on the seed ``S`` and the chunk number only — never on the
worker that flies it or on how many workers there are.  Draws are independent and uniform
(with replacement): the samples of a Monte Carlo estimate.

:func:`fly_chunk` takes plain values (:class:`SmcJob`) and returns one
:class:`~checkers.results.ConfigResult` per sample, in draw order (with ``robust`` set under a
disturbance): the task a Dask worker runs.

May import: ``models``, ``resolvers``, :mod:`checkers.results`, :mod:`checkers.explore`,
:mod:`checkers.robustness`.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, replace
from typing import Any

from models.lattice import Lattice
from models.traffic import ConfigurationSpace

__all__ = ["CHUNK", "SmcJob", "chunk_indices", "fly_chunk", "chunk_engine", "fly_samples"]

#: Samples per chunk: part of the sampling rule (it fixes which stream draws sample ``s``).
CHUNK = 4096


def chunk_indices(count: int, *, seed: int, chunk: int, size: int = CHUNK) -> list[int]:
    """The ``size`` indices chunk ``chunk`` draws (exact integers, any ``count``)."""
    rng = random.Random(f"aam-verify/smc/{seed}/{chunk}")
    return [rng.randrange(count) for _ in range(size)]


@dataclass(frozen=True, kw_only=True)
class SmcJob:
    """Everything a chunk needs, as plain picklable values (a worker on another host rebuilds the rest)."""

    lattice_spec: str
    vertices: tuple[tuple[int, int], ...]
    n: int
    min_len: int
    fuel: int
    resolver: Any
    engine: str  # "kernel" or "simulate"
    seed: int
    disturbance: Any = None
    #: ``--relative-error``'s importance sampler (:mod:`checkers.smc.conflicts`) instead of uniform draws.
    importance: bool = False

    def describe(self) -> dict:
        """The parameters that determine every chunk (the store's identity, with the chunk size)."""
        return {"smc": 1, "chunk": CHUNK, "importance": self.importance, "lattice": self.lattice_spec, "vertices": [list(v) for v in self.vertices],
                "n": self.n, "min_len": self.min_len, "fuel": self.fuel, "seed": self.seed,
                "resolver": self.resolver.describe(),
                "disturbance": None if self.disturbance is None else self.disturbance.as_dict()}


_SPACES: dict[tuple, ConfigurationSpace] = {}


def _space(job: SmcJob) -> ConfigurationSpace:
    # Built once per process (the lattice's tables cost O(V²)); the kernel caches its tables per
    # space.  Only the last one is kept: a process running check after check must not grow.
    key = (job.lattice_spec, job.vertices, job.n, job.min_len)
    if key not in _SPACES:
        share_space(job, ConfigurationSpace(Lattice(job.lattice_spec, job.vertices), job.n, min_len=job.min_len))
    return _SPACES[key]


def share_space(job: SmcJob, space: ConfigurationSpace) -> None:
    """Let chunks flown in this process use the caller's space (and its cached kernel tables)."""
    key = (job.lattice_spec, job.vertices, job.n, job.min_len)
    if _SPACES.get(key) is not space:
        _SPACES.clear()
        _SPACES[key] = space


def chunk_engine(*, resolver, lattice, n: int, fuel: int, disturbance=None) -> str:
    """``kernel`` when the compiled kernel runs this resolver, lattice, N and fuel; else ``simulate``."""
    from checkers.explore import kernel

    why = kernel.unavailable() or kernel.refuses(resolver=resolver, lattice=lattice, n=n, fuel=fuel)
    if why is None and disturbance is not None:
        from checkers.explore.kernel.disturbance import refuses_disturbance

        why = refuses_disturbance(disturbance, n=n)
    return "simulate" if why else "kernel"


def fly_chunk(job: SmcJob, chunk: int, *, size: int = CHUNK, workers: int = 1) -> list:
    """The results of chunk ``chunk``'s first ``size`` draws, in draw order.

    The kernel (``job.engine == "kernel"``) or the reference simulator; under a disturbance
    each result carries its :class:`~models.disturbance.RobustResult` (``robust``).
    """
    space = _space(job)
    indices = chunk_indices(space.count, seed=job.seed, chunk=chunk)[:size]
    if job.engine == "kernel":
        from checkers.explore import kernel

        results = list(kernel.results(space, job.resolver, fuel=job.fuel, indices=indices, workers=workers))
        if job.disturbance is None:
            return results
        from checkers.explore.kernel.disturbance import robust_results

        robust = robust_results(space, job.resolver, fuel=job.fuel, disturbance=job.disturbance, indices=indices,
                                workers=workers)
        return [replace(r, robust=x) for r, x in zip(results, robust)]
    confs = [space.unrank(i) for i in indices]
    if job.disturbance is None:
        from checkers.explore.chunks import simulate_engine

        return list(simulate_engine(lattice=space.lattice, configurations=confs, resolver=job.resolver, fuel=job.fuel))
    from checkers.robustness.engine import robust_stream

    return list(robust_stream(space.lattice, job.resolver, confs, job.disturbance, fuel=job.fuel, n=job.n))


def fly_samples(job: SmcJob, chunk: int, *, size: int = CHUNK, workers: int = 1) -> tuple[list, list[bool] | None]:
    """Chunk ``chunk``: its results, and with ``job.importance`` the coin of each sample.

    Importance-sampled chunk ``c`` draws from ``random.Random(f"aam-verify/smc-is/{S}/{c}")``:
    per sample a plan pair, the rest of the configuration, then the coin ``Z ~ Bernoulli(1/m)``
    (:mod:`checkers.smc.conflicts`).
    """
    if not job.importance:
        return fly_chunk(job, chunk, size=size, workers=workers), None
    from models.traffic import Configuration

    from checkers.smc.conflicts import pair_sampler

    space = _space(job)
    sampler = pair_sampler(space, job.resolver)
    rng = random.Random(f"aam-verify/smc-is/{job.seed}/{chunk}")
    confs, coins = [], []
    for _ in range(size):
        ids, m = sampler.draw(rng)
        coins.append(rng.random() * m < 1)
        confs.append(Configuration(tuple(space.plans[i] for i in ids), space.index_of(ids)))
    if job.engine == "kernel":
        from checkers.explore.kernel import fly_configurations

        results = list(fly_configurations(space.lattice, confs, job.resolver, fuel=job.fuel))
    else:
        from checkers.explore.chunks import simulate_engine

        results = list(simulate_engine(lattice=space.lattice, configurations=confs, resolver=job.resolver,
                                       fuel=job.fuel))
    return results, coins
