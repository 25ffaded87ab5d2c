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

Before the induction (finite lattices, when the one-step claim fails), real
counterexamples are looked for directly: first by flying configurations in canonical
order with the executable resolver and confirming the first loss with per-configuration
bounded model checking (:func:`search_by_flight`; ``hex:2``, N = 4: configuration 7961 in
about a second), then, unless every configuration was flown without a loss, by bounded
model checking from every configuration at once (:func:`proofs.bmc.bmc_symbolic`, depth
``search_depth``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

import z3

from models.dynamics import LOSS_OF_SEPARATION, Run, simulate
from models.errors import InvalidMoveError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import ConfigurationSpace
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .bmc import ConformanceError, bmc_configurations, bmc_symbolic
from .concrete import model_coord, model_int
from .encoding import Geometry, LatticeGeometry, SymState, const_pos, fresh_pos, fresh_state, num, same, transition
from .history import flagged_history
from .reach import Reachability, classify_state
from .smtlib import Obligation
from .states import KState
from .step import StepResult, prove_step
from .verdicts import PROVED, REACHABLE, REFUTED, SAT, SMT_UNKNOWN, UNKNOWN, UNREACHABLE, UNSAT, answer_of

__all__ = ["PROVED", "REFUTED", "UNKNOWN", "METHODS", "FlaggedState", "FlightSearch", "SafetyResult", "prove_safety",
           "prove_kind", "search_by_flight"]

#: The methods of :func:`prove_safety`; ``auto`` tries the other three in this order.
METHODS = ("auto", "kind", "pdr", "bmc")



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
    #: Which method decided (``kind``, ``pdr``, ``bmc``); with ``auto``, ``explanation``
    #: says why each was tried and what it found.
    engine: str = "kind"
    explanation: tuple[str, ...] = ()
    #: A proof's certificate: obligations whose every ``unsat`` proves the claim (PDR: the
    #: invariant's initiation, consecution, safety; BMC: the unrolling; k-induction: the
    #: one-step obligations, or the induction query when it blocked no state).
    certificate: tuple[Obligation, ...] = field(default=(), repr=False)
    invariant: object | None = field(default=None, repr=False)  # PDR: a z3 term over the state
    invariant_size: tuple[int, int] | None = None  # PDR: (lemmas, distinct sub-terms)
    delays: int = 0  # SPEC §10: the claim is under every schedule of at most this many delays
    schedule: tuple[tuple[int, int], ...] | None = None  # the canonical witness of a refutation under delays
    flight: "FlightSearch | None" = field(default=None, repr=False)  # the flight search, if one ran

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


@dataclass(frozen=True)
class FlightSearch:
    """The refutation search by flight: how many configurations were flown, the first loss."""

    flown: int
    total: int
    seconds: float
    run: Run | None  # the first loss in canonical order, confirmed by Z3
    smt_seconds: float = 0.0  # the per-configuration BMC that confirmed it

    @property
    def complete(self) -> bool:
        return self.run is None and self.flown == self.total


def search_by_flight(
    *, lattice: Lattice, rules: RightOfWay, n: int, limit: int, min_len: int = 4, fuel: int = 20,
    timeout: float = 600.0, progress: Callable[[Iterable[int], int], Iterable[int]] | None = None,
) -> FlightSearch:
    """Fly configurations in canonical order with the executable resolver, stop at the
    first loss of separation, and confirm it with Z3.

    The confirmation is bounded model checking of that one configuration
    (:func:`proofs.bmc.bmc_configurations`, depth = the loss time): the SMT encoding must
    find the same loss at the same step, else :class:`proofs.bmc.ConformanceError` — so
    the counterexample is a run of the executable rules *and* of the encoding.  Flying
    is about 0.1 ms per configuration on ``hex:2`` (N = 4: configuration 7961 in under a
    second), where per-configuration BMC costs 35-45 ms and symbolic BMC of all 122,415
    configurations at depth 4 did not answer in 17 minutes.  ``limit`` bounds the number
    flown (``0``: none); ``progress(indices, total)`` may wrap the index loop (a progress
    bar: the CLI passes one).  Complexity: ``O(limit · fuel · N²)``.
    """
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    resolver = ImplicitResolver(rules=rules)
    start = time.perf_counter()
    flown = 0
    count = min(limit, len(space))
    indices: Iterable[int] = range(count) if progress is None else progress(range(count), count)
    for index in indices:
        conf = space.unrank(index)
        scenario = Scenario.of(lattice, conf)
        flown += 1
        try:
            run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
        except (InvalidMoveError, StopIteration):  # a broken fallback: not a loss, keep going
            continue
        if run.los is None:
            continue
        seconds = time.perf_counter() - start
        smt_start = time.perf_counter()
        confirmed = [f for _, f, _ in bmc_configurations(lattice=lattice, rules=rules, configurations=[conf],
                                                          depth=run.los.t, fuel=fuel, timeout=timeout)]
        finding = confirmed[0]
        if finding is None or finding.kind != LOSS_OF_SEPARATION or finding.t != run.los.t:
            raise ConformanceError(f"configuration {index}: the simulator loses separation at t = {run.los.t}, "
                                   f"the SMT encoding finds {finding}")
        return FlightSearch(flown, len(space), seconds, finding.run, time.perf_counter() - smt_start)
    return FlightSearch(flown, len(space), time.perf_counter() - start, None)


def prove_kind(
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
    search_configurations: int = 1_000_000,
    progress: Callable[[Iterable[int], int], Iterable[int]] | None = None,
) -> SafetyResult:
    """Prove, refute, or fail to decide whole-run safety of ``n`` aircraft by k-induction
    (the one-step theorem, then histories; module docstring).

    ``lattice=None`` is the plane (argument 1 only; a CTI there is classified within
    ``horizon`` steps back).  ``timeout`` is per query, seconds.  On a finite lattice
    whose one-step claim fails, the first ``search_configurations`` configurations in
    canonical order are flown first (:func:`search_by_flight`).
    """
    steps: list[StepResult] = []
    queries: list[Query] = []
    obligations: list[Obligation] = []
    geometry_name = "unbounded plane" if lattice is None else lattice.spec
    first_cti: KState | None = None
    for k in range(2, n + 1):
        r = prove_step(lattice=lattice, rules=rules, n=k, timeout=timeout)
        steps.append(r)
        queries.append(Query(f"step K={k}", (answer_of(r.status) or SMT_UNKNOWN), r.seconds))
        if r.obligation is not None:
            obligations.append(r.obligation)
        if r.status != PROVED:
            first_cti = r.counterexamples[0].state if r.counterexamples else None
            break
    else:
        return SafetyResult(geometry_name, n, rules, PROVED,
                            f"the one-step theorem holds for K = 2..{n} airborne aircraft, hence is inductive",
                            tuple(queries), tuple(steps), obligations=tuple(obligations),
                            certificate=tuple(obligations))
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
                       queries, steps, obligations, search_configurations, progress)


