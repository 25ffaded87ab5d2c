"""Jobs: what every chunk of one campaign shares, and how a worker runs a chunk.

May import: ``models``, ``resolvers``, :mod:`checkers.results`, :mod:`checkers.explore`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Callable, Sequence

from models.errors import OptionError
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.base import Resolver

from checkers.explore.chunks import CHUNK_ENGINES
from checkers.results import ConfigResult

__all__ = ["Job", "run_chunk", "tally_chunk", "robust_chunk", "share_context"]


@dataclass(frozen=True)
class Job:
    """What every chunk of one campaign shares.

    The lattice travels as its vertex list (a worker on another host cannot read a
    lattice file), the resolver as a pickled object and the engine as a function
    (pickled by reference), so a worker needs nothing but this value.
    """

    lattice_spec: str
    vertices: tuple[tuple[int, int], ...]
    n: int
    min_len: int
    fuel: int
    resolver_name: str
    resolver: Resolver = field(compare=False)
    engine_name: str = "simulate"
    engine: Callable = field(default=None, compare=False)
    #: The min-distance rule (``check-safety --min-distance D``), if any.
    min_distance: float | None = None
    #: Measure each result's ``min_distance`` (``check-safety --margins``).
    margins: bool = False
    #: The disturbance of a robustness campaign (SPEC §10: ``Delays`` / ``NonCompliance``), if any.
    disturbance: object = field(default=None, compare=False)

    @classmethod
    def of(
        cls, *, lattice: Lattice, n: int, min_len: int, fuel: int, resolver_name: str, resolver: Resolver,
        engine: str = "simulate", min_distance: float | None = None, margins: bool = False, disturbance=None,
    ) -> "Job":
        if engine not in CHUNK_ENGINES:
            raise OptionError(f"unknown engine {engine!r} (available: {', '.join(sorted(CHUNK_ENGINES))})")
        return cls(lattice.spec, tuple(lattice.coords), n, min_len, fuel, resolver_name, resolver, engine,
                   CHUNK_ENGINES[engine][0], min_distance, margins, disturbance)

    def describe(self) -> dict:
        """The parameters that determine every result: the store's campaign identity."""
        return {
            "vertices": [list(c) for c in self.vertices],
            "n": self.n,
            "min_len": self.min_len,
            "fuel": self.fuel,
            "resolver": self.resolver_name,
            "rules": self.resolver.describe(),
            "engine": self.engine_name,
            # only when set, so that the campaigns of stores written before the rule keep their keys
            **({"min_distance": self.min_distance} if self.min_distance is not None else {}),
            **({"margins": True} if self.margins else {}),
            **({"disturbance": self.disturbance.as_dict()} if self.disturbance is not None else {}),
            # a mixed fleet (SPEC §13) is its equipped set too: another set is another campaign
            **({"equipped": list(self.resolver.equipped)} if self.resolver_name == "mixed" else {}),
        }

    @cached_property
    def key(self) -> str:
        """A stable digest of :meth:`describe` (same on every host and Python)."""
        text = json.dumps(self.describe(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:32]


# -- the worker side ---------------------------------------------------------------
_CONTEXT: dict[str, tuple[Lattice, ConfigurationSpace]] = {}


def _context(job: Job) -> tuple[Lattice, ConfigurationSpace]:
    # Built once per worker process (lattice tables cost O(V^2)), reused by every chunk.
    ctx = _CONTEXT.get(job.key)
    if ctx is None:
        lattice = Lattice(job.lattice_spec, job.vertices)
        ctx = _CONTEXT[job.key] = (lattice, ConfigurationSpace(lattice, job.n, min_len=job.min_len))
    return ctx


def share_context(job: Job, lattice: Lattice, space: ConfigurationSpace) -> None:
    """Let chunks of ``job`` run in this process use the caller's lattice and space.

    (Instead of rebuilding them from the job: the same vertices, but new objects whose
    navigation and kernel tables would be built again.)  For in-process executors only; a
    worker elsewhere builds its own from the job.
    """
    _CONTEXT.setdefault(job.key, (lattice, space))


def run_chunk(job: Job, indices: Sequence[int]) -> list[ConfigResult]:
    """Run the configurations ``indices`` of ``job``; results in the order given.

    Runs are dropped (``run=None``): they are large, and a trace is re-simulated on demand.
    """
    lattice, space = _context(job)
    confs = [space.unrank(i) for i in indices]
    extra = {} if job.min_distance is None else {"min_distance": job.min_distance}
    if job.margins:
        extra["margins"] = True
    stream = job.engine(lattice=lattice, configurations=confs, resolver=job.resolver, fuel=job.fuel, **extra)
    return [replace(r, run=None) for r in stream]


def tally_chunk(job: Job, indices: Sequence[int], threads: int = 1) -> dict:
    """The kernel's summary of the configurations ``indices`` of ``job``, as plain data.

    What a stored kernel campaign keeps per chunk (:meth:`ResultStore.add_tally`): the
    :meth:`~checkers.results.Tally.merge` fields under ``tally``, every violating index of
    each kind under ``violations``, the kernel's ``seconds`` and ``overflow`` (runs handed to
    the reference simulator).  ``complete`` is False when a Ctrl-C cut the chunk short (it
    is then not stored).  Memory :math:`O(\\text{chunk}·N)`; a Dask worker gets only ``job``
    and a ``range`` or a list of indices.
    """
    from checkers.explore import kernel

    _, space = _context(job)
    s = kernel.summarise(space, job.resolver, fuel=job.fuel, indices=indices, workers=threads,
                         max_violations=len(indices), margins=kernel.Margins(job.margins, job.min_distance))
    t = s.tally
    return {
        "tally": {"configurations": t.configurations, "outcomes": dict(t.outcomes), "flown_by_dist": t.flown_by_dist,
                  "aircraft": t.aircraft, "compute_seconds": t.compute_seconds, "min_distance": t.min_distance,
                  "min_distance_count": t.min_distance_count},
        "violations": {k: list(v) for k, v in s.violations.items()},
        "seconds": s.seconds, "overflow": s.overflow, "complete": s.complete,
    }


def robust_chunk(job: Job, indices: Sequence[int], threads: int = 1) -> dict:
    """:func:`tally_chunk` of ``job`` plus its robustness under ``job.disturbance`` (SPEC §10).

    Adds ``robust``: the chunk's figures (``configurations``, ``loss_of_separation``,
    ``fuel_emergency``, ``robust``, ``by_aircraft`` for non-compliance as ``[LoS, fuel
    emergency]`` pairs per aircraft tried, ``one_delay_schedules`` and ``schedules_flown``
    for delays), and ``robust_violations``: every non-robust index of each kind, ascending.
    Both on the compiled kernel (:mod:`checkers.explore.kernel.disturbance`);
    memory :math:`O(\\text{chunk}·(N+K))`.
    """
    from checkers.explore.kernel.disturbance import robust_summary

    part = tally_chunk(job, indices, threads)
    if not part["complete"]:
        return part
    _, space = _context(job)
    r = robust_summary(space, job.resolver, fuel=job.fuel, disturbance=job.disturbance, indices=indices,
                       workers=threads, max_violations=len(indices))
    part["complete"] = r.complete
    part["seconds"] += r.seconds
    part["robust"] = {"configurations": r.configurations, "loss_of_separation": r.loss_of_separation,
                      "fuel_emergency": r.fuel_emergency, "robust": r.robust, "by_aircraft": r.by_aircraft,
                      "one_delay_schedules": r.one_delay_schedules, "schedules_flown": r.schedules_flown}
    part["robust_violations"] = {f"robust_{kind}": list(v) for kind, v in r.first.items()}
    return part
