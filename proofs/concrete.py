"""Bridges between Python states and the symbolic ones: constants in, values out.

Used to evaluate the SMT transition on a concrete :class:`models.state.State` (the
conformance tests) and to read a solver's model back as a state (counterexamples).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import z3

from models.state import Scenario, State

from .encoding import LatticeGeometry, Pos, SymState, SymStep, const_pos, num, value_of

__all__ = ["ConcreteStep", "concrete_state", "evaluate_step", "model_coord", "model_int"]


def concrete_state(scenario: Scenario, state: State, sort: z3.SortRef | None = None) -> SymState:
    """The state as z3 constants of ``sort`` (default: the lattice geometry's); a landed
    aircraft gets a dummy position and flag False."""
    lat = scenario.lattice
    sort = LatticeGeometry(lat).sort if sort is None else sort
    air, pos, heads = [], [], []
    for k, p in enumerate(state.positions):
        air.append(z3.BoolVal(p is not None))
        pos.append(const_pos(lat.coords[p if p is not None else scenario.destinations[k]], sort))
        heads.append(num(sort, state.headings[k] if p is not None else 0))
    dests = tuple(const_pos(lat.coords[d], sort) for d in scenario.destinations)
    return SymState(tuple(air), tuple(pos), tuple(heads), dests)


@dataclass(frozen=True)
class ConcreteStep:
    """The values of a :class:`SymStep` on a concrete state (``None`` for landed aircraft)."""

    nominal: tuple[int | None, ...]
    give_way: frozenset[int]
    first_order: tuple[int | None, ...]
    moves: tuple[int | None, ...]
    arrived: tuple[tuple[int, int] | None, ...]
    landed: tuple[int, ...]
    losses: tuple[tuple[int, int, str], ...]  # (i, j, "vertex" | "edge"), reporting order
    invalid: tuple[int, ...]


def _val(term: z3.ExprRef):
    v = z3.simplify(term)
    if z3.is_true(v):
        return True
    if z3.is_false(v):
        return False
    return value_of(v)


def evaluate_step(step: SymStep, airborne: Sequence[bool]) -> ConcreteStep:
    """Simplify every term of a step built on constants to its value.

    Complexity: one ``simplify`` per term, :math:`O(N^2)` of them.
    """
    n = len(airborne)
    dec = step.decision
    air = [k for k in range(n) if airborne[k]]

    def per(terms):
        return tuple(_val(terms[k]) if airborne[k] else None for k in range(n))

    arrived = tuple((_val(step.arrived[k].q), _val(step.arrived[k].r)) if airborne[k] else None for k in range(n))
    losses = []
    for i in range(n):
        for j in range(i + 1, n):
            if _val(step.vertex_loss[i, j]):
                losses.append((i, j, "vertex"))
            if _val(step.edge_loss[i, j]):
                losses.append((i, j, "edge"))
    return ConcreteStep(
        nominal=per(dec.nominal),
        give_way=frozenset(k for k in air if _val(dec.give_way[k])),
        first_order=per(dec.first_order),
        moves=per(dec.moves),
        arrived=arrived,
        landed=tuple(k for k in air if _val(step.landed[k])),
        losses=tuple(losses),
        invalid=tuple(k for k in air if _val(step.invalid[k])),
    )


def model_int(model: z3.ModelRef, term: z3.ExprRef) -> int:
    return value_of(model.eval(term, model_completion=True))


def model_coord(model: z3.ModelRef, p: Pos) -> tuple[int, int]:
    return (model_int(model, p.q), model_int(model, p.r))