def _bad_system(geometry: Geometry, rules: RightOfWay, n: int):
    dests = tuple(fresh_pos(geometry.sort, f"dest{k}") for k in range(n))
    s = fresh_state("bad", dests)
    step = transition(geometry, rules, s)
    return s, z3.And(s.well_formed(geometry), z3.Or(step.any_loss, step.any_invalid))


def _by_history(lattice, rules, n, timeout, search_depth, max_depth, max_ctis, min_len, fuel, queries, steps, obligations,
                search_configurations, progress=None):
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

    # 1. real counterexamples: fly configurations in canonical order (first loss, confirmed
    # by Z3), then bounded model checking forward from every configuration at once.
    flight = None
    if search_configurations > 0:
        flight = search_by_flight(lattice=lattice, rules=rules, n=n, limit=search_configurations,
                                  min_len=min_len, fuel=fuel, timeout=timeout, progress=progress)
        queries.append(_flight_query(flight))
        if flight.run is not None:
            conf = flight.run.scenario.configuration
            return SafetyResult(lattice.spec, n, rules, REFUTED,
                                f"configuration {conf.index} (first in canonical order) loses separation; "
                                "flown by the simulator and confirmed by bounded model checking",
                                tuple(queries), tuple(steps), run=flight.run, obligations=tuple(obligations), flight=flight)
    # Every configuration flown to the end without a loss: symbolic BMC cannot add a finding.
    if search_depth > 0 and not (flight is not None and flight.complete and search_depth <= fuel):
        start = time.perf_counter()
        found = bmc_symbolic(lattice=lattice, rules=rules, n=n, depth=search_depth, min_len=min_len, fuel=fuel,
                             max_findings=1, timeout=timeout)
        status = SAT if found.findings else (SMT_UNKNOWN if found.unknown else UNSAT)
        queries.append(Query(f"BMC from every configuration, depth {search_depth}", status, time.perf_counter() - start))
        losses = [f for f in found.findings if f.kind == LOSS_OF_SEPARATION]
        if losses:
            return SafetyResult(lattice.spec, n, rules, REFUTED,
                                f"bounded model checking from every configuration (depth {search_depth})",
                                tuple(queries), tuple(steps), run=losses[0].run, obligations=tuple(obligations), flight=flight)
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
                obligations.append(ob.with_expected(UNSAT))
                # With blocked states the query had more assertions than the obligation: no certificate.
                return SafetyResult(lattice.spec, n, rules, PROVED,
                                    f"induction: bad states have no {j}-step history ({blocked} states blocked as proved unreachable)",
                                    tuple(queries), tuple(steps), blocked=blocked, obligations=tuple(obligations), flight=flight,
                                    certificate=() if blocked else (obligations[-1],))
            if result == z3.unknown:
                obligations.append(ob)
                return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"induction, history depth {j}", tuple(queries),
                                    tuple(steps), cti=cti, cti_reachability=reach, blocked=blocked,
                                    obligations=tuple(obligations), reason=solver.reason_unknown(), flight=flight)
            cti = _read(solver.model(), s)
            reach = classify_state(lattice=lattice, rules=rules, state=cti.state, min_len=min_len, fuel=fuel, landed=cti.landed)
            if reach.verdict == REACHABLE:
                obligations.append(ob.with_expected(SAT))
                return SafetyResult(lattice.spec, n, rules, REFUTED, "a counterexample to induction turned out reachable",
                                    tuple(queries), tuple(steps), run=reach.run, cti=cti, cti_reachability=reach,
                                    blocked=blocked, obligations=tuple(obligations), flight=flight)
            tries += 1
            if reach.verdict != UNREACHABLE or tries > max_ctis:
                break
            solver.add(z3.Not(_is_state(s, lattice, _state(lattice, cti), _dest_ids(lattice, cti))))
            blocked += 1
        obligations.append(ob.with_expected(SAT))
    return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"induction up to history depth {max_depth}",
                        tuple(queries), tuple(steps), cti=cti, cti_reachability=reach, blocked=blocked,
                        obligations=tuple(obligations), flight=flight,
                        reason=f"counterexamples to induction remain after blocking {blocked} proved-unreachable states")


