"""Bounded model checking of N aircraft under the implicit rules (SMT, Z3).

The run of a configuration is unrolled symbolically for ``K`` steps: the initial state
is a configuration in canonical order with canonical priorities, and each step is
:func:`proofs.encoding.transition` (coordinates as bit-vectors, bit-blasted by Z3's
QF_BV solver).  An *event* is the first of

* ``loss_of_separation`` in step ``k-1 → k``;
* ``livelock``: state ``k`` equals state ``j < k`` with someone airborne (a lasso);
* ``invalid_move``: a final move off the lattice (a broken fallback list).

Two search strategies over the same unrolling:

``configurations`` (:func:`bmc_configurations`)
    one incremental solver, one query per configuration under assumptions (selector
    literals fix its plans): "is there an event within ``K`` steps?".  About 20-40 ms
    per configuration on ``hex:2`` at ``K = 20``; streams a result per configuration.
``symbolic`` (:func:`bmc_symbolic`)
    every configuration of the space at once, one query per depth, blocking each found
    configuration and asking again.  Exact for all configurations in one proof, but the
    solver time grows steeply with depth (``hex:2``, N = 3: 0.4 s at depth 1, 5 s at 2,
    18 s at 3, 55 s at 4), so it is for shallow depths.

``unsat`` proves that no configuration searched has an event within ``K`` steps; it says
nothing beyond ``K`` (docs/proofs.md).  Every finding is re-flown with the executable
resolver, which must report the same event at the same time (else
:class:`ConformanceError`: a bug, never bad input); that run is the trace.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence

import z3

from models.disturbance import Delays, NonCompliance, RobustResult, Schedule, Witnesses, fly
from models.dynamics import FUEL_EMERGENCY, LIVELOCK, LOSS_OF_SEPARATION, SAFE, Run, simulate
from models.errors import InvalidMoveError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .concrete import model_coord
from .encoding import LatticeGeometry, SymState, fresh_pos, fresh_state, initial_plan_constraint, transition

__all__ = [
    "INVALID_MOVE", "Finding", "BmcResult", "ConformanceError", "SolverUnknown", "bmc_symbolic", "bmc_configurations",
    "DisturbedBmc", "RobustAnswer", "HorizonResult", "horizon_system", "bmc_horizon",
    "SEPARATION", "LANDING",
]

INVALID_MOVE = "invalid_move"


class ConformanceError(RuntimeError):
    """The SMT model and the executable resolver disagree: a bug, never bad input."""


@dataclass(frozen=True)
class Finding:
    """A configuration whose run has ``kind`` at time ``t`` (the step ``t-1 → t``)."""

    kind: str
    t: int
    configuration: Configuration
    cycle_start: int | None
    run: Run | None  # None for an invalid move (the simulator cannot fly it)


@dataclass(frozen=True)
class BmcResult:
    depth: int
    findings: tuple[Finding, ...]
    #: Depths whose every query came back unsat (no event first happening there).
    clear_depths: tuple[int, ...]
    #: ``(depth, reason)`` of a query the solver could not decide.
    unknown: tuple[tuple[int, str], ...]
    seconds: float

    @property
    def complete(self) -> bool:
        """Every depth up to ``depth`` was decided (no unknown)."""
        return not self.unknown


def _unroll(lattice: Lattice, rules: RightOfWay, n: int, depth: int):
    geometry = LatticeGeometry(lattice)
    dests = tuple(fresh_pos(geometry.sort, f"dest{k}") for k in range(n))
    states = [fresh_state(f"s{t}", dests) for t in range(depth + 1)]
    steps = [transition(geometry, rules, states[t]) for t in range(depth)]
    links = [steps[t].successor_constraint(states[t], states[t + 1]) for t in range(depth)]
    return geometry, states, steps, links


def _events(states: Sequence[SymState], steps, k: int) -> list[tuple[str, z3.BoolRef]]:
    """The events that can happen at depth ``k``, each excluding the earlier-listed ones
    of the same step (the simulator checks separation before repetition)."""
    step = steps[k - 1]
    airborne = z3.Or(list(states[k].airborne))
    repeat = z3.Or([states[k].equals(states[j]) for j in range(k)])
    return [
        (LOSS_OF_SEPARATION, step.any_loss),
        (INVALID_MOVE, z3.And(z3.Not(step.any_loss), step.any_invalid)),
        (LIVELOCK, z3.And(z3.Not(step.any_loss), z3.Not(step.any_invalid), airborne, repeat)),
    ]


def _plan_is(lattice: Lattice, state: SymState, k: int, plan: FlightPlan) -> z3.BoolRef:
    return initial_plan_constraint(lattice, [plan], state.positions[k], state.dests[k], state.headings[k])


def bmc_symbolic(
    *,
    lattice: Lattice,
    rules: RightOfWay,
    n: int,
    depth: int,
    min_len: int = 4,
    fuel: int = 20,
    max_findings: int = 1,
    timeout: float = 600.0,
) -> BmcResult:
    """Search every configuration of the space at once for a first event within ``depth``.

    ``timeout`` (seconds) bounds each solver call.  Findings are in order of depth, then
    of canonical index.  Complexity: ``depth`` unrolled steps of :math:`O(N^2)` terms; the
    solver time grows steeply with depth (module docstring).
    """
    started = time.perf_counter()
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    geometry, states, steps, links = _unroll(lattice, rules, n, depth)
    solver = z3.SolverFor("QF_BV")
    solver.set("timeout", max(1, int(timeout * 1000)))
    s0 = states[0]
    solver.add(s0.well_formed(geometry), z3.And(list(s0.airborne)))
    for k in range(n):
        solver.add(initial_plan_constraint(lattice, space.plans, s0.positions[k], s0.dests[k], s0.headings[k]))
    for k in range(n - 1):
        # Canonical order: origin ids increase, i.e. (r, q) increases strictly.
        a, b = s0.positions[k], s0.positions[k + 1]
        solver.add(z3.Or(a.r < b.r, z3.And(a.r == b.r, a.q < b.q)))
    findings: list[Finding] = []
    clear, unknown = [], []
    for k in range(1, depth + 1):
        solver.add(links[k - 1])
        events = _events(states, steps, k)
        decided = True
        found_here: list[Finding] = []
        for kind, event in events:
            while len(findings) + len(found_here) < max_findings:
                result = solver.check(event)
                if result == z3.unsat:
                    break
                if result == z3.unknown:
                    unknown.append((k, solver.reason_unknown()))
                    decided = False
                    break
                model = solver.model()
                conf = _read_configuration(model, lattice, space, s0)
                found_here.append(_confirm(kind, k, conf, _cycle_start(model, states, k, kind), lattice, rules, fuel))
                solver.add(_block(s0, conf, lattice))
        found_here.sort(key=lambda f: (f.configuration.index, f.kind))
        findings += found_here
        if decided and not found_here:
            clear.append(k)
        if len(findings) >= max_findings:
            break
        # The runs that go on have no event at depth k (it would have been their first).
        solver.add([z3.Not(event) for _, event in events])
    return BmcResult(depth, tuple(findings), tuple(clear), tuple(unknown), time.perf_counter() - started)


def bmc_configurations(
    *,
    lattice: Lattice,
    rules: RightOfWay,
    configurations: Iterable[Configuration],
    depth: int,
    fuel: int = 20,
    timeout: float = 600.0,
) -> Iterator[tuple[Configuration, Finding | None, float]]:
    """For each configuration: its first event within ``depth`` (or ``None``), and the
    solver seconds of its query.

    One solver holds the unrolling once; each configuration is a ``check`` under the
    assumptions that select its plans.  The first event is read off the model (the
    system is deterministic, so the model *is* the run).
    """
    confs = iter(configurations)
    first = next(confs, None)
    if first is None:
        return
    n = first.n
    geometry, states, steps, links = _unroll(lattice, rules, n, depth)
    solver = z3.SolverFor("QF_BV")
    solver.set("timeout", max(1, int(timeout * 1000)))
    s0 = states[0]
    solver.add(s0.well_formed(geometry), z3.And(list(s0.airborne)), *links)
    events = [(k, kind, event) for k in range(1, depth + 1) for kind, event in _events(states, steps, k)]
    solver.add(z3.Or([event for _, _, event in events]))
    selectors: dict[tuple[int, FlightPlan], z3.BoolRef] = {}

    def selector(k: int, plan: FlightPlan) -> z3.BoolRef:
        key = (k, plan)
        if key not in selectors:
            b = selectors[key] = z3.Bool(f"plan{k}_{plan.origin}_{plan.destination}")
            solver.add(z3.Implies(b, _plan_is(lattice, s0, k, plan)))
        return selectors[key]

    for conf in _chain(first, confs):
        if conf.n != n:
            raise ValueError("all configurations of one search must have the same number of aircraft")
        start = time.perf_counter()
        result = solver.check(*[selector(k, p) for k, p in enumerate(conf.plans)])
        seconds = time.perf_counter() - start
        if result == z3.unknown:
            raise SolverUnknown(f"configuration {conf.index}: solver {solver.reason_unknown()}")
        if result == z3.unsat:
            yield conf, None, seconds
            continue
        model = solver.model()
        k, kind = next((k, kind) for k, kind, event in events if z3.is_true(model.eval(event, model_completion=True)))
        yield conf, _confirm(kind, k, conf, _cycle_start(model, states, k, kind), lattice, rules, fuel), seconds


class SolverUnknown(RuntimeError):
    """Z3 answered unknown (a timeout): the configuration is neither checked nor refuted."""


def _chain(first, rest):
    yield first
    yield from rest


def _cycle_start(model: z3.ModelRef, states, k: int, kind: str) -> int | None:
    if kind != LIVELOCK:
        return None
    return next(j for j in range(k) if z3.is_true(model.eval(states[k].equals(states[j]), model_completion=True)))


def _read_configuration(model: z3.ModelRef, lattice: Lattice, space: ConfigurationSpace, s0: SymState) -> Configuration:
    plans = tuple(
        FlightPlan(lattice.vertex(*model_coord(model, s0.positions[k])), lattice.vertex(*model_coord(model, s0.dests[k])))
        for k in range(s0.n)
    )
    return Configuration(plans, space.rank(plans))


def _block(s0: SymState, conf: Configuration, lattice: Lattice) -> z3.BoolRef:
    return z3.Not(z3.And([_plan_is(lattice, s0, k, plan) for k, plan in enumerate(conf.plans)]))


def _confirm(kind: str, k: int, conf: Configuration, cycle_start: int | None, lattice: Lattice, rules: RightOfWay, fuel: int) -> Finding:
    """Re-fly the configuration with the executable resolver; it must agree."""
    scenario = Scenario.of(lattice, conf)
    resolver = ImplicitResolver(rules=rules)
    try:
        run = simulate(scenario, resolver.policy(scenario), fuel=fuel)
    except (InvalidMoveError, StopIteration) as exc:  # no fallback in the lattice
        if kind == INVALID_MOVE:
            return Finding(kind, k, conf, None, None)
        raise ConformanceError(f"configuration {conf.index}: the simulator fails ({exc!r}), SMT finds {kind}") from exc
    agrees = (
        (kind == LOSS_OF_SEPARATION and run.los is not None and run.los.t == k)
        or (kind == LIVELOCK and run.los is None and run.cycle_start == cycle_start and run.end_t == k)
    )
    if not agrees:
        raise ConformanceError(
            f"configuration {conf.index}: SMT finds {kind} at t={k}, the simulator {run.outcome}/{run.subkind} "
            f"at t={run.end_t}"
        )
    return Finding(kind, k, conf, cycle_start, run)


# -- to the fuel horizon: a complete decision -------------------------------------------


@dataclass(frozen=True)
class HorizonResult:
    """What :func:`bmc_horizon` decided: ``first`` is the first configuration (canonical
    order) whose run loses separation (or makes an invalid move) within ``fuel`` steps, or
    ``None`` when the solver proved none does; ``checked`` configurations were decided."""

    fuel: int
    checked: int
    total: int
    first: Finding | None
    seconds: float

    @property
    def complete(self) -> bool:
        return self.first is None and self.checked == self.total


#: The claims :func:`bmc_horizon` decides: no loss of separation (or invalid move) within
#: fuel; every run that keeps separation lands everyone by ``t = fuel`` (no fuel emergency).
SEPARATION, LANDING = "separation", "landing"


def horizon_system(*, lattice: Lattice, rules: RightOfWay, n: int, fuel: int, min_len: int = 4,
                   claim: str = SEPARATION):
    """The unrolling of ``fuel`` steps from every configuration, asserting the negation of
    ``claim``: ``unsat`` proves it for every configuration.

    ``SEPARATION``: some step ``t → t+1 ≤ fuel`` loses separation or makes an invalid move.
    ``LANDING``: no step does, and someone is still airborne at ``t = fuel`` (a fuel
    emergency).  Returns ``(initial state, assertions, events, steps)``; ``events[t]`` is
    "step ``t → t+1`` loses separation or makes an invalid move".  The same
    :func:`_unroll` as every other BMC.
    """
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    geometry, states, steps, links = _unroll(lattice, rules, n, fuel)
    s0 = states[0]
    # "Some step is bad" is sat exactly when a first bad step exists (the unrolling goes on
    # after a loss, but then the first one is earlier); the first is read off the model.
    events = tuple(z3.Or(steps[t].any_loss, steps[t].any_invalid) for t in range(fuel))
    initial = [s0.well_formed(geometry), z3.And(list(s0.airborne))]
    initial += [initial_plan_constraint(lattice, space.plans, s0.positions[k], s0.dests[k], s0.headings[k])
                for k in range(n)]
    for k in range(n - 1):  # canonical order: origin ids increase, i.e. (r, q) increases strictly
        a, b = s0.positions[k], s0.positions[k + 1]
        initial.append(z3.Or(a.r < b.r, z3.And(a.r == b.r, a.q < b.q)))
    if claim == SEPARATION:
        negation = z3.Or(events)
    elif claim == LANDING:
        negation = z3.And(z3.Not(z3.Or(events)), z3.Or(list(states[fuel].airborne)))
    else:
        raise ValueError(f"unknown claim {claim!r}")
    return s0, tuple(initial) + tuple(links) + (negation,), events, steps


def bmc_horizon(
    *,
    lattice: Lattice,
    rules: RightOfWay,
    n: int,
    fuel: int = 20,
    min_len: int = 4,
    timeout: float = 600.0,
    claim: str = SEPARATION,
    progress: Callable[[Iterable[int], int], Iterable[int]] | None = None,
) -> HorizonResult:
    """Bounded model checking of every configuration to ``t = fuel``: a complete decision
    of ``claim`` (:func:`horizon_system`) within fuel, since every run ends by ``fuel`` (SPEC §3).

    One incremental solver holds :func:`horizon_system` once; each configuration, in
    canonical order, is a ``check`` under the assumptions that select its plans (one
    query per configuration is far faster than one symbolic query over all of them,
    whose time grows steeply with depth: module docstring).  Stops at the first
    violation, re-flown by the simulator, which must agree (else :class:`ConformanceError`).
    ``progress(indices, total)`` may wrap the loop.  Raises :class:`SolverUnknown` on a
    timeout.  Complexity: one query of ``fuel`` unrolled steps per configuration (hex:2,
    N = 3: about 30-60 ms each on the shared machine).
    """
    started = time.perf_counter()
    space = ConfigurationSpace(lattice, n, min_len=min_len)
    s0, assertions, events, steps = horizon_system(lattice=lattice, rules=rules, n=n, fuel=fuel, min_len=min_len,
                                                   claim=claim)
    solver = z3.SolverFor("QF_BV")
    solver.set("timeout", max(1, int(timeout * 1000)))
    solver.add(*assertions)
    selectors: dict[tuple[int, FlightPlan], z3.BoolRef] = {}

    def selector(k: int, plan: FlightPlan) -> z3.BoolRef:
        if (k, plan) not in selectors:
            b = selectors[k, plan] = z3.Bool(f"plan{k}_{plan.origin}_{plan.destination}")
            solver.add(z3.Implies(b, _plan_is(lattice, s0, k, plan)))
        return selectors[k, plan]

    indices: Iterable[int] = range(len(space)) if progress is None else progress(range(len(space)), len(space))
    checked = 0
    for index in indices:
        conf = space.unrank(index)
        result = solver.check(*[selector(k, p) for k, p in enumerate(conf.plans)])
        if result == z3.unknown:
            raise SolverUnknown(f"configuration {index}: solver {solver.reason_unknown()}")
        checked += 1
        if result == z3.sat:
            if claim == LANDING:
                finding = _confirm_fuel(conf, lattice, rules, fuel)
            else:
                model = solver.model()
                t = next(t for t, e in enumerate(events) if z3.is_true(model.eval(e, model_completion=True)))
                loss = z3.is_true(model.eval(steps[t].any_loss, model_completion=True))
                finding = _confirm(LOSS_OF_SEPARATION if loss else INVALID_MOVE, t + 1, conf, None, lattice, rules, fuel)
            return HorizonResult(fuel, checked, len(space), finding, time.perf_counter() - started)
    return HorizonResult(fuel, checked, len(space), None, time.perf_counter() - started)


def _confirm_fuel(conf: Configuration, lattice: Lattice, rules: RightOfWay, fuel: int) -> Finding:
    """Re-fly a configuration BMC found in a fuel emergency; the simulator must agree
    (its subkind tells a lasso, ``livelock``, from a ``late`` landing)."""
    scenario = Scenario.of(lattice, conf)
    run = simulate(scenario, ImplicitResolver(rules=rules).policy(scenario), fuel=fuel)
    if run.outcome != FUEL_EMERGENCY:
        raise ConformanceError(f"configuration {conf.index}: SMT finds a fuel emergency at t={fuel}, "
                               f"the simulator {run.outcome}")
    return Finding(FUEL_EMERGENCY, fuel, conf, run.cycle_start, run)


# -- disturbances (SPEC §10) -------------------------------------------------------------


@dataclass(frozen=True)
class RobustAnswer:
    """What the disturbed BMC found for one configuration.

    Delays: ``loss_of_separation`` / ``fuel_emergency`` are a schedule (sorted ``(t, i)``,
    at most the budget) ending that way, or ``None`` when the solver proved none exists;
    ``canonical`` tells whether they are the canonical witnesses of SPEC §10 (fewest
    delays, then lexicographically smallest), else merely the solver's.  Non-compliance:
    ``noncompliant[i]`` is the outcome with aircraft ``i`` non-compliant (``None`` if not
    tried).  Every schedule and outcome was re-flown by :func:`models.disturbance.fly`.
    """

    index: int
    loss_of_separation: Schedule | None = None
    fuel_emergency: Schedule | None = None
    canonical: bool = False
    noncompliant: tuple[str | None, ...] | None = None
    solver_seconds: float = 0.0

    def result(self) -> RobustResult:
        """The engines' shared answer (:class:`models.disturbance.RobustResult`)."""
        if self.noncompliant is not None:
            return RobustResult(self.index, noncompliant=self.noncompliant)
        return RobustResult(self.index, witnesses=Witnesses(self.loss_of_separation, self.fuel_emergency))


