"""The pairwise theorem: two aircraft under the implicit rules never lose separation.

For **every** state of two airborne aircraft at distinct vertices — any positions, any
headings, any destinations (other than their own position), reachable or not — the
obligations are:

``separation``
    the next step of :func:`proofs.encoding.transition` has no vertex conflict (a
    landing aircraft counts) and no swap, and both final moves are lattice edges;
``give_way``
    whenever the two nominal moves conflict, exactly one aircraft gives way by the table.

Each obligation is one Z3 query of its negation: ``unsat`` proves it, a model is a
counterexample, ``unknown`` (or a timeout) is reported as such, never as proved.

Since the one-step claim covers every state (not only reachable ones), it is inductive:
two aircraft flown from any start are separated for ever.  Aircraft 0 has the higher
priority; the state space is symmetric under swapping the labels, so that is no loss.
On the unbounded plane the model is translation invariant, so aircraft 0 is pinned at
``(0, 0)`` without loss of generality.  See ``docs/proofs.md`` for what is not covered.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import z3

from models.dynamics import simulate
from models.lattice import Lattice, hex_lattice
from models.state import Scenario, State
from models.traffic import Configuration, FlightPlan
from resolvers.implicit import ImplicitResolver
from resolvers.rules import RightOfWay

from .concrete import model_coord, model_int
from .encoding import Geometry, LatticeGeometry, PlaneGeometry, SymState, fresh_pos, fresh_state, require_no_holds, transition
from .verdicts import COUNTEREXAMPLE, PROVED, UNKNOWN, overall

__all__ = [
    "PROVED",
    "COUNTEREXAMPLE",
    "UNKNOWN",
    "PairState",
    "Obligation",
    "PairwiseResult",
    "prove_pairwise",
    "counterexample_run",
]


OBLIGATIONS = {
    "separation": "the next step keeps separation (no vertex or swap conflict, every move a lattice edge)",
    "give_way": "in every conflict of nominal moves exactly one aircraft gives way",
}

#: Coordinates a counterexample on the plane is first searched within (relative to
#: aircraft 0), so that its trace lattice stays small; widened if nothing is found.
_SMALL_BOX = 6


@dataclass(frozen=True)
class PairState:
    """A concrete 2-aircraft state in axial coordinates (a counterexample)."""

    positions: tuple[tuple[int, int], tuple[int, int]]
    headings: tuple[int, int]
    dests: tuple[tuple[int, int], tuple[int, int]]

    def to_json(self) -> dict:
        return {
            "aircraft": [
                {"position": list(self.positions[k]), "heading": self.headings[k], "destination": list(self.dests[k])}
                for k in range(2)
            ]
        }


@dataclass(frozen=True)
class Obligation:
    """One proof obligation's outcome and solver time (seconds, wall clock)."""

    name: str
    status: str
    seconds: float
    counterexample: PairState | None = None
    reason: str | None = None

    @property
    def description(self) -> str:
        return OBLIGATIONS[self.name]


@dataclass(frozen=True)
class PairwiseResult:
    geometry: str
    rules: RightOfWay
    obligations: tuple[Obligation, ...]
    lattice: Lattice | None = field(default=None, repr=False)

    @property
    def status(self) -> str:
        return overall(o.status for o in self.obligations)

    @property
    def seconds(self) -> float:
        return sum(o.seconds for o in self.obligations)

    def to_json(self) -> dict:
        return {
            "geometry": self.geometry,
            "rules": self.rules.name,
            "status": self.status,
            "solver_seconds": self.seconds,
            "obligations": [
                {
                    "name": o.name,
                    "claim": o.description,
                    "status": o.status,
                    "seconds": o.seconds,
                    "counterexample": None if o.counterexample is None else o.counterexample.to_json(),
                    "reason": o.reason,
                }
                for o in self.obligations
            ],
        }


def _pair_state(geometry: Geometry, *, pin_origin: bool) -> tuple[SymState, z3.BoolRef]:
    dests = (fresh_pos(geometry.sort, "dest0"), fresh_pos(geometry.sort, "dest1"))
    state = fresh_state("s", dests, airborne=True)
    constraint = state.well_formed(geometry)
    if pin_origin:
        p0 = state.positions[0]
        constraint = z3.And(constraint, p0.q == 0, p0.r == 0)
    return state, constraint