def _state(lattice, f: FlaggedState):
    from models.state import State

    return State(tuple(None if f.landed[k] else lattice.vertex(*f.state.positions[k]) for k in range(f.state.n)),
                 tuple(None if f.landed[k] else f.state.headings[k] for k in range(f.state.n)))


def _dest_ids(lattice, f: FlaggedState):
    return tuple(lattice.vertex(*d) for d in f.state.dests)


# -- the methods: k-induction, PDR, BMC to the fuel horizon, and auto ---------------------------


def _flight_query(flight: FlightSearch) -> Query:
    return Query(f"flight of {flight.flown:,} of {flight.total:,} configurations in canonical order"
                 + (", first loss confirmed by per-configuration BMC" if flight.run else ""),
                 SAT if flight.run else UNSAT, flight.seconds + flight.smt_seconds)


def _refuted_by_flight(lattice: Lattice, rules: RightOfWay, n: int, flight: FlightSearch, queries, engine: str,
                       explanation=()) -> SafetyResult:
    conf = flight.run.scenario.configuration
    return SafetyResult(lattice.spec, n, rules, REFUTED,
                        f"configuration {conf.index} (first in canonical order) loses separation; "
                        "flown by the simulator and confirmed by bounded model checking",
                        tuple(queries), run=flight.run, engine=engine, explanation=tuple(explanation))


