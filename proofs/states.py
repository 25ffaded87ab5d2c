"""Concrete states of K aircraft in axial coordinates: what proofs return.

A :class:`KState` is a collective state of ``K`` airborne aircraft (aircraft ``k`` has
priority ``k``), with positions, headings and destinations as coordinates, so that it
means the same on a finite lattice and on the plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import z3

from models.lattice import Lattice, hex_lattice
from models.state import Scenario, State
from models.traffic import Configuration, FlightPlan

from .concrete import model_coord, model_int
from .encoding import SymState, same

__all__ = ["KState", "read_kstate", "kstate_is", "hex_norm_int", "embedding_lattice", "scenario_of", "state_of"]


def hex_norm_int(c: tuple[int, int]) -> int:
    q, r = c
    return max(abs(q), abs(r), abs(q + r))


@dataclass(frozen=True)
class KState:
    """``K`` airborne aircraft: position, heading (0..5) and destination of each."""

    positions: tuple[tuple[int, int], ...]
    headings: tuple[int, ...]
    dests: tuple[tuple[int, int], ...]

    @property
    def n(self) -> int:
        return len(self.positions)

    def to_json(self) -> dict:
        return {
            "aircraft": [
                {"priority": k, "position": list(self.positions[k]), "heading": self.headings[k],
                 "destination": list(self.dests[k])}
                for k in range(self.n)
            ]
        }

    def describe(self) -> list[str]:
        return [
            f"aircraft {k} (priority {k}): at {list(p)}, heading {60 * h}°, destination {list(d)}"
            for k, (p, h, d) in enumerate(zip(self.positions, self.headings, self.dests))
        ]

    @property
    def norm(self) -> int:
        return max(hex_norm_int(c) for c in self.positions + self.dests)


def read_kstate(model: z3.ModelRef, state: SymState) -> KState:
    return KState(
        positions=tuple(model_coord(model, p) for p in state.positions),
        headings=tuple(model_int(model, h) for h in state.headings),
        dests=tuple(model_coord(model, d) for d in state.dests),
    )


def kstate_is(sym: SymState, cex: KState) -> z3.BoolRef:
    """``sym`` is exactly ``cex`` (to block it and ask for another)."""
    sort = sym.positions[0].q.sort()
    from .encoding import const_pos, num

    parts = []
    for k in range(cex.n):
        parts.append(same(sym.positions[k], const_pos(cex.positions[k], sort)))
        parts.append(same(sym.dests[k], const_pos(cex.dests[k], sort)))
        parts.append(sym.headings[k] == num(sort, cex.headings[k]))
    return z3.And(parts)


def embedding_lattice(cex: KState, margin: int = 2) -> Lattice:
    """``hex:R`` with every position and destination at norm ``≤ R - margin``: convex and
    with all neighbours present, so a plane state behaves there as on the plane."""
    return hex_lattice(cex.norm + margin)


def scenario_of(lattice: Lattice, cex: KState) -> Scenario:
    """Aircraft ``k`` flies (its position → its destination) with priority ``k``."""
    plans = tuple(FlightPlan(lattice.vertex(*cex.positions[k]), lattice.vertex(*cex.dests[k])) for k in range(cex.n))
    return Scenario.of(lattice, Configuration(plans), tuple(range(cex.n)))


def state_of(lattice: Lattice, cex: KState) -> State:
    return State(tuple(lattice.vertex(*p) for p in cex.positions), tuple(cex.headings))
