"""Whole-run safety of N aircraft by induction (``prove-safety``).

Two arguments, tried in order:

1. **The one-step theorem is inductive.**  If from *every* state of ``K`` airborne
   aircraft the next step keeps separation, for every ``K = 2..N``
   (:func:`proofs.step.prove_step`), then every run of ``N`` aircraft is safe for ever:
   a safe step leads again to a state of ``≤ N`` airborne aircraft at distinct vertices
   (landed ones vanish, and the priorities of the rest keep their order, a relabelling),
   and every configuration's initial state is such a state.  No fuel bound is used.
2. **Histories (backward k-induction).**  Otherwise the query is
   ``bad(s) ∧ H_j(s)`` for ``j = 1..max_depth``, where ``bad(s)`` is a state of ``N``
   aircraft (airborne flags: some may have landed) whose step loses separation and
   ``H_j`` (:func:`proofs.history.flagged_history`) says: ``s`` is a configuration's
   initial state or has a loss-free predecessor satisfying ``H_{j-1}``.  Every reachable
   state satisfies every ``H_j``, so ``unsat`` proves no reachable state is bad (the
   base case, runs shorter than ``j`` from a configuration, is inside ``H_j``).  A model
   whose chain reaches a configuration is a **real counterexample** (re-flown by the
   simulator); otherwise ``s`` is a **counterexample to induction** (CTI).  A CTI is
   classified by :func:`proofs.reach.classify_state` (exact backward search): reachable
   gives a real counterexample; unreachable makes ``s`` and every state of its backward
   closure proved unreachable, so they are blocked and the query repeated.

Before the induction, real counterexamples are looked for directly by bounded model
checking from every configuration at once (:func:`proofs.bmc.bmc_symbolic`, depth
``search_depth``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import z3

from models.dynamics import LOSS_OF_SEPARATION, Run, simulate
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .concrete import model_coord, model_int
from .encoding import Geometry, LatticeGeometry, SymState, const_pos, fresh_pos, fresh_state, num, same, transition
from .bmc import bmc_symbolic
from .history import flagged_history
from .reach import REACHABLE, UNREACHABLE, Reachability, classify_state
from .smtlib import Obligation
from .states import KState
from .step import COUNTEREXAMPLE as STEP_CEX
from .step import PROVED as STEP_PROVED
from .step import StepResult, prove_step

__all__ = ["PROVED", "REFUTED", "UNKNOWN", "FlaggedState", "SafetyResult", "prove_safety"]

PROVED = "proved"
REFUTED = "refuted"
UNKNOWN = "unknown"


@dataclass(frozen=True)
class FlaggedState:
    """A state of N aircraft, some possibly landed (``landed[k]``: position ignored)."""

    state: KState
    landed: tuple[bool, ...]

    def describe(self) -> list[str]:
        out = []
        for k, line in enumerate(self.state.describe()):
            out.append(f"aircraft {k} (priority {k}): landed, destination {list(self.state.dests[k])}" if self.landed[k] else line)
        return out

    def to_json(self) -> dict:
        doc = self.state.to_json()
        for k, a in enumerate(doc["aircraft"]):
            a["landed"] = self.landed[k]
            if self.landed[k]:
                a["position"] = a["heading"] = None
        return doc


@dataclass(frozen=True)
class Query:
    name: str
    status: str  # sat / unsat / unknown
    seconds: float


@dataclass(frozen=True)
class SafetyResult:
    geometry: str
    n: int
    rules: RightOfWay
    status: str
    method: str
    queries: tuple[Query, ...]
    steps: tuple[StepResult, ...] = ()
    run: Run | None = None  # a real counterexample, from a configuration
    cti: FlaggedState | None = None
    cti_reachability: Reachability | None = None
    blocked: int = 0
    obligations: tuple[Obligation, ...] = field(default=(), repr=False)
    reason: str | None = None

    @property
    def seconds(self) -> float:
        return sum(q.seconds for q in self.queries)


def _read(model: z3.ModelRef, s: SymState) -> FlaggedState:
    air = tuple(z3.is_true(model.eval(a, model_completion=True)) for a in s.airborne)
    ks = KState(
        positions=tuple(model_coord(model, p) for p in s.positions),
        headings=tuple(model_int(model, h) % 6 for h in s.headings),
        dests=tuple(model_coord(model, d) for d in s.dests),
    )
    return FlaggedState(ks, tuple(not a for a in air))


def _is_state(sym: SymState, lattice: Lattice, st, dests) -> z3.BoolRef:
    """``sym`` equals the concrete :class:`models.state.State` ``st`` with destinations ``dests`` (ids)."""
    sort = sym.positions[0].q.sort()
    parts = []
    for k in range(sym.n):
        parts.append(same(sym.dests[k], const_pos(lattice.coords[dests[k]], sort)))
        if st.positions[k] is None:
            parts.append(z3.Not(sym.airborne[k]))
        else:
            parts += [sym.airborne[k], same(sym.positions[k], const_pos(lattice.coords[st.positions[k]], sort)),
                      sym.headings[k] == num(sort, st.headings[k])]
    return z3.And(parts)


def _configuration_run(lattice, rules, model, start: SymState, min_len, fuel) -> Run:
    plans = tuple(FlightPlan(lattice.vertex(*model_coord(model, start.positions[k])),
                             lattice.vertex(*model_coord(model, start.dests[k]))) for k in range(start.n))
    conf = Configuration(plans, ConfigurationSpace(lattice, len(plans), min_len=min_len).rank(plans))
    scenario = Scenario.of(lattice, conf)
    return simulate(scenario, ImplicitResolver(rules=rules).policy(scenario), fuel=fuel)


def prove_safety(
    *,
    lattice: Lattice | None,
    rules: RightOfWay,
    n: int,
    timeout: float = 600.0,
    search_depth: int = 4,
    max_depth: int = 2,
    max_ctis: int = 20,
    min_len: int = 4,
    fuel: int = 20,
    horizon: int = 6,
) -> SafetyResult:
    """Prove, refute, or fail to decide whole-run safety of ``n`` aircraft.

    ``lattice=None`` is the plane (argument 1 only; a CTI there is classified within
    ``horizon`` steps back).  ``timeout`` is per query, seconds.
    """
    steps: list[StepResult] = []
    queries: list[Query] = []
    obligations: list[Obligation] = []
    geometry_name = "unbounded plane" if lattice is None else lattice.spec
    first_cti: KState | None = None
    for k in range(2, n + 1):
        r = prove_step(lattice=lattice, rules=rules, n=k, timeout=timeout)
        steps.append(r)
        queries.append(Query(f"step K={k}", {STEP_PROVED: "unsat", STEP_CEX: "sat"}.get(r.status, "unknown"), r.seconds))
        if r.obligation is not None:
            obligations.append(r.obligation)
        if r.status != STEP_PROVED:
            first_cti = r.counterexamples[0].state if r.counterexamples else None
            break
    else:
        return SafetyResult(geometry_name, n, rules, PROVED,
                            f"the one-step theorem holds for K = 2..{n} airborne aircraft, hence is inductive",
                            tuple(queries), tuple(steps), obligations=tuple(obligations))
    if lattice is None:
        reach = classify_state(lattice=None, rules=rules, state=first_cti, min_len=min_len, fuel=fuel, horizon=horizon) if first_cti else None
        cti = FlaggedState(first_cti, (False,) * first_cti.n) if first_cti else None
        status = UNKNOWN
        run = reach.run if reach is not None and reach.verdict == REACHABLE else None
        if run is not None and run.los is not None and run.los.t <= fuel:
            status = REFUTED
        return SafetyResult(geometry_name, n, rules, status, "one-step theorem (the plane has no history facts)",
                            tuple(queries), tuple(steps), run=run, cti=cti, cti_reachability=reach,
                            obligations=tuple(obligations), reason="the one-step claim fails; history facts need a finite lattice")
    return _by_history(lattice, rules, n, timeout, search_depth, max_depth, max_ctis, min_len, fuel,
                       queries, steps, obligations)


def _bad_system(geometry: Geometry, rules: RightOfWay, n: int):
    dests = tuple(fresh_pos(geometry.sort, f"dest{k}") for k in range(n))
    s = fresh_state("bad", dests)
    step = transition(geometry, rules, s)
    return s, z3.And(s.well_formed(geometry), z3.Or(step.any_loss, step.any_invalid))


def _by_history(lattice, rules, n, timeout, search_depth, max_depth, max_ctis, min_len, fuel, queries, steps, obligations):
    geometry = LatticeGeometry(lattice)
    s, bad = _bad_system(geometry, rules, n)
    solver = z3.SolverFor("QF_BV")
    solver.set("timeout", max(1, int(timeout * 1000)))
    solver.add(bad)

    def check(name, *assumptions):
        start = time.perf_counter()
        result = solver.check(*assumptions)
        queries.append(Query(name, str(result), time.perf_counter() - start))
        return result

    # 1. real counterexamples: bounded model checking forward from every configuration.
    if search_depth > 0:
        start = time.perf_counter()
        found = bmc_symbolic(lattice=lattice, rules=rules, n=n, depth=search_depth, min_len=min_len, fuel=fuel,
                             max_findings=1, timeout=timeout)
        status = "sat" if found.findings else ("unknown" if found.unknown else "unsat")
        queries.append(Query(f"BMC from every configuration, depth {search_depth}", status, time.perf_counter() - start))
        losses = [f for f in found.findings if f.kind == LOSS_OF_SEPARATION]
        if losses:
            return SafetyResult(lattice.spec, n, rules, REFUTED,
                                f"bounded model checking from every configuration (depth {search_depth})",
                                tuple(queries), tuple(steps), run=losses[0].run, obligations=tuple(obligations))
    # 2. induction with histories, blocking proved-unreachable CTIs.
    blocked = 0
    cti = reach = None
    for j in range(1, max_depth + 1):
        term = flagged_history(geometry, lattice, rules, s, j, min_len=min_len, prefix=f"h{j}_").term
        ob = Obligation(f"safety-n{n}-{lattice.spec}-induction-depth-{j}",
                        f"no state of {n} aircraft whose step loses separation has a {j}-step loss-free past or a shorter one from a configuration",
                        (bad, term))
        tries = 0
        while True:
            result = check(f"induction, history depth {j}", term)
            if result == z3.unsat:
                obligations.append(ob.with_expected("unsat"))
                return SafetyResult(lattice.spec, n, rules, PROVED,
                                    f"induction: bad states have no {j}-step history ({blocked} states blocked as proved unreachable)",
                                    tuple(queries), tuple(steps), blocked=blocked, obligations=tuple(obligations))
            if result == z3.unknown:
                obligations.append(ob)
                return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"induction, history depth {j}", tuple(queries),
                                    tuple(steps), cti=cti, cti_reachability=reach, blocked=blocked,
                                    obligations=tuple(obligations), reason=solver.reason_unknown())
            cti = _read(solver.model(), s)
            reach = classify_state(lattice=lattice, rules=rules, state=cti.state, min_len=min_len, fuel=fuel, landed=cti.landed)
            if reach.verdict == REACHABLE:
                obligations.append(ob.with_expected("sat"))
                return SafetyResult(lattice.spec, n, rules, REFUTED, "a counterexample to induction turned out reachable",
                                    tuple(queries), tuple(steps), run=reach.run, cti=cti, cti_reachability=reach,
                                    blocked=blocked, obligations=tuple(obligations))
            tries += 1
            if reach.verdict != UNREACHABLE or tries > max_ctis:
                break
            solver.add(z3.Not(_is_state(s, lattice, _state(lattice, cti), _dest_ids(lattice, cti))))
            blocked += 1
        obligations.append(ob.with_expected("sat"))
    return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"induction up to history depth {max_depth}",
                        tuple(queries), tuple(steps), cti=cti, cti_reachability=reach, blocked=blocked,
                        obligations=tuple(obligations),
                        reason=f"counterexamples to induction remain after blocking {blocked} proved-unreachable states")


def _state(lattice, f: FlaggedState):
    from models.state import State

    return State(tuple(None if f.landed[k] else lattice.vertex(*f.state.positions[k]) for k in range(f.state.n)),
                 tuple(None if f.landed[k] else f.state.headings[k] for k in range(f.state.n)))


def _dest_ids(lattice, f: FlaggedState):
    return tuple(lattice.vertex(*d) for d in f.state.dests)