def prove_by_pdr(*, lattice: Lattice, rules: RightOfWay, n: int, timeout: float = 600.0, min_len: int = 4,
                 fuel: int = 20, flight: FlightSearch | None = None,
                 progress: Callable[[Iterable[int], int], Iterable[int]] | None = None) -> SafetyResult:
    """Decide whole-run safety with IC3/PDR (:func:`proofs.pdr.prove_pdr`).

    Proved: the invariant and its three obligations are the certificate.  Spacer's
    "unsafe" names no configuration, so every configuration is flown in canonical order
    (``flight``, if already done, is reused): the first loss, confirmed by BMC, is the
    refutation; if none loses separation within ``fuel``, the loss Spacer found is later
    than the fuel horizon and the verdict within fuel is unknown here (BMC decides it).
    """
    from .pdr import prove_pdr

    queries: list[Query] = []
    r = prove_pdr(lattice=lattice, rules=rules, n=n, min_len=min_len, timeout=timeout)
    queries.append(Query("PDR (Spacer): a loss reachable from a configuration, no fuel bound",
                         {PROVED: UNSAT, REFUTED: SAT}.get(r.status, SMT_UNKNOWN), r.seconds))
    if r.status == PROVED:
        queries.append(Query("the invariant's initiation, consecution and safety re-decided by z3", UNSAT,
                             r.check_seconds))
        return SafetyResult(lattice.spec, n, rules, PROVED,
                            f"PDR: an inductive invariant of {r.lemmas} lemmas ({r.nodes} sub-terms) excludes every "
                            "state whose step loses separation",
                            tuple(queries), engine="pdr", certificate=r.obligations, invariant=r.invariant,
                            invariant_size=(r.lemmas, r.nodes))
    if r.status == UNKNOWN:
        return SafetyResult(lattice.spec, n, rules, UNKNOWN, "PDR (Spacer)", tuple(queries), engine="pdr",
                            reason=f"Spacer: {r.reason}")
    if flight is None or not (flight.run is not None or flight.complete):
        flight = search_by_flight(lattice=lattice, rules=rules, n=n, limit=10**12, min_len=min_len, fuel=fuel,
                                  timeout=timeout, progress=progress)
        queries.append(_flight_query(flight))
    if flight.run is not None:
        return _refuted_by_flight(lattice, rules, n, flight, queries, "pdr")
    return SafetyResult(lattice.spec, n, rules, UNKNOWN, "PDR (Spacer)", tuple(queries), engine="pdr",
                        reason=f"Spacer finds a reachable loss, but no configuration loses separation within "
                               f"fuel {fuel} (it comes later); --method bmc decides the claim within fuel")


def prove_by_bmc(*, lattice: Lattice, rules: RightOfWay, n: int, timeout: float = 600.0, min_len: int = 4,
                 fuel: int = 20, flight: FlightSearch | None = None, search_configurations: int = 1_000_000,
                 progress: Callable[[Iterable[int], int], Iterable[int]] | None = None) -> SafetyResult:
    """Decide safety within ``fuel`` by bounded model checking to ``t = fuel``: complete,
    since every run ends by then (SPEC §3).

    First the flight search (the first loss in canonical order, confirmed by BMC of that
    configuration: the refutation BMC of every configuration would also reach first); if
    no configuration loses separation, :func:`proofs.bmc.bmc_horizon` decides every one.
    The certificate is the unrolling from every configuration (:func:`proofs.bmc.horizon_system`).
    """
    from .bmc import SolverUnknown, bmc_horizon, horizon_system

    queries: list[Query] = []
    if flight is None and search_configurations > 0:
        flight = search_by_flight(lattice=lattice, rules=rules, n=n, limit=search_configurations, min_len=min_len,
                                  fuel=fuel, timeout=timeout, progress=progress)
        queries.append(_flight_query(flight))
    if flight is not None and flight.run is not None:
        return _refuted_by_flight(lattice, rules, n, flight, queries, "bmc")
    try:
        found = bmc_horizon(lattice=lattice, rules=rules, n=n, fuel=fuel, min_len=min_len, timeout=timeout,
                            progress=progress)
    except SolverUnknown as exc:
        return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"BMC to the fuel horizon {fuel}", tuple(queries),
                            engine="bmc", reason=str(exc))
    queries.append(Query(f"BMC to t = {fuel} of {found.checked:,} of {found.total:,} configurations, one query each",
                         SAT if found.first else UNSAT, found.seconds))
    if found.first is not None:
        if found.first.run is None:
            return SafetyResult(lattice.spec, n, rules, UNKNOWN, f"BMC to the fuel horizon {fuel}", tuple(queries),
                                engine="bmc", reason=f"configuration {found.first.configuration.index} makes an "
                                                     "invalid move (a broken fallback list), not a loss")
        return SafetyResult(lattice.spec, n, rules, REFUTED,
                            f"BMC to t = {fuel}: configuration {found.first.configuration.index} (first in canonical "
                            "order) loses separation; re-flown by the simulator", tuple(queries), run=found.first.run,
                            engine="bmc")
    _, assertions, _, _ = horizon_system(lattice=lattice, rules=rules, n=n, fuel=fuel, min_len=min_len)
    cert = Obligation(f"bmc-n{n}-{lattice.spec}-to-t{fuel}",
                      f"no run of {n} aircraft from any configuration loses separation or leaves the lattice in its "
                      f"first {fuel} steps (every run ends by t = {fuel})\non {lattice.spec}, rules {rules.name!r}",
                      assertions, UNSAT)
    return SafetyResult(lattice.spec, n, rules, PROVED,
                        f"BMC to the fuel horizon: no configuration of {found.total:,} loses separation within "
                        f"{fuel} steps, and every run ends by then", tuple(queries), engine="bmc", certificate=(cert,))


