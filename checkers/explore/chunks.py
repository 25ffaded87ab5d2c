"""Per-configuration engines: what a campaign chunk runs.

A *chunk engine* turns an iterable of configurations into a stream of
:class:`~checkers.results.ConfigResult`, in the order given.  The plain engine,
``simulate``, runs the reference simulator once per configuration; faster engines (the
explicit-state explorer) register in :data:`CHUNK_ENGINES` (not the engine registry of
:mod:`checkers.engines`: these are what one chunk runs) and must produce the same results,
configuration by configuration.  Chunk engines are keyword-only callables with the
signature of :func:`simulate_engine`, picklable by reference (a Dask worker imports them).

May import: ``models``, ``resolvers``, :mod:`checkers.results` and the other engine modules.
"""

from __future__ import annotations

from typing import Callable, Iterable, Iterator

from models.lattice import Lattice
from models.traffic import Configuration
from resolvers.base import Resolver

from checkers.results import ConfigResult, run_configuration

__all__ = ["CHUNK_ENGINES", "ChunkEngine", "register_chunk_engine", "simulate_engine"]


def simulate_engine(
    *, lattice: Lattice, configurations: Iterable[Configuration], resolver: Resolver, fuel: int,
    min_distance: float | None = None, margins: bool = False,
) -> Iterator[ConfigResult]:
    """The reference engine: one :func:`models.dynamics.simulate` per configuration.

    Every chunk engine takes ``min_distance`` (the min-distance rule) and ``margins``
    (measure each result's ``min_distance``) as keywords.
    """
    for conf in configurations:
        yield run_configuration(lattice, conf, resolver, fuel=fuel, min_distance=min_distance, margins=margins)


ChunkEngine = Callable[..., Iterator[ConfigResult]]
#: name -> (engine, one-line description).
CHUNK_ENGINES: dict[str, tuple[ChunkEngine, str]] = {
    "simulate": (simulate_engine, "reference simulator, one run per configuration"),
}


def register_chunk_engine(name: str, engine: ChunkEngine, description: str) -> None:
    CHUNK_ENGINES[name] = (engine, description)


def _explicit_engine(**kwargs) -> Iterator[ConfigResult]:
    # Imported on first use: the explorer pulls in numpy tables a simulate-only worker never needs.
    from checkers.explore.scenarios import explicit_engine

    return explicit_engine(**kwargs)


register_chunk_engine("explicit", _explicit_engine, "explicit-state explorer: shared visited set, vectorised where it can")


def _kernel_engine(**kwargs) -> Iterator[ConfigResult]:
    # Imported on first use: numba is loaded only by a worker that runs kernel chunks.
    from checkers.explore.kernel import kernel_engine

    return kernel_engine(**kwargs)


register_chunk_engine("kernel", _kernel_engine, "compiled kernel (numba), implicit resolver; anything else goes to the simulator")
