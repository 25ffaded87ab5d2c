"""The strategic resolver's time-expanded MIP (SPEC §7), in pulp.

Binary ``x[i,v,t]``: aircraft ``i`` at vertex ``v`` at time ``t``; binary ``y[i,u,w,t]``:
it flies ``u → w`` during ``t → t+1``.  Constraints:

* ``x[i, origin_i, 0] = 1`` (the only variable of ``i`` at ``t = 0``);
* every vertex but the destination sends on exactly what it holds:
  ``Σ_w y[i,v,w,t] = x[i,v,t]``; nothing leaves the destination (landing removes the
  aircraft, so it also never passes through it).  With ``holds`` (SPEC §11) the ``w`` include
  ``v`` itself: a *waiting arc* ``y[i,v,v,t]`` keeps the aircraft on ``v`` for a step, at the
  cost of that time unit; it uses the vertex at ``t + 1`` and no edge;
* ``x[i,w,t+1] = Σ_v y[i,v,w,t]`` (flow conservation);
* at most one aircraft per vertex per time (landing ones included) and per undirected
  edge per step (with the vertex constraint this forbids exactly the swaps: two aircraft
  on the same edge in the same direction would share the start vertex);
* landing by the horizon: there is no variable off the destination at ``T_i``, so the
  unit of flow must end there.

Objective: ``Σ_i Σ_t t · x[i, dest_i, t]``, the sum of landing times.

Reachability pruning: ``x[i,v,t]`` exists only if ``dist(origin_i, v) ≤ t`` and
``dist(v, dest_i) ≤ T_i − t``.  ``T_i`` is the fuel, or less when an upper bound ``U`` of
the optimum is known: in a plan of total ``≤ U`` aircraft ``i`` lands by
``U − Σ_{j≠i} dist_j`` since every other aircraft needs at least its distance.  This
keeps the models small (a few hundred variables on ``hex:2``) without losing any optimum.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Sequence

from models.errors import OptionError
from models.lattice import NO_VERTEX, Lattice
from models.traffic import Configuration

from .plans import Plan

__all__ = ["OPTIMAL", "INFEASIBLE", "UNKNOWN", "SOLVERS", "MipResult", "solve_mip", "make_solver"]

OPTIMAL = "optimal"
INFEASIBLE = "infeasible"
UNKNOWN = "unknown"

#: ``--solver`` names.
SOLVERS = ("cbc", "highs")


@dataclass(frozen=True)
class MipResult:
    """What one MIP solve proved.

    ``status`` is :data:`OPTIMAL` (``total`` is the optimum and ``plan`` attains it),
    :data:`INFEASIBLE` (no conflict-free plan lands everyone by the horizons) or
    :data:`UNKNOWN` (stopped by the time limit without proof; ``plan`` is the incumbent
    if the solver had one, ``total`` its value).
    """

    status: str
    total: int | None
    plan: Plan | None
    seconds: float
    variables: int


def make_solver(name: str, *, time_limit: float | None):
    """The pulp solver object for ``name`` (``cbc`` bundled with pulp, ``highs`` via highspy).

    Raises
    ------
    OptionError
        For an unknown name or a solver that is not available here.
    """
    import pulp

    if name == "cbc":
        # PuLP 3.3 deprecates the bundled-CBC class in favour of COIN_CMD with the
        # separate pulp[cbc] binary; the bundled one is what a fresh install has.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return pulp.PULP_CBC_CMD(msg=False, timeLimit=time_limit)
    if name == "highs":
        solver = pulp.HiGHS(msg=False, timeLimit=time_limit)
        if not solver.available():
            raise OptionError("{solver} highs needs the Python package 'highspy', which is not installed")
        _swallow_highs_banner()
        return solver
    raise OptionError(f"unknown MIP solver {name!r} (available: {', '.join(SOLVERS)})")


def _swallow_highs_banner() -> None:
    """Create the process's first ``Highs`` object with stdout closed.

    HiGHS prints a copyright banner on stdout at its first instance in a process, before
    any option can silence it; that line would corrupt ``check-safety --json``.
    """
    global _BANNER_DONE
    if _BANNER_DONE:
        return
    import os
    import sys

    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    _BANNER_DONE = True


_BANNER_DONE = False


def _vertex_times(lattice: Lattice, origin: int, dest: int, horizon: int) -> list[list[int]]:
    """``layers[t]``: vertices aircraft may occupy at ``t`` (reachability pruning)."""
    dist = lattice.dist
    layers = []
    for t in range(horizon + 1):
        layer = [
            v
            for v in range(lattice.size)
            if dist(origin, v) <= t and dist(v, dest) <= horizon - t and (v != dest or t > 0)
        ]
        layers.append(layer)
    return layers


def solve_mip(
    lattice: Lattice,
    configuration: Configuration,
    *,
    horizons: Sequence[int],
    solver: str = "cbc",
    time_limit: float | None = None,
    at_most: int | None = None,
    holds: bool = False,
) -> MipResult:
    """Solve the time-expanded MIP with per-aircraft horizons ``horizons[i]``.

    ``holds`` adds the waiting arcs of SPEC §11 (module docstring): the optimum is then the
    oracle of resolvers that hold, never above the optimum without them.

    ``at_most`` adds ``Σ landing times ≤ at_most``: with ``at_most = U − 1`` for a known
    plan of total ``U``, "infeasible" proves that plan optimal, which the solver usually
    shows faster than it closes the gap of the unconstrained model.

    Complexity: the model has :math:`O(N·V·T·6)` variables before pruning; the solve is
    exponential in the worst case, milliseconds on ``hex:2`` with tight horizons.
    """
    import pulp

    start = time.perf_counter()
    nbrs = lattice.neighbours
    prob = pulp.LpProblem("strategic", pulp.LpMinimize)
    at_vertex: dict[tuple[int, int], list] = {}
    on_edge: dict[tuple[int, int, int], list] = {}
    landing_terms = []
    flights: list[dict[tuple[int, int, int], pulp.LpVariable]] = []
    count = 0
    for i, (fp, horizon) in enumerate(zip(configuration.plans, horizons)):
        o, dest = fp.origin, fp.destination
        layers = _vertex_times(lattice, o, dest, horizon)
        x = {}
        for t, layer in enumerate(layers):
            for v in layer:
                x[v, t] = _binary(prob, f"x_{i}_{v}_{t}")
                at_vertex.setdefault((v, t), []).append(x[v, t])
        y = {}
        outgoing: dict[tuple[int, int], list] = {}
        incoming: dict[tuple[int, int], list] = {}
        for (v, t), _ in x.items():
            if v == dest or t == horizon:
                continue
            for d in range(6):
                w = nbrs[v * 6 + d]
                if w != NO_VERTEX and (w, t + 1) in x:
                    var = y[v, w, t] = _binary(prob, f"y_{i}_{v}_{w}_{t}")
                    outgoing.setdefault((v, t), []).append(var)
                    incoming.setdefault((w, t + 1), []).append(var)
                    on_edge.setdefault((min(v, w), max(v, w), t), []).append(var)
            if holds and (v, t + 1) in x:  # a waiting arc: the vertex at t + 1, no edge
                var = y[v, v, t] = _binary(prob, f"y_{i}_{v}_{v}_{t}")
                outgoing.setdefault((v, t), []).append(var)
                incoming.setdefault((v, t + 1), []).append(var)
        count += len(x) + len(y)
        if (o, 0) not in x:  # the origin cannot reach the destination by the horizon
            return MipResult(INFEASIBLE, None, None, time.perf_counter() - start, count)
        prob += x[o, 0] == 1, f"origin_{i}"
        for (v, t), var in x.items():
            if v != dest:
                prob += pulp.lpSum(outgoing.get((v, t), [])) == var, f"out_{i}_{v}_{t}"
            if t > 0:
                prob += pulp.lpSum(incoming.get((v, t), [])) == var, f"in_{i}_{v}_{t}"
        landing_terms += [t * x[dest, t] for t in range(horizon + 1) if (dest, t) in x]
        flights.append(y)
    for (v, t), vars_ in at_vertex.items():
        if len(vars_) > 1:
            prob += pulp.lpSum(vars_) <= 1, f"vertex_{v}_{t}"
    for (u, w, t), vars_ in on_edge.items():
        if len(vars_) > 1:
            prob += pulp.lpSum(vars_) <= 1, f"edge_{u}_{w}_{t}"
    prob += pulp.lpSum(landing_terms)
    if at_most is not None:
        prob += pulp.lpSum(landing_terms) <= at_most, "at_most"
    prob.solve(make_solver(solver, time_limit=time_limit))
    seconds = time.perf_counter() - start
    if prob.status == pulp.LpStatusInfeasible:
        return MipResult(INFEASIBLE, None, None, seconds, count)
    has_solution = prob.sol_status in (pulp.LpSolutionOptimal, pulp.LpSolutionIntegerFeasible)
    plan = _extract(configuration, flights) if has_solution else None
    status = OPTIMAL if prob.sol_status == pulp.LpSolutionOptimal else UNKNOWN
    return MipResult(status, None if plan is None else plan.total, plan, seconds, count)


def _extract(configuration: Configuration, flights: list[dict]) -> Plan:
    """Follow each aircraft's chosen edges from its origin to its destination."""
    paths = []
    for fp, y in zip(configuration.plans, flights):
        step = {(v, t): w for (v, w, t), var in y.items() if (var.varValue or 0) > 0.5}
        path = [fp.origin]
        while path[-1] != fp.destination:
            path.append(step[path[-1], len(path) - 1])
        paths.append(tuple(path))
    return Plan(tuple(paths))


def _binary(prob, name: str):
    """A binary variable of ``prob``: PuLP ≥ 3.3 attaches it to the model (and deprecates
    free-standing ``LpVariable``); older PuLP only has the free-standing form."""
    import pulp

    if hasattr(prob, "add_variable"):
        return prob.add_variable(name, cat=pulp.LpBinary)
    return pulp.LpVariable(name, cat=pulp.LpBinary)