def _merge(last: SafetyResult, earlier: list[SafetyResult], explanation: list[str]) -> SafetyResult:
    from dataclasses import replace

    queries = tuple(q for r in earlier for q in r.queries) + last.queries
    steps = tuple(s for r in earlier for s in r.steps) + last.steps
    obligations = tuple(o for r in earlier for o in r.obligations) + last.obligations
    return replace(last, queries=queries, steps=steps, obligations=obligations, explanation=tuple(explanation))


def _said(r: SafetyResult) -> str:
    return f"{r.status}: {r.method}" + (f" ({r.reason})" if r.reason and r.status == UNKNOWN else "")


def prove_safety(*, lattice: Lattice | None, rules: RightOfWay, n: int, method: str = "auto", timeout: float = 600.0,
                 search_depth: int = 4, max_depth: int = 2, max_ctis: int = 20, min_len: int = 4, fuel: int = 20,
                 horizon: int = 6, search_configurations: int = 1_000_000, pdr_timeout: float = 60.0,
                 progress: Callable[[Iterable[int], int], Iterable[int]] | None = None) -> SafetyResult:
    """Prove, refute or (only when a solver gives up) fail to decide whole-run safety of ``n`` aircraft.

    ``method``: ``kind`` (:func:`prove_kind`), ``pdr`` (:func:`prove_by_pdr`), ``bmc``
    (:func:`prove_by_bmc`), or ``auto``: k-induction, then (still unknown, finite lattice)
    PDR, then BMC to the fuel horizon — complete on a finite lattice, so ``auto`` answers
    unknown only when a solver times out.  The result's ``explanation`` lists each step
    tried and what it found.  In ``auto``, PDR has ``pdr_timeout`` seconds (Spacer on this
    encoding proves N = 2 in seconds but did not decide N = 3 even on para:3x3 in 5 minutes,
    docs/proofs.md), then BMC decides.  PDR and BMC need a finite lattice (``ValueError`` on the plane).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (one of {', '.join(METHODS)})")
    if lattice is None and method in ("pdr", "bmc"):
        raise ValueError(f"method {method} needs a finite lattice (its initial states are a lattice's configurations)")
    kind_args = dict(lattice=lattice, rules=rules, n=n, timeout=timeout, search_depth=search_depth,
                     max_depth=max_depth, max_ctis=max_ctis, min_len=min_len, fuel=fuel, horizon=horizon,
                     search_configurations=search_configurations, progress=progress)
    if method == "kind":
        return prove_kind(**kind_args)
    common = dict(lattice=lattice, rules=rules, n=n, timeout=timeout, min_len=min_len, fuel=fuel, progress=progress)
    if method == "pdr":
        return prove_by_pdr(**common)
    if method == "bmc":
        return prove_by_bmc(**common, search_configurations=search_configurations)
    explanation = ["auto: k-induction first (cheap when the one-step theorem holds), then PDR (an invariant, no "
                   "fuel bound), then BMC to the fuel horizon (complete within fuel)"]
    first = prove_kind(**kind_args)
    explanation.append(f"k-induction: {_said(first)}")
    if first.status != UNKNOWN or lattice is None:
        if lattice is None and first.status == UNKNOWN:
            explanation.append("PDR and BMC need a finite lattice: the plane stays unknown")
        return _merge(first, [], explanation)
    # The k-induction path flew configurations in canonical order; a complete flight without a
    # loss is reused (PDR's refutation and BMC need not fly them again).
    flight = first.flight if first.flight is not None and first.flight.complete else None
    second = prove_by_pdr(**{**common, "timeout": min(timeout, pdr_timeout)}, flight=flight)
    explanation.append(f"PDR: {_said(second)}")
    if second.status != UNKNOWN:
        return _merge(second, [first], explanation)
    third = prove_by_bmc(**common, flight=flight, search_configurations=search_configurations)
    explanation.append(f"BMC to t = {fuel}: {_said(third)}")
    return _merge(third, [first, second], explanation)



def prove_delays(*, lattice: Lattice, rules: RightOfWay, n: int, budget: int, timeout: float = 600.0,
                 min_len: int = 4, fuel: int = 20,
                 progress: Callable[[Iterable[int], int], Iterable[int]] | None = None) -> SafetyResult:
    """Safety under every schedule of at most ``budget`` delays (SPEC §10), by BMC to ``t = fuel``.

    :class:`proofs.bmc.DisturbedBmc` (delay Booleans, a cardinality bound) asks, per
    configuration in canonical order, for a schedule ending in a loss of separation.
    Proved: none for any configuration ("robust to ``budget`` delays" as far as safety goes;
    fuel emergencies are not losses).  Refuted: the first such configuration with its
    canonical witness (fewest delays, then the lexicographically smallest), the one
    ``check-safety --delays K`` reports for it; the run is re-flown by
    :func:`models.disturbance.fly`.  Complexity: one query per configuration, plus the
    canonical search (at most ``budget · fuel · n`` queries) of the first witness.
    """
    from models.disturbance import fly

    from .bmc import DisturbedBmc, SolverUnknown

    space = ConfigurationSpace(lattice, n, min_len=min_len)
    start = time.perf_counter()
    bmc = DisturbedBmc(lattice=lattice, rules=rules, n=n, fuel=fuel, budget=budget, timeout=timeout)
    indices: Iterable[int] = range(len(space)) if progress is None else progress(range(len(space)), len(space))
    checked = 0
    what = f"BMC to t = {fuel} under every schedule of at most {budget} delay(s)"
    for index in indices:
        conf = space.unrank(index)
        try:
            schedule = bmc.witness(conf, LOSS_OF_SEPARATION, canonical=True)
        except SolverUnknown as exc:
            return SafetyResult(lattice.spec, n, rules, UNKNOWN, what, (Query(what, SMT_UNKNOWN, time.perf_counter() - start),),
                                engine="bmc", delays=budget, reason=f"configuration {index}: {exc}")
        checked += 1
        if schedule is not None:
            scenario = Scenario.of(lattice, conf)
            run = fly(scenario, ImplicitResolver(rules=rules).policy(scenario), fuel=fuel, schedule=schedule)
            query = Query(f"{what}, {checked:,} of {len(space):,} configurations", SAT, time.perf_counter() - start)
            return SafetyResult(lattice.spec, n, rules, REFUTED,
                                f"configuration {index} (first in canonical order) loses separation under the "
                                f"canonical schedule {[list(d) for d in schedule]} (SPEC §10)", (query,), run=run,
                                engine="bmc", delays=budget, schedule=schedule)
    query = Query(f"{what}, {checked:,} of {len(space):,} configurations", UNSAT, time.perf_counter() - start)
    return SafetyResult(lattice.spec, n, rules, PROVED,
                        f"no schedule of at most {budget} delay(s) makes any of {len(space):,} configurations lose "
                        f"separation within {fuel} steps", (query,), engine="bmc", delays=budget)
