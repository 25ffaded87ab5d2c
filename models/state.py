"""Scenarios (what is fixed during a run) and states (what changes), SPEC §3.

A :class:`State` is the *collective state* of SPEC §5: which aircraft are airborne and
their position and heading.  Two states are equal exactly when the livelock rule says
they are the same collective state, so a state is a frozen value with no time in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .lattice import Lattice
from .navigation import initial_table
from .traffic import Configuration

__all__ = ["Scenario", "State", "Moves", "HOLD", "initial_state"]

#: The move that keeps an aircraft on its vertex for one step, keeping its heading (SPEC §11).
#: Directions are ``0..5``, so a hold is the seventh move value; compiled engines use the
#: same integer, which is why it is not a string here (a plug-in answers ``"hold"``, §12).
HOLD = 6

#: One move per aircraft for the coming step: a direction ``0..5`` or :data:`HOLD`;
#: ``None`` for an aircraft not airborne.
Moves = tuple["int | None", ...]


@dataclass(frozen=True)
class Scenario:
    """A configuration flown on a lattice with an agreed priority order.

    ``priorities[k]`` is aircraft ``k``'s rank, 0 the highest.  The canonical priority of
    SPEC §2 is ``k`` itself; other orders exist for the all-priorities search.
    """

    lattice: Lattice
    configuration: Configuration
    priorities: tuple[int, ...]

    @classmethod
    def of(
        cls,
        lattice: Lattice,
        configuration: Configuration,
        priorities: Sequence[int] | None = None,
    ) -> "Scenario":
        n = configuration.n
        prio = tuple(range(n)) if priorities is None else tuple(priorities)
        if sorted(prio) != list(range(n)):
            raise ValueError(f"priorities {prio} are not a permutation of 0..{n - 1}")
        return cls(lattice, configuration, prio)

    @property
    def n(self) -> int:
        return self.configuration.n

    @property
    def origins(self) -> tuple[int, ...]:
        return self.configuration.origins

    @property
    def destinations(self) -> tuple[int, ...]:
        return self.configuration.destinations


@dataclass(frozen=True)
class State:
    """Positions and headings per aircraft; both ``None`` once the aircraft has landed.

    Invariant: an airborne aircraft is never at its own destination (it lands on first
    arrival), and two airborne aircraft never share a vertex (that is a loss of separation,
    which ends the run before such a state is formed).
    """

    positions: tuple[int | None, ...]
    headings: tuple[int | None, ...]

    @property
    def airborne(self) -> tuple[int, ...]:
        return tuple(k for k, p in enumerate(self.positions) if p is not None)

    @property
    def all_landed(self) -> bool:
        return self.positions.count(None) == len(self.positions)  # all(...) on a generator: 2x slower


def initial_state(scenario: Scenario) -> State:
    """Everyone at its origin, heading along its first nominal move (SPEC §3, §4)."""
    lat = scenario.lattice
    init = initial_table(lat)
    V = lat.size
    return State(
        positions=scenario.origins,
        headings=tuple(init[o * V + d] for o, d in zip(scenario.origins, scenario.destinations)),
    )
