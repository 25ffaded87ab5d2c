"""Histories: facts every reachable state satisfies, as Z3 terms.

``H_j(s)`` says that state ``s`` is a configuration's initial state, or has a
predecessor ``s'`` (a well-formed state whose step, with no loss of separation, leads
to ``s``) with ``H_{j-1}(s')``; ``H_0`` is true.  Every state a run reaches satisfies
``H_j`` for every ``j`` (its own past is the witness), so conjoining ``H_j`` to a query
cannot hide a reachable counterexample; it only removes states with no ``j``-step past.

Two forms:

* :func:`airborne_history` for states of ``K`` aircraft all airborne (``prove-step``
  facts: reachable from a ``K``-aircraft configuration with nobody landing on the way);
* :func:`flagged_history` for ``N``-aircraft states with airborne flags (landings on
  the way, ``prove-safety``).

The initial states are :func:`initial_constraint`: every aircraft at its origin with
the first nominal move of :func:`models.navigation.initial_table` as heading, plan length
``≥ min_len``, origins in canonical order (so aircraft ``k`` has the canonical priority
``k``).  Finite lattices only (the bearing rule is read from the lattice's table).
"""

from __future__ import annotations

from dataclasses import dataclass

import z3

from models.lattice import Lattice
from models.traffic import flight_plans
from resolvers.rules import RightOfWay

from .encoding import (
    Geometry,
    Pos,
    SymState,
    fresh_state,
    initial_plan_constraint,
    neighbour,
    require_no_holds,
    rotate,
    transition,
)

__all__ = ["initial_constraint", "airborne_history", "flagged_history", "History"]


def _before(a: Pos, b: Pos) -> z3.BoolRef:
    """``a`` has a smaller vertex id than ``b`` (ids sort by ``(r, q)``)."""
    return z3.Or(a.r < b.r, z3.And(a.r == b.r, a.q < b.q))


def initial_constraint(lattice: Lattice, state: SymState, *, min_len: int = 4) -> z3.BoolRef:
    """``state`` is the ``t = 0`` state of a configuration (canonical priorities)."""
    plans = flight_plans(lattice, min_len)
    parts = [z3.And(list(state.airborne))]
    for k in range(state.n):
        parts.append(initial_plan_constraint(lattice, plans, state.positions[k], state.dests[k], state.headings[k]))
    for k in range(state.n - 1):
        parts.append(_before(state.positions[k], state.positions[k + 1]))
    return z3.And(parts)


@dataclass(frozen=True)
class History:
    """``H_j(s)`` and the chain of symbolic predecessors (``chain[0]`` is ``s``'s
    predecessor, ``chain[-1]`` the oldest), to read a model back."""

    term: z3.BoolRef
    chain: tuple[SymState, ...]
    initial: tuple[z3.BoolRef, ...]  # initial[i]: chain state i (0 = s itself) is initial
    links: tuple[z3.BoolRef, ...] = ()  # links[i]: chain state i + 1 steps to state i, no loss

    def exactly(self, j: int) -> z3.BoolRef:
        """The state is reached from a configuration in exactly ``j`` loss-free steps."""
        return z3.And(list(self.links[:j]) + [self.initial[j]])


def airborne_history(
    geometry: Geometry, lattice: Lattice, rules: RightOfWay, state: SymState, depth: int, *, min_len: int = 4,
    prefix: str = "past",
) -> History:
    """``H_depth(state)`` for ``K`` airborne aircraft: each predecessor is at ``p - h``
    (the heading is the edge last flown), with fresh headings; nobody lands on the way.
    Not for rules with holds (SPEC §11: a predecessor may have held at ``p``)."""
    require_no_holds(rules, "the airborne history (prove-step --history)")
    chain, inits = [], [initial_constraint(lattice, state, min_len=min_len)]
    cur = state
    steps = []
    for i in range(depth):
        positions = tuple(neighbour(cur.positions[k], rotate(cur.headings[k], 3)) for k in range(cur.n))
        heads = tuple(z3.BitVec(f"{prefix}{i}_h{k}", geometry.sort.size()) if isinstance(geometry.sort, z3.BitVecSortRef)
                      else z3.Int(f"{prefix}{i}_h{k}") for k in range(cur.n))
        pred = SymState(cur.airborne, positions, heads, cur.dests)
        step = transition(geometry, rules, pred)
        ok = z3.And(
            pred.well_formed(geometry),
            z3.Not(step.any_loss),
            z3.And([step.decision.moves[k] == cur.headings[k] for k in range(cur.n)]),
        )
        steps.append(ok)
        chain.append(pred)
        inits.append(initial_constraint(lattice, pred, min_len=min_len))
        cur = pred
    return _combine(steps, inits, chain)



def flagged_history(
    geometry: Geometry, lattice: Lattice, rules: RightOfWay, state: SymState, depth: int, *, min_len: int = 4,
    prefix: str = "past",
) -> History:
    """``H_depth(state)`` for ``N`` aircraft with airborne flags: predecessors are fresh
    states whose step (no loss) has ``state`` as successor; aircraft may land on the way."""
    chain, inits, oks = [], [initial_constraint(lattice, state, min_len=min_len)], []
    cur = state
    for i in range(depth):
        pred = fresh_state(f"{prefix}{i}", state.dests)
        step = transition(geometry, rules, pred)
        oks.append(z3.And(
            pred.well_formed(geometry), z3.Or(list(pred.airborne)), z3.Not(step.any_loss), z3.Not(step.any_invalid),
            step.successor_constraint(pred, cur),
        ))
        chain.append(pred)
        inits.append(initial_constraint(lattice, pred, min_len=min_len))
        cur = pred
    return _combine(oks, inits, chain)



def _combine(oks, inits, chain) -> History:
    """``H(i) = init_i or (ok_i and H(i+1))``, ``H(depth) = true``; ``ok_i`` links chain
    state ``i + 1`` to state ``i`` (state 0 is the one asked about)."""
    term: z3.BoolRef = z3.BoolVal(True)
    for i in range(len(oks) - 1, -1, -1):
        term = z3.Or(inits[i], z3.And(oks[i], term))
    return History(term, tuple(chain), tuple(inits), tuple(oks))
