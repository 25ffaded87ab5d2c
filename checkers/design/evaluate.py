"""One rule set, every configuration of one N: the only place that chooses the engine.

:func:`evaluate_rules` is what ``design-rules`` calls.  It asks the engine registry
(:func:`checkers.engines.base.choose`, as ``check-safety --engine auto``) for the
fastest engine that can run an exhaustive, summary-only, in-process request, so a faster
engine (the compiled kernel) is used as soon as it is registered.  Today that is:

* ``lookahead = 1`` and ``lookahead = 2``: ``summary``, the vectorised explorer, at N = 3 and
  the compiled ``kernel`` from N = 4 on (both run the two-step look-ahead);
* the no-following option (``following = "give_way"``, SPEC §5): the kernel refuses it, the
  vectorised step declines it, and ``simulate`` runs the reference simulator once per
  configuration (the Python resolver; ``hex:2``: N = 3 in ~5 s, N = 4 in ~60 s, measured on the
  shared machine) — same results, slower.  Nothing is approximated.

Records stored before the registry was used name the engine ``vectorised`` (= ``summary``)
or ``generic explorer`` (= ``explicit`` on its generic path).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from models.dynamics import FUEL_EMERGENCY, LATE, LIVELOCK, LOSS_OF_SEPARATION, SAFE
from models.lattice import Lattice
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from checkers.engines.base import Request, choose

__all__ = ["Evaluation", "evaluate_rules", "engine_for", "is_fast", "FAST_ENGINES", "DelayRobustness",
           "evaluate_robustness", "ROBUSTNESS_ENGINE", "MixedFailures", "evaluate_mixing", "refuses_mixing",
           "MIXING_ENGINE"]

#: Engines that fly a rule set without the Python resolver per state (the rest are far slower).
FAST_ENGINES = frozenset({"summary", "kernel", "vectorised"})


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


def _request(rules: RightOfWay, lattice: Lattice, n: int, fuel: int, min_len: int) -> Request:
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    return Request(space=space, resolver=ImplicitResolver(rules=rules), fuel=fuel, max_violations=1)


def engine_for(rules: RightOfWay, lattice: Lattice, n: int, *, fuel: int = 20, min_len: int = 4) -> str:
    """The name of the engine :func:`evaluate_rules` will use (``summary``, ``explicit``, ...)."""
    return choose(_request(rules, lattice, n, fuel, min_len)).engine.name


def is_fast(rules: RightOfWay, lattice: Lattice, n: int) -> bool:
    """Whether the chosen engine flies the rule set without the Python resolver per state
    (today: not for the no-following tables, ``following = "give_way"``, which ``simulate`` runs)."""
    return engine_for(rules, lattice, n) in FAST_ENGINES


def evaluate_rules(
    rules: RightOfWay,
    *,
    lattice: Lattice,
    n: int,
    fuel: int = 20,
    min_len: int = 4,
    engine: str = "auto",
) -> Evaluation:
    """Every configuration of ``n`` aircraft on ``lattice`` under ``rules``, summarised.

    ``engine``: a registry name, or ``"auto"`` (the first that can).  Complexity: one
    exhaustive exploration of the space (see the module docstring for times).
    """
    request = _request(rules, lattice, n, fuel, min_len)
    choice = choose(request, engine)
    start = time.perf_counter()
    report = choice.engine.run(request)
    seconds = time.perf_counter() - start
    tally = report.tally
    if tally is None or not report.complete:
        raise RuntimeError(f"engine {choice.engine.name} gave no complete tally")  # not a summary engine
    out = tally.outcomes
    assert out[SAFE] + out[LOSS_OF_SEPARATION] + out[FUEL_EMERGENCY] == tally.configurations == len(request.space)
    losses = report.violations.get(LOSS_OF_SEPARATION) or [None]
    return Evaluation(
        n=n,
        configurations=tally.configurations,
        safe=out[SAFE],
        loss_of_separation=out[LOSS_OF_SEPARATION],
        livelock=out[LIVELOCK],
        late=out[LATE],
        inefficiency=tally.inefficiency,
        engine=choice.engine.name,
        seconds=seconds,
        first_loss=losses[0],
    )


# -- robustness to one delay (SPEC §10) -----------------------------------------------------


@dataclass(frozen=True)
class DelayRobustness:
    """How many configurations of ``n`` aircraft one delay breaks under a rule set.

    ``configurations`` were checked (``set`` says which: ``exhaustive`` or a seeded
    sample); ``loss_of_separation`` / ``fuel_emergency`` count those with a one-delay
    witness of each kind, ``not_robust`` those with either (SPEC §10).
    """

    n: int
    configurations: int
    set: str
    loss_of_separation: int
    fuel_emergency: int
    not_robust: int
    engine: str
    seconds: float

    @property
    def fraction(self) -> float:
        return self.not_robust / self.configurations if self.configurations else 0.0

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, doc: dict) -> "DelayRobustness":
        return cls(**doc)


#: What :func:`evaluate_robustness` runs: the branching explorer of SPEC §10
#: (:mod:`checkers.robustness.search`, tested equal to the reference semantics).
ROBUSTNESS_ENGINE = "branching explorer"


def evaluate_robustness(
    rules: RightOfWay, *, lattice: Lattice, n: int, fuel: int = 20, min_len: int = 4, sample: int | None = None,
    seed: int = 0,
) -> DelayRobustness:
    """The configurations of ``n`` aircraft (all, or a seeded sample of ``sample``) not robust
    to one delay under ``rules``, by the branching explorer (one memo shared by the
    configurations; measured about three times faster than re-flying every schedule at N = 3).
    Complexity: one resolver decision per distinct state and delay budget left."""
    from models.disturbance import Delays

    from checkers.robustness.search import robust_results

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    if sample is None or sample >= len(space):
        indices, set_text = range(len(space)), "exhaustive"
    else:
        indices, set_text = space.sample_indices(sample, seed), f"sample of {sample:,} (seed {seed})"
    resolver = ImplicitResolver(rules=rules)
    start = time.perf_counter()
    confs = (space.unrank(i) for i in indices)
    witnesses = (r.witnesses for r in robust_results(lattice, resolver, confs, Delays(1), fuel=fuel))
    los = fe = bad = total = 0
    for w in witnesses:
        total += 1
        los += w.loss_of_separation is not None
        fe += w.fuel_emergency is not None
        bad += not w.robust
    return DelayRobustness(n=n, configurations=total, set=set_text, loss_of_separation=los, fuel_emergency=fe,
                           not_robust=bad, engine=ROBUSTNESS_ENGINE, seconds=time.perf_counter() - start)


# -- mixing with the collaborative round (SPEC §13) ----------------------------------------


@dataclass(frozen=True)
class MixedFailures:
    """How many configurations of ``n`` aircraft fail when the unequipped fly ``rules``.

    A configuration fails if some non-empty proper equipped set (the equipped aircraft fly the
    collaborative round, the others the implicit table) ends in a loss of separation or a fuel
    emergency: the count of ``check-safety --equipped mixed`` (SPEC §13).  ``loss_of_separation``
    / ``fuel_emergency`` count the configurations with a set failing that way, ``fails`` those
    with either, over all ``configurations`` (exhaustive).
    """

    n: int
    configurations: int
    loss_of_separation: int
    fuel_emergency: int
    fails: int
    engine: str
    seconds: float

    @property
    def fraction(self) -> float:
        return self.fails / self.configurations if self.configurations else 0.0

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, doc: dict) -> "MixedFailures":
        return cls(**doc)


#: What :func:`evaluate_mixing` runs: the compiled kernel's mixed-equipage search.
MIXING_ENGINE = "kernel"


def _mixed_fleet(rules: RightOfWay):
    from resolvers.mixed import MixedResolver

    # No aircraft equipped: the disturbance (every equipped set) decides who is.
    return MixedResolver(equipped=[], rules=rules)


def refuses_mixing(rules: RightOfWay, *, lattice: Lattice, n: int, fuel: int = 20) -> str | None:
    """Why :func:`evaluate_mixing` cannot fly ``rules`` (today: numba missing, the no-following
    tables, lattices beyond the kernel's types), else ``None``."""
    from checkers.explore import kernel

    return kernel.unavailable() or kernel.refuses(resolver=_mixed_fleet(rules), lattice=lattice, n=n, fuel=fuel)


def evaluate_mixing(rules: RightOfWay, *, lattice: Lattice, n: int, fuel: int = 20, min_len: int = 4) -> MixedFailures:
    """The configurations of ``n`` aircraft that fail under some non-empty proper equipped set
    when the unequipped fly ``rules`` (``check-safety --equipped mixed``), exhaustively.

    Complexity: every configuration flown once per equipped set (``2^n - 2`` sets) on the
    compiled kernel; hex:2, N = 4: ~2-3 s per table (measured on the shared machine).

    Raises
    ------
    ValueError
        If the kernel cannot fly the table (:func:`refuses_mixing` says why).
    """
    from models.disturbance import MixedEquipage
    from resolvers.mixed import equipage_sets

    from checkers.explore.kernel.mixed import robust_figures

    why = refuses_mixing(rules, lattice=lattice, n=n, fuel=fuel)
    if why is not None:
        raise ValueError(why)
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    start = time.perf_counter()
    f = robust_figures(space, _mixed_fleet(rules), fuel=fuel, disturbance=MixedEquipage(equipage_sets(n)))
    return MixedFailures(n=n, configurations=f.configurations, loss_of_separation=f.loss_of_separation,
                         fuel_emergency=f.fuel_emergency, fails=f.configurations - f.robust, engine=MIXING_ENGINE,
                         seconds=time.perf_counter() - start)
