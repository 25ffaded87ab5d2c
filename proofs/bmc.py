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
from typing import Iterable, Iterator, Sequence

import z3

from models.dynamics import LIVELOCK, LOSS_OF_SEPARATION, Run, simulate
from models.errors import InvalidMoveError
from models.lattice import Lattice
from models.state import Scenario
from models.traffic import Configuration, ConfigurationSpace, FlightPlan
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .concrete import model_coord
from .encoding import LatticeGeometry, SymState, fresh_pos, fresh_state, initial_plan_constraint, transition

__all__ = ["INVALID_MOVE", "Finding", "BmcResult", "ConformanceError", "SolverUnknown", "bmc_symbolic", "bmc_configurations"]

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
