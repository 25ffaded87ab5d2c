"""Small builders for hand-worked scenarios (not strategies: those are checkers.strategies)."""

from __future__ import annotations

from models.lattice import DIRECTION_NAMES, Lattice
from models.state import Scenario, State
from models.traffic import Configuration

__all__ = ["scenario_at", "D"]

#: Direction index by compass name, to keep hand-worked tests readable.
D = {name: i for i, name in enumerate(DIRECTION_NAMES)}


def scenario_at(lattice: Lattice, aircraft) -> tuple[Scenario, State]:
    """``aircraft``: list of ``(position, heading name, destination)`` in priority order.

    The configuration's origins are the given positions, so the state is a valid t=0-like
    state with hand-chosen headings.
    """
    conf = Configuration.from_coords(lattice, [(p, d) for p, _, d in aircraft])
    scenario = Scenario.of(lattice, conf)
    state = State(
        positions=tuple(lattice.vertex(*p) for p, _, _ in aircraft),
        headings=tuple(D[h] for _, h, _ in aircraft),
    )
    return scenario, state
