"""One rule set, every configuration of one N: the only place that chooses the engine.

:func:`evaluate_rules` is what ``design-rules`` (and ``diff-rules``' totals) call; when the
engine registry (:mod:`checkers.explore.engines`) or a compiled kernel lands, this is the
one function to switch.  Today:

* ``lookahead = 1``: the vectorised summary (:func:`checkers.explore.fast_summary.summarise`,
  ``hex:2``: N = 3 in ~0.15 s, N = 4 in ~2.5 s, N = 5 in ~10 s measured on the shared machine);
* ``lookahead = 2``: :class:`~resolvers.implicit_batch.ImplicitBatch` has no two-step look-ahead,
  so the resolver offers no batch decision and the summary does not apply; these rule sets go
  through the explorer's generic path (the Python resolver state by state: N = 3 in ~5 s,
  N = 4 in ~40 s) — same results, slower.  Nothing is approximated.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Callable

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from checkers.explore.explicit import explicit_engine
from checkers.explore.fast_summary import summarise
from checkers.results import Tally

__all__ = ["Evaluation", "evaluate_rules", "engine_for"]


@dataclass(frozen=True)
class Evaluation:
    """The SPEC §8 summary of one rule set over every configuration of ``n`` aircraft."""

    n: int
    configurations: int
    safe: int
    loss_of_separation: int
    livelock: int
    late: int
    inefficiency: float | None
    engine: str
    seconds: float
    first_loss: int | None = None

    @property
    def violations(self) -> int:
        return self.loss_of_separation + self.livelock + self.late

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, doc: dict) -> "Evaluation":
        return cls(**doc)


def engine_for(rules: RightOfWay, lattice: Lattice, n: int) -> str:
    """The engine :func:`evaluate_rules` will use: ``"vectorised"`` or ``"generic explorer"``."""
    from checkers.explore.explicit import fast_batch

    return "vectorised" if fast_batch(lattice, ImplicitResolver(rules=rules), n) is not None else "generic explorer"


def evaluate_rules(
    rules: RightOfWay,
    *,
    lattice: Lattice,
    n: int,
    fuel: int = 20,
    min_len: int = 4,
    on_finished: Callable[[int], None] | None = None,
) -> Evaluation:
    """Every configuration of ``n`` aircraft on ``lattice`` under ``rules``, summarised.

    Complexity: one exhaustive exploration of the space (see the module docstring for times).
    """
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    resolver = ImplicitResolver(rules=rules)
    start = time.perf_counter()
    summary = summarise(space, resolver, fuel=fuel, on_finished=on_finished)
    if summary is not None:
        tally, engine = summary.tally, "vectorised"
        losses = summary.violations[LOSS_OF_SEPARATION]
        first_loss = int(losses[0]) if losses.size else None
    else:
        tally, engine, first_loss = Tally(lattice), "generic explorer", None
        for result in explicit_engine(lattice=lattice, configurations=space, resolver=resolver, fuel=fuel,
                                      on_finished=on_finished):
            tally.add(result)
            if first_loss is None and result.outcome == LOSS_OF_SEPARATION:
                first_loss = result.index
    out = tally.outcomes
    assert out[SAFE] + out[LOSS_OF_SEPARATION] + out[FUEL_EMERGENCY] == tally.configurations
    return Evaluation(
        n=n,
        configurations=tally.configurations,
        safe=out[SAFE],
        loss_of_separation=out[LOSS_OF_SEPARATION],
        livelock=out[LIVELOCK],
        late=out[LATE],
        inefficiency=tally.inefficiency,
        engine=engine,
        seconds=time.perf_counter() - start,
        first_loss=first_loss,
    )