def _box(state: SymState, radius: int) -> z3.BoolRef:
    coords = [c for p in state.positions + state.dests for c in p]
    return z3.And([z3.And(c >= -radius, c <= radius) for c in coords])


def _check(claim_negation: z3.BoolRef, constraint: z3.BoolRef, timeout_ms: int, box: z3.BoolRef | None):
    solver = z3.Solver()
    solver.set("timeout", timeout_ms)
    solver.add(constraint, claim_negation)
    result = solver.check()
    if result == z3.sat and box is not None:
        # Prefer a small counterexample (a small trace lattice); the unboxed model stands
        # if the box has none.
        solver.push()
        solver.add(box)
        if solver.check() == z3.sat:
            return z3.sat, solver.model(), None
        solver.pop()
        solver.check()
    if result == z3.sat:
        return z3.sat, solver.model(), None
    return result, None, (solver.reason_unknown() if result == z3.unknown else None)


def prove_pairwise(
    *, lattice: Lattice | None, rules: RightOfWay, timeout: float = 60.0
) -> PairwiseResult:
    """Prove (or refute) both obligations on ``lattice``, or on the plane if ``None``.

    ``timeout`` is per obligation, in seconds.  Solver time is typically well under a
    second on ``hex:2`` and on the plane (see docs/proofs.md for measured times).
    """
    require_no_holds(rules, "the pairwise proof")
    geometry: Geometry = PlaneGeometry() if lattice is None else LatticeGeometry(lattice)
    state, constraint = _pair_state(geometry, pin_origin=lattice is None)
    step = transition(geometry, rules, state)
    dec = step.decision
    negations = {
        "separation": z3.Or(step.any_loss, step.any_invalid),
        "give_way": z3.And(dec.conflict[0, 1], dec.gives[0, 1] == dec.gives[1, 0]),
    }
    box = _box(state, _SMALL_BOX) if lattice is None else None
    obligations = []
    for name, negation in negations.items():
        start = time.perf_counter()
        result, model, reason = _check(negation, constraint, max(1, int(timeout * 1000)), box)
        seconds = time.perf_counter() - start
        if result == z3.unsat:
            obligations.append(Obligation(name, PROVED, seconds))
        elif result == z3.sat:
            obligations.append(Obligation(name, COUNTEREXAMPLE, seconds, _read_state(model, state)))
        else:
            obligations.append(Obligation(name, UNKNOWN, seconds, reason=reason or "unknown"))
    return PairwiseResult(geometry.name, rules, tuple(obligations), lattice)


def _read_state(model: z3.ModelRef, state: SymState) -> PairState:
    return PairState(
        positions=tuple(model_coord(model, p) for p in state.positions),
        headings=tuple(model_int(model, h) for h in state.headings),
        dests=tuple(model_coord(model, d) for d in state.dests),
    )


def trace_lattice(cex: PairState) -> Lattice:
    """A finite lattice on which ``cex`` (found on the plane) behaves as on the plane.

    ``hex:R`` with every position and destination at hex norm ``≤ R - 2``: the lattice is
    convex (graph distance = hex distance) and all six neighbours of each aircraft are in
    it, so ``D*``, the re-choices and the step are the plane's.
    """
    norm = max(max(abs(q), abs(r), abs(q + r)) for q, r in cex.positions + cex.dests)
    return hex_lattice(norm + 2)


def counterexample_run(cex: PairState, *, lattice: Lattice, rules: RightOfWay, fuel: int = 20):
    """Fly the executable resolver from the counterexample state (a replayable run).

    The state need not be reachable from t = 0, so the run starts there
    (``simulate(start=...)``; the trace carries it under ``"start"``).  Aircraft ``k``'s
    plan is ``(its position, its destination)`` and its priority is ``k``, as in the proof.
    """
    plans = tuple(FlightPlan(lattice.vertex(*cex.positions[k]), lattice.vertex(*cex.dests[k])) for k in range(2))
    scenario = Scenario.of(lattice, Configuration(plans), (0, 1))
    start = State(tuple(p.origin for p in plans), tuple(cex.headings))
    resolver = ImplicitResolver(rules=rules)
    return simulate(scenario, resolver.policy(scenario), fuel=fuel, start=start)
