"""Two-aircraft liveness: every run lands both aircraft, with a bound on extra distance.

**Ranking argument** (one Z3 query per obligation, over *every* state, reachable or not):

``rank``
    for every state of two airborne aircraft, ``R = dist(p0, dest0) + dist(p1, dest1)``
    strictly decreases in the next step (a landing aircraft's distance is 0);
``single``
    a lone airborne aircraft's distance decreases by one each step.

Together with the pairwise safety theorem (no loss ever), ``R`` is a ranking function:
both aircraft land within ``R(0) = d0 + d1`` steps, so no livelock and
``flown_k ≤ d_k + d_j``: each aircraft's extra distance is at most the other's plan length.

**Tightest constant bound** (finite lattices): with termination proved, runs last at most
``2·diameter`` steps, so bounded model checking from every configuration is complete:
``B`` is the least value for which "some aircraft is still airborne ``dist + B`` steps
after take-off" is ``unsat``; the ``sat`` answer for ``B - 1`` is a configuration attaining
``B`` (re-flown by the simulator).  On the plane only the ranking bound is proved.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import z3

from models.dynamics import simulate
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .bmc import _read_configuration, _unroll
from .encoding import Geometry, LatticeGeometry, PlaneGeometry, initial_plan_constraint, require_no_holds
from .smtlib import Obligation
from .states import read_kstate
from .step import step_system
from .verdicts import PROVED, answer_of, from_answer, overall

__all__ = ["LiveObligation", "LivenessResult", "prove_live", "prove_landing"]


@dataclass(frozen=True)
class LiveObligation:
    name: str
    claim: str
    status: str  # PROVED / COUNTEREXAMPLE / UNKNOWN (proofs.verdicts)
    seconds: float
    counterexample: object | None = None


@dataclass(frozen=True)
class LivenessResult:
    geometry: str
    rules: RightOfWay
    obligations: tuple[LiveObligation, ...]
    bound: int | None = None  # tightest constant B proved (finite lattices)
    bound_witness: object | None = None  # a Run attaining it
    bound_queries: tuple[tuple[int, str, float], ...] = ()
    smt: tuple[Obligation, ...] = field(default=(), repr=False)

    @property
    def status(self) -> str:
        return overall(o.status for o in self.obligations)

    @property
    def seconds(self) -> float:
        return sum(o.seconds for o in self.obligations) + sum(s for _, _, s in self.bound_queries)


def _decide(assertions, timeout: float, bv: bool):
    solver = z3.SolverFor("QF_BV") if bv else z3.Solver()
    solver.set("timeout", max(1, int(timeout * 1000)))
    solver.add(*assertions)
    start = time.perf_counter()
    result = solver.check()
    return result, (solver.model() if result == z3.sat else None), time.perf_counter() - start


def prove_live(*, lattice: Lattice | None, rules: RightOfWay, timeout: float = 600.0, min_len: int = 4,
               fuel: int = 20, max_bound: int = 8) -> LivenessResult:
    require_no_holds(rules, "the liveness proof")
    geometry: Geometry = PlaneGeometry() if lattice is None else LatticeGeometry(lattice)
    bv = lattice is not None
    obligations, smt = [], []
    for name, n, claim in (
        ("rank", 2, "for every state of two airborne aircraft the sum of distances to destination strictly decreases in the next step"),
        ("single", 1, "a lone airborne aircraft gets one edge closer to its destination every step"),
    ):
        state, constraint, step = step_system(geometry, rules, n, prefix=name, pin_origin=lattice is None)
        terms_before = [geometry.dist(state.positions[k], state.dests[k]) for k in range(n)]
        terms_after = [geometry.dist(step.arrived[k], state.dests[k]) for k in range(n)]
        sb, sa = terms_before[0], terms_after[0]
        for k in range(1, n):
            sb, sa = sb + terms_before[k], sa + terms_after[k]
        negation = z3.Or(sa >= sb, step.any_invalid) if n == 2 else z3.Or(sa != sb - 1, step.any_invalid)
        assertions = (constraint, negation)
        result, model, seconds = _decide(assertions, timeout, bv)
        status = from_answer(result)
        smt.append(Obligation(f"live-{name}-{geometry.name}", claim + f"\non {geometry.name}, rules {rules.name!r}",
                              assertions, answer_of(status)))
        obligations.append(LiveObligation(name, claim, status, seconds, read_kstate(model, state) if model else None))
    result = LivenessResult(geometry.name, rules, tuple(obligations), smt=tuple(smt))
    if lattice is None or result.status != PROVED:
        return result
    return _tightest_bound(lattice, rules, result, timeout, min_len, fuel, max_bound)


def _tightest_bound(lattice, rules, result: LivenessResult, timeout, min_len, fuel, max_bound) -> LivenessResult:
    space = ConfigurationSpace(lattice, 2, min_len=min_len)
    diameter = max(lattice.distances)
    queries, witness = [], None
    geometry, states, steps, links = _unroll(lattice, rules, 2, diameter + max_bound + 1)
    s0 = states[0]
    solver = z3.SolverFor("QF_BV")
    solver.set("timeout", max(1, int(timeout * 1000)))
    solver.add(s0.well_formed(geometry), z3.And(list(s0.airborne)), *links)
    for k in range(2):
        solver.add(initial_plan_constraint(lattice, space.plans, s0.positions[k], s0.dests[k], s0.headings[k]))
    a, b = s0.positions
    solver.add(z3.Or(a.r < b.r, z3.And(a.r == b.r, a.q < b.q)))
    dist0 = [geometry.dist(s0.positions[k], s0.dests[k]) for k in range(2)]
    sort = geometry.sort
    for bound in range(0, max_bound + 1):
        # extra > bound: aircraft k still airborne at time dist_k + bound + 1 - 1, i.e. after dist_k + bound steps
        late = []
        for k in range(2):
            for t in range(1, diameter + bound + 1):
                late.append(z3.And(dist0[k] + z3.BitVecVal(bound, sort.size()) == z3.BitVecVal(t, sort.size()),
                                   states[t].airborne[k]))
        start = time.perf_counter()
        verdict = solver.check(z3.Or(late))
        queries.append((bound, str(verdict), time.perf_counter() - start))
        if verdict == z3.unsat:
            return LivenessResult(result.geometry, rules, result.obligations, bound, witness, tuple(queries), result.smt)
        if verdict == z3.unknown:
            break
        conf = _read_configuration(solver.model(), lattice, space, s0)
        scenario = Scenario.of(lattice, conf)
        run = simulate(scenario, ImplicitResolver(rules=rules).policy(scenario), fuel=fuel)
        extra = max(run.flown[k] - lattice.dist(p.origin, p.destination) for k, p in enumerate(conf.plans))
        if extra <= bound:
            raise RuntimeError(f"SMT says configuration {conf.index} has extra > {bound}, the simulator {extra} (a bug)")
        witness = run
    return LivenessResult(result.geometry, rules, result.obligations, None, witness, tuple(queries), result.smt)


def prove_landing(*, lattice: Lattice, rules: RightOfWay, n: int, timeout: float = 600.0, min_len: int = 4,
                  fuel: int = 20, progress=None) -> LivenessResult:
    """``n ≥ 2`` aircraft on a finite lattice: every run that keeps separation lands everyone
    by ``t = fuel`` — bounded model checking of every configuration to the fuel horizon
    (:func:`proofs.bmc.bmc_horizon` with the ``LANDING`` claim), complete because every
    run ends by then.

    A counterexample is the first configuration (canonical order) in a fuel emergency,
    re-flown by the simulator: a **lasso** when its state repeats (``livelock``, the
    run's ``cycle_start``), else a late landing.  Proved: the unrolling from every
    configuration (:func:`proofs.bmc.horizon_system`) is the certificate, in ``smt``.
    Runs that lose separation are prove-safety's claim, not this one.
    """
    from .bmc import LANDING, SolverUnknown, bmc_horizon, horizon_system
    from .verdicts import COUNTEREXAMPLE, UNKNOWN, UNSAT

    claim = (f"every run of {n} aircraft from every configuration that keeps separation lands everyone by "
             f"t = {fuel} (no fuel emergency, no lasso)")
    try:
        found = bmc_horizon(lattice=lattice, rules=rules, n=n, fuel=fuel, min_len=min_len, timeout=timeout,
                            claim=LANDING, progress=progress)
    except SolverUnknown as exc:
        return LivenessResult(lattice.spec, rules, (LiveObligation("landing", claim + f" ({exc})", UNKNOWN, 0.0),))
    if found.first is not None:
        ob = LiveObligation("landing", claim, COUNTEREXAMPLE, found.seconds)  # the run: bound_witness
        return LivenessResult(lattice.spec, rules, (ob,), bound_witness=found.first.run)
    _, assertions, _, _ = horizon_system(lattice=lattice, rules=rules, n=n, fuel=fuel, min_len=min_len, claim=LANDING)
    cert = Obligation(f"live-landing-n{n}-{lattice.spec}-to-t{fuel}", claim + f"\non {lattice.spec}, rules {rules.name!r}",
                      assertions, UNSAT)
    ob = LiveObligation("landing", claim + f" ({found.checked:,} configurations, BMC to t = {fuel})", PROVED,
                        found.seconds)
    return LivenessResult(lattice.spec, rules, (ob,), smt=(cert,))
