"""The branching worst-case search of SPEC §10: every delay schedule, every non-compliant aircraft.

:func:`models.disturbance.canonical_witnesses` defines the canonical witnesses by plain
enumeration: every schedule of at most ``K`` delays, each re-flown from ``t = 0``.  This
module computes the same witnesses by explicit-state search with real branching:

* a **node** is ``(t, state, delays left)``; from it the run branches on every set of
  airborne aircraft delayed in the step ``t → t+1`` (at most the delays left), and
  every node is solved once (memoised), so the undisturbed prefix of all schedules and
  every state that several configurations or schedules reach is shared;
* a state is the canonical key of :class:`models.system.CanonicalSystem` (airborne
  ``(position, heading, destination)`` in priority order), so configurations share it;
  every step is one :func:`models.dynamics.step` (``delayed=``), the one delay step;
* once no delay is left the run is deterministic and its outcome depends on the time
  only through the fuel left: for that case a state stores its *distances* (steps to a
  loss of separation, steps to everyone landed, infinite for neither or a cycle), so
  the continuation is solved once per state, whatever the time it is reached at;
* a node's answer is its two canonical witnesses, found independently: the fewest
  delays, then the lexicographically smallest sorted list of ``(t, slot)``.  Slots are
  the node's own airborne aircraft in priority order; a child's witness is renumbered
  into its parent's slots when the parent takes it.  With the canonical priorities
  (aircraft ``k`` has priority ``k``) slot order is aircraft order at every node, so the
  lexicographic order of slots is that of aircraft and the root's slots are aircraft.

Non-compliance is one deterministic run per aircraft; its distances are memoised on
``(state, non-compliant slot)`` the same way.

Memory: every memo is dropped when the entries exceed ``max_entries`` (checked between
configurations), so memory stays bounded at any N at the price of some re-computation.

Complexity: one resolver decision per distinct state, one :func:`~models.dynamics.step`
per distinct ``(state, delayed set)``, and per node at most ``sum_{j<=b} C(m, j)`` children
for ``m`` airborne aircraft and ``b`` delays left.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from itertools import combinations
from typing import Callable, Iterable, Iterator

from models.disturbance import Delays, LostRounds, MixedEquipage, NonCompliance, RobustResult, Witnesses, fly, lost_successors
from models.dynamics import FUEL_EMERGENCY, LOSS_OF_SEPARATION, SAFE, step
from models.errors import OptionError
from models.lattice import Lattice
from models.navigation import nav_table
from models.state import Scenario, initial_state
from models.system import CanonicalSystem
from models.traffic import Configuration

__all__ = ["RobustSearch", "SearchStats", "robust_results", "refuses_resolver", "scenario_witnesses"]

INF = math.inf
#: The target of a step that lost separation (the all-landed target is the empty key).
_LOST = None
#: Memo entries kept before every memo is dropped (about 0.5 GiB of Python objects).
MAX_ENTRIES = 1_000_000

Key = tuple  # ((position, heading, destination), ...) of the airborne aircraft, priority order
Witness = tuple  # ((t, slot), ...) sorted ascending


@dataclass
class SearchStats:
    """Work counters: decisions (distinct states decided), steps (distinct ``(state, delayed)``
    steps), nodes (distinct ``(t, state, delays left)`` solved), flushes of the memo."""

    configurations: int = 0
    decisions: int = 0
    steps: int = 0
    nodes: int = 0
    flushes: int = 0
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"configurations": self.configurations, "decisions": self.decisions, "steps": self.steps,
                "nodes": self.nodes, "memo_flushes": self.flushes, "search_seconds": self.seconds}


def refuses_resolver(resolver, resolver_name: str) -> str | None:
    """Why the branching search cannot run ``resolver`` (one line), or ``None``.

    Every resolver can be searched: one with canonical states shares them between
    configurations, any other (the strategic planner, plan-following under disturbances,
    SPEC §10) is searched one configuration at a time (:func:`scenario_witnesses`).
    """
    return None


def _better(a: Witness | None, b: Witness | None) -> bool:
    """``a`` comes before ``b`` in the canonical order (fewest delays, then lexicographic)."""
    if a is None:
        return False
    return b is None or (len(a), a) < (len(b), b)


class RobustSearch:
    """Memoised worst-case search for one lattice, resolver and fuel (any number of configurations).

    Parameters
    ----------
    lattice, resolver:
        The resolver must declare ``canonical_states`` (its decision depends only on the
        airborne aircraft's positions, headings, destinations and relative priorities).
    fuel:
        ``F`` of SPEC §3: the run ends at ``t = F``.
    """

    def __init__(self, lattice: Lattice, resolver, *, fuel: int, max_entries: int = MAX_ENTRIES) -> None:
        self.lattice = lattice
        self.fuel = fuel
        self.resolver = resolver
        #: States shared between configurations (canonical keys); else one search per configuration.
        self.shared = bool(getattr(resolver, "canonical_states", False))
        self.system = CanonicalSystem(lattice, resolver.policy)
        self.stats = SearchStats()
        self.max_entries = max_entries
        self._nav = nav_table(lattice)
        self._decoded: dict[Key, tuple] = {}  # key -> (scenario, state, moves)
        self._steps: dict[tuple, tuple] = {}  # (key, delayed or ~nc) -> (target, remaining slots)
        self._free: dict[Key, tuple[float, float]] = {}  # key -> (steps to LoS, steps to all landed)
        self._nc: dict[tuple, tuple[float, float]] = {}  # (key, slot) -> the same, slot non-compliant
        self._nodes: dict[tuple, tuple] = {}  # (t, key, b) -> (LoS witness, FE witness)

    # -- one step --------------------------------------------------------------------
    def _decide(self, key: Key) -> tuple:
        got = self._decoded.get(key)
        if got is None:
            scenario, state = self.system.decode(key)
            got = self._decoded[key] = (scenario, state, self.system.policy_factory(scenario)(state))
            self.stats.decisions += 1
        return got

    def _step(self, key: Key, delayed: tuple[int, ...] = (), noncompliant: int | None = None) -> tuple:
        """``(target, remaining)`` of the step from ``key``: the successor key (``()`` when all
        landed, :data:`_LOST` after a loss of separation) and the slots still airborne."""
        memo = (key, delayed, noncompliant)
        got = self._steps.get(memo)
        if got is not None:
            return got
        scenario, state, moves = self._decide(key)
        if noncompliant is not None:  # it flies nav(p, h, dest) whatever was decided (SPEC §10)
            p, h, d = key[noncompliant]
            moves = list(moves)
            moves[noncompliant] = self._nav[(p * 6 + h) * self.lattice.size + d]
        result = step(scenario, state, tuple(moves), 0, delayed=frozenset(delayed))
        if result.losses:
            got = (_LOST, ())
        else:
            remaining = tuple(k for k, p in enumerate(result.state.positions) if p is not None)
            target = tuple((result.state.positions[k], result.state.headings[k], key[k][2]) for k in remaining)
            got = (target, remaining)
        self._steps[memo] = got
        self.stats.steps += 1
        return got

    # -- deterministic continuations ---------------------------------------------------
    def _distances(self, key: Key, noncompliant: int | None = None) -> tuple[float, float]:
        """Steps from ``key`` to a loss of separation and to everyone landed, fuel-free
        (``inf`` for the one that does not happen; both for a cycle), with slot
        ``noncompliant`` flying its nominal moves."""
        memo, table = ((key, noncompliant), self._nc) if noncompliant is not None else (key, self._free)
        got = table.get(memo)
        if got is not None:
            return got
        path: list = []
        on_path: set = set()
        k, nc = key, noncompliant
        while True:
            here = (k, nc) if nc is not None else k
            here_table = self._nc if nc is not None else self._free
            if here in here_table:
                tail = here_table[here]
                break
            if here in on_path:  # a cycle: no loss and no landing, ever
                tail = (INF, INF)
                break
            on_path.add(here)
            path.append((here, here_table))
            target, remaining = self._step(k, (), nc)
            if target is _LOST:
                tail = (0.0, INF)
                break
            if not target:
                tail = (INF, 0.0)
                break
            if nc is not None:
                nc = remaining.index(nc) if nc in remaining else None
            k = target
        dl, dland = tail
        for here, here_table in reversed(path):
            dl, dland = dl + 1, dland + 1
            here_table[here] = (dl, dland)
        return table[memo]

    def _outcome_from(self, key: Key, t: int, noncompliant: int | None = None) -> str:
        """The outcome of the deterministic run from ``key`` at time ``t``."""
        dl, dland = self._distances(key, noncompliant)
        left = self.fuel - t
        if dl <= left:
            return LOSS_OF_SEPARATION
        return SAFE if dland <= left else FUEL_EMERGENCY

    # -- branching ---------------------------------------------------------------------
    def _node(self, t: int, key: Key, b: int) -> tuple[Witness | None, Witness | None]:
        """The canonical (LoS, FE) witnesses of the node ``(t, key, b)``, ``b >= 1``, in its slots."""
        memo = (t, key, b)
        got = self._nodes.get(memo)
        if got is not None:
            return got
        los = fe = None
        m = len(key)
        for size in range(min(b, m) + 1):
            # Every candidate from here on has at least `size` delays: nothing can beat
            # witnesses already found with fewer.
            if los is not None and fe is not None and len(los) < size and len(fe) < size:
                break
            for delayed in combinations(range(m), size):
                prefix = tuple((t, s) for s in delayed)
                target, remaining = self._step(key, delayed)
                if target is _LOST:
                    if _better(prefix, los):
                        los = prefix
                    continue
                if not target:  # everyone landed
                    continue
                t1, left = t + 1, b - size
                if t1 == self.fuel:  # the run ends with aircraft airborne
                    if _better(prefix, fe):
                        fe = prefix
                    continue
                if left == 0:
                    outcome = self._outcome_from(target, t1)
                    if outcome == LOSS_OF_SEPARATION and _better(prefix, los):
                        los = prefix
                    elif outcome == FUEL_EMERGENCY and _better(prefix, fe):
                        fe = prefix
                    continue
                child_los, child_fe = self._node(t1, target, left)
                if child_los is not None:
                    w = prefix + tuple((tt, remaining[s]) for tt, s in child_los)
                    if _better(w, los):
                        los = w
                if child_fe is not None:
                    w = prefix + tuple((tt, remaining[s]) for tt, s in child_fe)
                    if _better(w, fe):
                        fe = w
        got = self._nodes[memo] = (los, fe)
        self.stats.nodes += 1
        return got

    # -- per configuration -------------------------------------------------------------
    def _root(self, scenario: Scenario) -> Key:
        if scenario.priorities != tuple(range(scenario.n)):
            raise OptionError("the branching explorer needs the canonical priorities (aircraft k has priority k): "
                              "the canonical witnesses are ordered by aircraft number")
        return self.system.initial(scenario)

    def witnesses(self, scenario: Scenario, budget: int) -> Witnesses:
        """The canonical witnesses of ``scenario`` under at most ``budget`` delays (SPEC §10).

        Equal to :func:`models.disturbance.canonical_witnesses` (a test pins them).
        """
        if not self.shared:
            return scenario_witnesses(scenario, self.resolver.disturbed_policy(scenario), fuel=self.fuel, budget=budget,
                                      stats=self.stats)
        los, fe = self._node(0, self._root(scenario), budget)
        return Witnesses(los, fe)

    def noncompliant(self, scenario: Scenario, aircraft: Iterable[int]) -> tuple[str | None, ...]:
        """Outcome per aircraft with that aircraft non-compliant (``None`` for those not in ``aircraft``)."""
        tried = set(aircraft)
        if not self.shared:  # one deterministic run per aircraft: the reference itself
            policy = self.resolver.disturbed_policy(scenario)
            return tuple(fly(scenario, policy, fuel=self.fuel, noncompliant=i).outcome if i in tried else None
                         for i in range(scenario.n))
        key = self._root(scenario)
        return tuple(self._outcome_from(key, 0, i) if i in tried else None for i in range(scenario.n))

    def result(self, configuration: Configuration, disturbance: Delays | NonCompliance) -> RobustResult:
        """The :class:`~models.disturbance.RobustResult` of one configuration."""
        scenario = Scenario.of(self.lattice, configuration)
        self.stats.configurations += 1
        if isinstance(disturbance, MixedEquipage):  # one deterministic run per equipped set (SPEC §13)
            return RobustResult(configuration.index, by_set=tuple(
                fly(scenario, self.resolver.with_equipped(e).policy(scenario), fuel=self.fuel).outcome
                for e in disturbance.sets))
        if isinstance(disturbance, LostRounds):  # the decision branches on who lost the round (SPEC §13)
            found = scenario_witnesses(scenario, self.resolver.coordinated(scenario), fuel=self.fuel,
                                       budget=disturbance.budget, stats=self.stats, branches=lost_successors)
            return RobustResult(configuration.index, witnesses=found, lost=True)
        if isinstance(disturbance, Delays):
            return RobustResult(configuration.index, witnesses=self.witnesses(scenario, disturbance.budget))
        return RobustResult(configuration.index,
                            noncompliant=self.noncompliant(scenario, disturbance.candidates(scenario.n)))

    def entries(self) -> int:
        return len(self._decoded) + len(self._steps) + len(self._free) + len(self._nc) + len(self._nodes)

    def bound_memory(self) -> None:
        """Drop every memo if they hold more than ``max_entries`` entries."""
        if self.entries() > self.max_entries:
            for memo in (self._decoded, self._steps, self._free, self._nc, self._nodes):
                memo.clear()
            self.stats.flushes += 1


def scenario_witnesses(scenario: Scenario, policy, *, fuel: int, budget: int,
                       stats: SearchStats | None = None, branches=None) -> Witnesses:
    """The canonical witnesses of one scenario, searched on its own states (SPEC §10).

    For resolvers whose decision is not a function of the canonical key: the strategic
    planner, whose policy under disturbances is plan-following
    (:class:`models.disturbance.PlanFollowing`, each aircraft's progress part of the state).
    A node is ``(t, state, progress, delays left)``, memoised; its branches are
    :func:`models.disturbance.successors` (the one transition function of the disturbed
    dynamics), each delay set of at most the delays left; aircraft are numbered as in the
    scenario, so the witnesses need no renumbering.  Equal to
    :func:`models.disturbance.canonical_witnesses` (a test pins them).  ``branches`` replaces
    :func:`~models.disturbance.successors` (same signature, the empty set first):
    :func:`~models.disturbance.lost_successors` searches lost rounds (SPEC §13) the same way.
    """
    from models.disturbance import successors

    successors = branches or successors

    nodes: dict[tuple, tuple] = {}
    ends: dict[tuple, str] = {}

    def undisturbed(t: int, state, progress) -> str:
        """The outcome of the run from ``(t, state, progress)`` with no more delays."""
        path = []
        outcome = None
        while outcome is None:
            memo = (t, state, progress)
            if memo in ends:
                outcome = ends[memo]
                break
            path.append(memo)
            first = successors(scenario, policy, state, t, fuel=fuel, progress=progress)[0]  # the empty delay set
            outcome = first.outcome
            t, state, progress = t + 1, first.step.state, first.progress
        for memo in path:
            ends[memo] = outcome
        return outcome

    def node(t: int, state, progress, b: int):
        memo = (t, state, progress, b)
        if memo in nodes:
            return nodes[memo]
        los = fe = None
        for succ in successors(scenario, policy, state, t, fuel=fuel, progress=progress):
            left = b - len(succ.delayed)
            if left < 0:
                continue
            prefix = tuple((t, i) for i in sorted(succ.delayed))
            if succ.outcome is None and left == 0:
                outcome = undisturbed(t + 1, succ.step.state, succ.progress)
                found = {outcome: prefix}
            elif succ.outcome is None:
                child_los, child_fe = node(t + 1, succ.step.state, succ.progress, left)
                found = {k: (prefix + w if w is not None else None) for k, w in
                         ((LOSS_OF_SEPARATION, child_los), (FUEL_EMERGENCY, child_fe))}
            else:
                found = {succ.outcome: prefix}
            if _better(found.get(LOSS_OF_SEPARATION), los):
                los = found[LOSS_OF_SEPARATION]
            if _better(found.get(FUEL_EMERGENCY), fe):
                fe = found[FUEL_EMERGENCY]
        nodes[memo] = (los, fe)
        return los, fe

    state = initial_state(scenario)
    found = Witnesses(*node(0, state, (0,) * scenario.n, budget))
    if stats is not None:  # nodes solved, and the states of the undisturbed continuations flown
        stats.nodes += len(nodes)
        stats.steps += len(ends)
    return found


def robust_results(
    lattice: Lattice,
    resolver,
    configurations: Iterable[Configuration],
    disturbance: Delays | NonCompliance,
    *,
    fuel: int,
    stats: SearchStats | None = None,
    on_finished: Callable[[int], None] | None = None,
    max_entries: int = MAX_ENTRIES,
) -> Iterator[RobustResult]:
    """One :class:`RobustResult` per configuration, in the order given, sharing one memo.

    ``on_finished(1)`` after each configuration (progress).
    """
    search = RobustSearch(lattice, resolver, fuel=fuel, max_entries=max_entries)
    try:
        for conf in configurations:
            start = time.perf_counter()
            yield search.result(conf, disturbance)
            search.stats.seconds += time.perf_counter() - start
            search.bound_memory()
            if on_finished is not None:
                on_finished(1)
    finally:
        if stats is not None:
            for name in ("configurations", "decisions", "steps", "nodes", "flushes", "seconds"):
                setattr(stats, name, getattr(stats, name) + getattr(search.stats, name))
