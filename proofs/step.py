"""The one-step theorem for K aircraft: from every state, the next step keeps separation.

For **every** state of ``K`` airborne aircraft at distinct vertices — any positions,
headings 0..5 and destinations (other than the own position), reachable or not — the
next step of :func:`proofs.encoding.transition` has no vertex or swap conflict and every
final move is a lattice edge.  Aircraft ``k`` has priority ``k`` (relabelling is a
symmetry, so this is no loss); on the plane aircraft 0 is pinned at ``(0, 0)``
(translation invariance).

Unlike the pairwise theorem, with ``K ≥ 3`` the encoding's re-choice (judged against
every other aircraft's first-order move) and fallback chains are reached, so the rule
table's ``rechoice`` and ``fallback`` lists are part of the claim.

One query of the negation: ``unsat`` is the proof.  A model is a counterexample state;
each is then classified by :func:`proofs.reach.classify_state` (reachable from a
configuration, or not), and while they are unreachable the state is blocked and the
query repeated, to look for a reachable one.  Optional ``facts`` (see
:func:`proofs.history.airborne_history`, ``prove-step --history J``) restrict the search
to states every reachable state satisfies, which cannot hide a reachable counterexample.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import z3

from models.lattice import Lattice
from resolvers.rules import RightOfWay

from .encoding import Geometry, LatticeGeometry, PlaneGeometry, SymState, fresh_pos, fresh_state, hex_norm, transition
from .reach import Reachability
from .smtlib import Obligation
from .states import KState, kstate_is, read_kstate
from .verdicts import COUNTEREXAMPLE, PROVED, REACHABLE, SAT, SMT_UNKNOWN, UNKNOWN, UNSAT

__all__ = ["PROVED", "COUNTEREXAMPLE", "UNKNOWN", "StepCounterexample", "StepResult", "step_system", "prove_step"]


CLAIM = ("for every state of {n} airborne aircraft at distinct vertices (any positions, headings, destinations), "
         "the next step has no vertex or swap conflict and every move is a lattice edge")

#: A plane counterexample is first searched with every position and destination within
#: this hex norm of aircraft 0 (kept small: its trace lattice and reachability search).
PLANE_BOX = 3


@dataclass(frozen=True)
class StepCounterexample:
    state: KState
    seconds: float  # solver time of the query that found it
    reachability: Reachability | None = None


@dataclass(frozen=True)
class StepResult:
    geometry: str
    n: int
    rules: RightOfWay
    status: str
    seconds: float  # total solver time
    counterexamples: tuple[StepCounterexample, ...] = ()
    reason: str | None = None
    obligation: Obligation | None = field(default=None, repr=False)
    exhausted: bool = False  # the blocking search ran out of counterexamples (all classified)

    @property
    def reachable(self) -> StepCounterexample | None:
        return next((c for c in self.counterexamples if c.reachability and c.reachability.verdict == REACHABLE), None)

    @property
    def claim(self) -> str:
        return CLAIM.format(n=self.n)


def step_system(geometry: Geometry, rules: RightOfWay, n: int, *, prefix: str = "s", pin_origin: bool = False):
    """Fresh state of ``n`` airborne aircraft, its well-formedness, and its step."""
    dests = tuple(fresh_pos(geometry.sort, f"{prefix}_dest{k}") for k in range(n))
    state = fresh_state(prefix, dests, airborne=True)
    constraint = state.well_formed(geometry)
    if pin_origin:
        p0 = state.positions[0]
        constraint = z3.And(constraint, p0.q == 0, p0.r == 0)
    return state, constraint, transition(geometry, rules, state)


def _box(state: SymState, radius: int) -> z3.BoolRef:
    return z3.And([hex_norm(p.q, p.r) <= radius for p in state.positions + state.dests])


def prove_step(
    *,
    lattice: Lattice | None,
    rules: RightOfWay,
    n: int,
    timeout: float = 600.0,
    facts: Callable[[Geometry, SymState], z3.BoolRef] | None = None,
    classify: Callable[[KState], Reachability] | None = None,
    max_counterexamples: int = 1,
) -> StepResult:
    """Prove or refute the one-step claim for ``n`` aircraft on ``lattice`` (``None``: plane).

    With ``classify``, each counterexample is classified; while none is reachable, it is
    blocked and the query repeated, up to ``max_counterexamples`` states.  ``timeout`` is
    per query, seconds.
    """
    geometry: Geometry = PlaneGeometry() if lattice is None else LatticeGeometry(lattice)
    state, constraint, step = step_system(geometry, rules, n, pin_origin=lattice is None)
    negation = z3.Or(step.any_loss, step.any_invalid)
    assertions = [constraint, negation]
    if facts is not None:
        assertions.append(facts(geometry, state))
    obligation = Obligation(
        name=f"step-n{n}-{geometry.name}",
        claim=CLAIM.format(n=n) + f"\non {geometry.name}, rules {rules.name!r}",
        assertions=tuple(assertions),
    )
    solver = z3.SolverFor("QF_BV") if isinstance(geometry.sort, z3.BitVecSortRef) else z3.Solver()
    solver.set("timeout", max(1, int(timeout * 1000)))
    solver.add(*assertions)
    box = _box(state, PLANE_BOX) if lattice is None else None
    found: list[StepCounterexample] = []
    total = 0.0
    while True:
        start = time.perf_counter()
        result = solver.check() if box is None else solver.check(box)
        if result == z3.unsat and box is not None:
            result = solver.check()  # none in the small box: anywhere on the plane
        seconds = time.perf_counter() - start
        total += seconds
        if result == z3.unknown:
            status = COUNTEREXAMPLE if found else UNKNOWN
            return StepResult(geometry.name, n, rules, status, total, tuple(found), solver.reason_unknown(),
                              obligation.with_expected(SAT if found else SMT_UNKNOWN))
        if result == z3.unsat:
            if not found:
                return StepResult(geometry.name, n, rules, PROVED, total, (), None, obligation.with_expected(UNSAT))
            return StepResult(geometry.name, n, rules, COUNTEREXAMPLE, total, tuple(found), None,
                              obligation.with_expected(SAT), exhausted=True)
        cex = read_kstate(solver.model(), state)
        verdict = classify(cex) if classify is not None else None
        found.append(StepCounterexample(cex, seconds, verdict))
        if verdict is None or verdict.verdict == REACHABLE or len(found) >= max_counterexamples:
            return StepResult(geometry.name, n, rules, COUNTEREXAMPLE, total, tuple(found), None,
                              obligation.with_expected(SAT))
        solver.add(z3.Not(kstate_is(state, cex)))
