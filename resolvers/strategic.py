"""The strategic resolver: plan the whole scenario at once, minimum sum of landing times (SPEC §7).

:func:`strategic_optimum` proves the optimum of one configuration, in tiers from cheap to
expensive, every tier exact:

1. ``shortest-paths``: a conflict-free combination of shortest paths attains the lower
   bound ``Σ dist``, so it is optimal (:mod:`resolvers.plans`);
2. ``bound``: when the search of step 1 covered every combination and found none, every
   plan has an aircraft landing late, so the optimum is at least ``Σ dist + 1``; a
   prioritised plan (the best over up to :data:`MAX_ORDERS` aircraft orders) of that
   total is then optimal;
3. ``mip``: the time-expanded MIP (:mod:`resolvers.mip`).  With a prioritised plan of
   total ``U`` the MIP is asked for a plan of total ``≤ U − 1`` (each aircraft's horizon
   cut accordingly): "infeasible" proves ``U`` optimal, a solution is the optimum.
   Without one, the plain MIP with every horizon at the fuel decides, "infeasible"
   meaning no plan within the fuel exists.

The status is ``optimal``, ``infeasible`` (no conflict-free plan lands everyone within
the fuel: a fuel emergency is unavoidable) or ``unknown`` (the MIP's time limit ran out
before a proof; never reported as optimal).

What the resolver flies (:class:`StrategicResolver`): the optimal plan; on ``unknown``
the best plan found (the MIP incumbent or the prioritised plan); when no plan lands
everyone within the fuel, the best plan found with a horizon of ``LATE_FACTOR × fuel``
(the aircraft land late: ``check-safety`` reports a fuel emergency, ``late``); if even
that horizon admits no plan, the collaborative round from the start (its outcome is
then what ``check-safety`` reports).  The plan is cut free of repeated collective
positions first (:func:`resolvers.plans.without_cycles`), so the simulator never takes it
for a livelock.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Iterator

from models.disturbance import PlanFollowing
from models.dynamics import Policy
from models.lattice import Lattice
from models.state import Moves, Scenario, State
from models.traffic import Configuration

from .base import Resolver
from .mip import INFEASIBLE, OPTIMAL, SOLVERS, UNKNOWN, solve_mip
from .plans import Plan, plan_following_moves, plan_moves, prioritised_plan, shortest_path_plan, without_cycles

__all__ = [
    "OPTIMAL",
    "INFEASIBLE",
    "UNKNOWN",
    "SOLVERS",
    "METHODS",
    "Optimum",
    "strategic_optimum",
    "StrategicResolver",
    "LATE_FACTOR",
    "MAX_ORDERS",
    "best_prioritised_plan",
]

#: How the optimum was proved (``Optimum.method``).
METHODS = ("shortest-paths", "bound", "mip")

#: Aircraft orders the prioritised planner tries for its upper bound (all of them up to N = 4).
MAX_ORDERS = 24

#: Horizon, in multiples of the fuel, of the late plan flown when no plan is in time.
LATE_FACTOR = 4


@dataclass(frozen=True)
class Optimum:
    """The strategic optimum of one configuration.

    ``total`` is the optimum sum of landing times when ``status`` is ``optimal``, the
    best known upper bound when ``unknown`` (``None`` if none), ``None`` when
    ``infeasible``.  ``plan`` attains ``total``.  ``mip_seconds`` is the MIP's wall time
    (0 when no MIP was needed); ``lower_bound`` the best proven lower bound.
    """

    status: str
    total: int | None
    plan: Plan | None
    method: str
    lower_bound: int
    mip_seconds: float = 0.0
    mip_variables: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"Optimum.method must be one of {', '.join(METHODS)}, not {self.method!r}")

    @property
    def used_mip(self) -> bool:
        return self.method == "mip"


def _horizons(lattice: Lattice, configuration: Configuration, *, cap: int, upper: int | None) -> list[int]:
    """Per-aircraft horizons: in a plan of total ``≤ upper`` aircraft ``i`` lands by
    ``upper − Σ_{j≠i} dist_j`` (every other aircraft needs at least its distance)."""
    dists = [lattice.dist(p.origin, p.destination) for p in configuration.plans]
    total = sum(dists)
    if upper is None:
        return [cap] * len(dists)
    return [min(cap, upper - (total - d)) for d in dists]


def _orders(first: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
    """``first``, then other aircraft orders, at most :data:`MAX_ORDERS` in all."""
    yield first
    others = (order for order in itertools.permutations(first) if order != first)
    yield from itertools.islice(others, MAX_ORDERS - 1)


def best_prioritised_plan(
    lattice: Lattice, configuration: Configuration, *, first: tuple[int, ...], horizon: int, target: int = 0
) -> Plan | None:
    """The best prioritised plan over up to :data:`MAX_ORDERS` aircraft orders (an upper bound).

    Stops at the first plan of total ``≤ target`` (a known lower bound: nothing beats
    it).  Ties keep the earliest order tried, so ``first`` wins among equals.
    """
    best = None
    for order in _orders(first):
        plan = prioritised_plan(lattice, configuration, order=order, horizon=horizon)
        if plan is not None and (best is None or plan.total < best.total):
            best = plan
            if best.total <= target:
                break
    return best


def strategic_optimum(
    lattice: Lattice,
    configuration: Configuration,
    *,
    fuel: int,
    solver: str = "cbc",
    time_limit: float | None = 60.0,
    shortcuts: bool = True,
    order: tuple[int, ...] | None = None,
    holds: bool = False,
) -> Optimum:
    """The minimum sum of landing times of a conflict-free plan within ``fuel`` (SPEC §7).

    Parameters
    ----------
    shortcuts
        Use the exact shortcuts (tiers 1 and 2 of the module docstring) and the
        prioritised upper bound before the MIP; ``False`` solves the plain MIP with every
        horizon at ``fuel`` (for cross-checks).
    order
        The aircraft order tried first by the prioritised planner (default canonical);
        it only changes which of several optimal plans is returned, never the optimum.
    holds
        SPEC §11: the MIP has waiting arcs.  The shortcuts stay exact (``Σ dist`` is still a
        lower bound, a plan without holds still an upper bound).

    Complexity: at most 10⁴ shortest-path trials and :data:`MAX_ORDERS` space-time
    searches of :math:`O(N·V·F)`, then at most one MIP.
    """
    dists = [lattice.dist(p.origin, p.destination) for p in configuration.plans]
    lower = sum(dists)
    if max(dists) > fuel:
        return Optimum(INFEASIBLE, None, None, "bound", lower)
    order = tuple(range(configuration.n)) if order is None else order
    upper_plan = None
    if shortcuts:
        plan, exhausted = shortest_path_plan(lattice, configuration)
        if plan is not None:
            return Optimum(OPTIMAL, plan.total, plan, "shortest-paths", lower)
        lower += 1 if exhausted else 0
        upper_plan = best_prioritised_plan(lattice, configuration, first=order, horizon=fuel, target=lower)
        if upper_plan is not None and upper_plan.total == lower:
            return Optimum(OPTIMAL, upper_plan.total, upper_plan, "bound", lower)
    if upper_plan is None:
        mip = solve_mip(lattice, configuration, horizons=[fuel] * configuration.n, solver=solver, time_limit=time_limit,
                        holds=holds)
        if mip.status == INFEASIBLE:
            return Optimum(INFEASIBLE, None, None, "mip", lower, mip.seconds, mip.variables)
    else:
        # Is there a plan better than the prioritised one?  "Infeasible" proves it optimal.
        better = upper_plan.total - 1
        horizons = _horizons(lattice, configuration, cap=fuel, upper=better)
        mip = solve_mip(
            lattice, configuration, horizons=horizons, solver=solver, time_limit=time_limit, at_most=better,
            holds=holds,
        )
        if mip.status == INFEASIBLE:
            return Optimum(OPTIMAL, upper_plan.total, upper_plan, "mip", upper_plan.total, mip.seconds, mip.variables)
    if mip.status == OPTIMAL:
        return Optimum(OPTIMAL, mip.total, mip.plan, "mip", mip.total, mip.seconds, mip.variables)
    best = min((p for p in (mip.plan, upper_plan) if p is not None), key=lambda p: p.total, default=None)
    return Optimum(UNKNOWN, None if best is None else best.total, best, "mip", lower, mip.seconds, mip.variables)


class StrategicResolver(Resolver):
    """Fly the strategic plan: solved once per scenario, then followed step by step.

    Parameters
    ----------
    fuel
        The fuel the plan must land everyone within (the run's ``--fuel``).
    solver
        ``cbc`` (bundled with pulp) or ``highs`` (highspy).
    time_limit
        Seconds per MIP solve; ``None`` for no limit.
    holds
        SPEC §11: the MIP may keep an aircraft on a vertex for a step (waiting arcs), so its
        optimum is the oracle of resolvers that hold (``--holds``).
    """

    name = "strategic"

    def __init__(self, *, fuel: int = 20, solver: str = "cbc", time_limit: float | None = 60.0,
                 holds: bool = False) -> None:
        import math

        from models.errors import ResolverError

        from .mip import make_solver

        # Options may come from a trace file: refuse what the planner would crash on, in one line.
        if isinstance(fuel, bool) or not isinstance(fuel, int) or fuel < 1:
            raise ResolverError(f"resolver 'strategic': option 'fuel' must be an integer >= 1, not {fuel!r}")
        if time_limit is not None and (isinstance(time_limit, bool) or not isinstance(time_limit, (int, float))
                                       or not math.isfinite(time_limit) or time_limit <= 0):
            raise ResolverError(f"resolver 'strategic': option 'time_limit' must be a finite number > 0 or null, not {time_limit!r}")
        make_solver(solver, time_limit=time_limit)  # fail now, with one line, on a bad name
        self.fuel = fuel
        self.holds = holds
        self.solver = solver
        self.time_limit = time_limit

    def options(self) -> dict:
        # The plan depends on the fuel it is made within, so a trace must carry it.
        return {"fuel": self.fuel, "solver": self.solver, "time_limit": self.time_limit,
                **({"holds": True} if self.holds else {})}

    def plan_for(self, scenario: Scenario) -> tuple[Optimum, Plan | None]:
        """The optimum of ``scenario`` and the plan flown (see the module docstring)."""
        lat, conf = scenario.lattice, scenario.configuration
        order = tuple(sorted(range(scenario.n), key=lambda k: scenario.priorities[k]))
        opt = strategic_optimum(lat, conf, fuel=self.fuel, solver=self.solver, time_limit=self.time_limit, order=order,
                                holds=self.holds)
        plan = opt.plan
        if plan is None:
            late = LATE_FACTOR * self.fuel
            plan = best_prioritised_plan(lat, conf, first=order, horizon=late)
            if plan is not None:
                horizons = _horizons(lat, conf, cap=late, upper=plan.total)
                mip = solve_mip(lat, conf, horizons=horizons, solver=self.solver, time_limit=self.time_limit,
                                holds=self.holds)
                if mip.plan is not None and mip.plan.total < plan.total:
                    plan = mip.plan
        return opt, None if plan is None else without_cycles(plan)

    def policy(self, scenario: Scenario) -> Policy:
        _, plan = self.plan_for(scenario)
        if plan is None:
            from .collaborative import CollaborativeResolver

            return CollaborativeResolver().policy(scenario)
        table = plan_moves(scenario.lattice, plan)

        def follow(state: State) -> Moves:
            try:
                return table[state.positions]
            except KeyError:
                raise RuntimeError(f"the run left the strategic plan at positions {state.positions}") from None

        return follow

    def disturbed_policy(self, scenario: Scenario) -> PlanFollowing:
        """Plan-following under disturbances (SPEC §10): the plan is solved once, as
        :meth:`policy` does, and aircraft ``k`` flies its plan's ``c``-th move at its
        ``c``-th undelayed step, ``c = progress[k]``; a delayed aircraft flies the rest of
        its plan a step late, and nothing is re-planned.  An aircraft off its plan (only
        a non-compliant one, whose flown move is its nominal one) is given ``None``.
        Without a plan the collaborative round is flown, from the state, as in :meth:`policy`.
        """
        _, plan = self.plan_for(scenario)
        if plan is None:
            from .collaborative import CollaborativeResolver

            fallback = CollaborativeResolver().policy(scenario)
            return PlanFollowing(lambda state, progress: fallback(state))
        return PlanFollowing(plan_following_moves(scenario.lattice, plan))

    def decide(self, scenario: Scenario, state: State) -> Moves:
        return self.policy(scenario)(state)

    def decision_recorder(self, scenario: Scenario):
        """``state -> record`` in trace form: the plan, its status, each aircraft's planned path.

        The plan is solved once (as :meth:`policy` does).  ``round.plan`` gives the
        optimum's ``status``, ``method``, proven ``lower_bound`` and ``optimum`` total, the
        ``flown`` total of the plan flown and ``which`` plan that is (``optimal``, ``best
        known`` on an unknown status, ``late`` when no plan is in time); each airborne
        aircraft its ``path`` from now to landing and its ``move``.  Without any plan the
        resolver flies the collaborative round, recorded as such (``which: "none"``).
        """
        opt, plan = self.plan_for(scenario)
        lat = scenario.lattice
        summary = {"status": opt.status, "method": opt.method, "lower_bound": opt.lower_bound, "optimum": opt.total}
        if plan is None:
            from .collaborative import collaborative_record

            def fallback(state: State) -> dict:
                rec = collaborative_record(scenario, state)
                rec["round"]["plan"] = {**summary, "flown": None, "which": "none"}
                return rec

            return fallback
        which = "optimal" if opt.status == OPTIMAL else ("best known" if opt.plan is not None else "late")
        summary.update(flown=plan.total, which=which)
        table = plan_moves(lat, plan)
        # The plan's time step at each collective position (distinct: the plan has no cycles).
        times = {tuple(p[t] if t < len(p) - 1 else None for p in plan.paths): t
                 for t in range(max(len(p) for p in plan.paths) - 1)}

        def record(state: State) -> dict:
            moves = table[state.positions]
            t = times.get(state.positions)
            aircraft = []
            for k, (v, d) in enumerate(zip(state.positions, moves)):
                if v is None:
                    aircraft.append(None)
                    continue
                path = plan.paths[k][t:] if t is not None else ()
                aircraft.append({"at": list(lat.coords[v]), "heading": state.headings[k], "move": d,
                                 "path": [list(lat.coords[u]) for u in path]})
            return {"round": {"kind": "strategic", "plan": summary, "plan_t": t}, "aircraft": aircraft}

        return record