class DisturbedBmc:
    """Z3 BMC of the implicit rules under delays or one non-compliant aircraft, to ``t = F``.

    One incremental solver holds the unrolling of ``F`` steps once; a configuration is
    selected by assumption literals, as in :func:`bmc_configurations`.  Disturbances:

    * a delay Boolean ``d[t][k]`` per step and aircraft (SPEC §10: ``k`` stays on its
      vertex in the step ``t → t+1``), allowed only while ``k`` is airborne and the run
      has not ended, with the cardinality bound ``Σ d ≤ K`` (``z3.AtMost``) under an
      assumption literal per bound ``0..K``;
    * a non-compliance Boolean ``r[k]`` per aircraft (``k`` flies its nominal move),
      at most one of them true.

    Events: a loss of separation in a step ``t → t+1`` with ``t + 1 ≤ F`` and none
    before; a fuel emergency: no loss up to ``F`` and someone airborne at ``F``.  Every
    model is re-flown with :func:`models.disturbance.fly`, which must end the same way
    (else :class:`ConformanceError`).  Complexity: ``F`` unrolled steps of
    :math:`O(N^2)` terms; per configuration one query per event and budget, and with
    ``canonical`` at most ``K·F·N`` more for the lexicographic search.
    """

    def __init__(self, *, lattice: Lattice, rules: RightOfWay, n: int, fuel: int, budget: int = 0,
                 timeout: float = 600.0) -> None:
        self.lattice, self.rules, self.n, self.fuel, self.budget = lattice, rules, n, fuel, budget
        geometry = LatticeGeometry(lattice)
        dests = tuple(fresh_pos(geometry.sort, f"dest{k}") for k in range(n))
        states = [fresh_state(f"s{t}", dests) for t in range(fuel + 1)]
        self.delay = [[z3.Bool(f"delay_{t}_{k}") for k in range(n)] for t in range(fuel)]
        self.rogue = [z3.Bool(f"rogue_{k}") for k in range(n)]
        steps = [transition(geometry, rules, states[t], delayed=self.delay[t], noncompliant=self.rogue)
                 for t in range(fuel)]
        solver = z3.SolverFor("QF_BV")  # Z3 takes the cardinality constraints (AtMost) into it too
        solver.set("timeout", max(1, int(timeout * 1000)))
        s0 = states[0]
        solver.add(s0.well_formed(geometry), z3.And(list(s0.airborne)))
        stop = [z3.Or(step.any_loss, step.any_invalid) for step in steps]  # the run ends in step t -> t+1
        for t in range(fuel):
            solver.add(steps[t].successor_constraint(states[t], states[t + 1]))
            ended = z3.Or(stop[:t]) if t else z3.BoolVal(False)
            for k in range(n):
                # A delay names an aircraft airborne at t in a run that has not ended (SPEC §10).
                solver.add(z3.Implies(self.delay[t][k], z3.And(states[t].airborne[k], z3.Not(ended))))
        solver.add(z3.AtMost(*self.rogue, 1))
        flat = [d for row in self.delay for d in row]
        self.bound = [z3.Bool(f"at_most_{c}_delays") for c in range(budget + 1)]
        for c, b in enumerate(self.bound):
            solver.add(z3.Implies(b, z3.AtMost(*flat, c)) if flat else z3.BoolVal(True))
        clean = [z3.Not(z3.Or(stop[:t])) if t else z3.BoolVal(True) for t in range(fuel + 1)]
        los = z3.Or([z3.And(clean[t], steps[t].any_loss) for t in range(fuel)])
        fe = z3.And(clean[fuel], z3.Or(list(states[fuel].airborne)))
        self.events = {LOSS_OF_SEPARATION: z3.Bool("want_los"), FUEL_EMERGENCY: z3.Bool("want_fe")}
        solver.add(z3.Implies(self.events[LOSS_OF_SEPARATION], los), z3.Implies(self.events[FUEL_EMERGENCY], fe))
        # An invalid move (a broken fallback list) is no witness: the reference cannot fly it.
        solver.add(z3.Not(z3.Or([z3.And(clean[t], steps[t].any_invalid) for t in range(fuel)])))
        self.solver, self.s0 = solver, s0
        self._selectors: dict[tuple[int, FlightPlan], z3.BoolRef] = {}
        self.seconds = 0.0

    def _select(self, conf: Configuration) -> list[z3.BoolRef]:
        out = []
        for k, plan in enumerate(conf.plans):
            key = (k, plan)
            if key not in self._selectors:
                b = self._selectors[key] = z3.Bool(f"plan{k}_{plan.origin}_{plan.destination}")
                self.solver.add(z3.Implies(b, _plan_is(self.lattice, self.s0, k, plan)))
            out.append(self._selectors[key])
        return out

    def _check(self, assumptions: list) -> z3.ModelRef | None:
        start = time.perf_counter()
        result = self.solver.check(*assumptions)
        self.seconds += time.perf_counter() - start
        if result == z3.unknown:
            raise SolverUnknown(f"solver {self.solver.reason_unknown()}")
        return self.solver.model() if result == z3.sat else None

    def _schedule(self, model: z3.ModelRef) -> Schedule:
        return tuple((t, k) for t, row in enumerate(self.delay) for k, d in enumerate(row)
                     if z3.is_true(model.eval(d, model_completion=True)))

    def _confirm(self, conf: Configuration, kind: str, schedule: Schedule, noncompliant: int | None) -> None:
        scenario = Scenario.of(self.lattice, conf)
        run = fly(scenario, ImplicitResolver(rules=self.rules).policy(scenario), fuel=self.fuel,
                  schedule=schedule, noncompliant=noncompliant)
        if run.outcome != kind:
            what = f"non-compliant aircraft {noncompliant}" if noncompliant is not None else f"delays {list(schedule)}"
            raise ConformanceError(f"configuration {conf.index} under {what}: SMT finds {kind}, "
                                   f"the reference flies {run.outcome}")

    def delays(self, conf: Configuration, *, canonical: bool = False) -> RobustAnswer:
        """Both witnesses of ``conf`` under at most ``budget`` delays (:class:`RobustAnswer`)."""
        if not self.budget:
            raise ValueError("this unrolling was built with a delay budget of 0")
        before = self.seconds
        found = {kind: self.witness(conf, kind, canonical=canonical) for kind in self.events}
        return RobustAnswer(conf.index, found[LOSS_OF_SEPARATION], found[FUEL_EMERGENCY], canonical,
                            solver_seconds=self.seconds - before)

    def witness(self, conf: Configuration, kind: str, *, canonical: bool = False) -> Schedule | None:
        """A schedule of at most ``budget`` delays ending in ``kind`` (the canonical one of
        SPEC §10 with ``canonical``), re-flown by the reference; ``None`` if none exists."""
        if not self.budget:
            raise ValueError("this unrolling was built with a delay budget of 0")
        base = self._select(conf) + [z3.Not(r) for r in self.rogue]
        want = self.events[kind]
        model = self._check(base + [want, self.bound[self.budget]])
        if model is None:
            return None
        schedule = self._schedule(model)
        if canonical:
            schedule = self._canonical(base + [want], len(schedule))
        self._confirm(conf, kind, schedule, None)
        return schedule

    def _canonical(self, base: list, size: int) -> Schedule:
        """The fewest delays, then the lexicographically smallest sorted list (SPEC §10),
        by iterating on that order with extra assumptions."""
        count = next(c for c in range(size + 1) if self._check(base + [self.bound[c]]) is not None)
        pairs = [(t, k) for t in range(self.fuel) for k in range(self.n)]
        chosen: list[tuple[int, int]] = []
        start = 0
        for _ in range(count):
            for pos in range(start, len(pairs)):
                t, k = pairs[pos]
                # The next delay is pairs[pos]: the chosen ones and it are on, everything
                # between the last chosen one and it is off.
                skipped = [z3.Not(self.delay[u][j]) for (u, j) in pairs[start:pos]]
                assume = base + [self.bound[count]] + [self.delay[u][j] for u, j in chosen] + skipped + [self.delay[t][k]]
                if self._check(assume) is not None:
                    chosen.append((t, k))
                    start = pos + 1
                    break
            else:  # pragma: no cover - the count was sat, so some next delay exists
                raise ConformanceError("the canonical search lost its witness")
        return tuple(chosen)

    def noncompliance(self, conf: Configuration, aircraft: Sequence[int]) -> RobustAnswer:
        """The outcome with each of ``aircraft`` non-compliant in turn (no delays)."""
        before = self.seconds
        base = self._select(conf) + [self.bound[0]]
        outcomes: list[str | None] = [None] * self.n
        for i in aircraft:
            rogue = [self.rogue[k] if k == i else z3.Not(self.rogue[k]) for k in range(self.n)]
            outcome = SAFE
            for kind, want in self.events.items():
                if self._check(base + rogue + [want]) is not None:
                    outcome = kind
                    break
            if outcome != SAFE:
                self._confirm(conf, outcome, (), i)
            outcomes[i] = outcome
        return RobustAnswer(conf.index, noncompliant=tuple(outcomes), solver_seconds=self.seconds - before)

    def answer(self, conf: Configuration, disturbance: Delays | NonCompliance, *, canonical: bool = False) -> RobustAnswer:
        if isinstance(disturbance, Delays):
            return self.delays(conf, canonical=canonical)
        return self.noncompliance(conf, disturbance.candidates(conf.n))
