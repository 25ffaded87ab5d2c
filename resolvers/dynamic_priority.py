"""Collaborative allocation with dynamic priorities: the most delayed aircraft first.

The paper's Section 4 notes that fixed priorities are inequitable and suggests raising
the priority of aircraft that have accumulated deviation.  Here the negotiation round
of :mod:`resolvers.collaborative` (with backtracking) is run each step with the agreed
order: most accumulated deviation first, ties by the fixed priority.

Accumulated deviation of an airborne aircraft ``k`` at time ``t`` is
``t − (dist(o_k, d_k) − dist(p_k, d_k))``: steps flown minus progress made.  Every airborne
aircraft has the same ``t``, so the order is that of ``dist(p_k, d_k) − dist(o_k, d_k)``
— a function of the state alone.  The decision therefore still depends only on the
collective state, which keeps a repeated state a livelock and lets the explorer check
this resolver like any other.
"""

from __future__ import annotations

from models.dynamics import Policy
from models.state import Moves, Scenario, State

from .base import Resolver
from .collaborative import collaborative_decision

__all__ = ["dynamic_priorities", "DynamicPriorityResolver"]


def dynamic_priorities(scenario: Scenario, state: State) -> tuple[int, ...]:
    """The agreed priority (0 highest) per aircraft for this step's round.

    Airborne aircraft rank by accumulated deviation (descending), then fixed priority;
    landed ones rank after them in fixed order (they take no part).  Complexity
    :math:`O(N \\log N)`.
    """
    lat = scenario.lattice
    fixed = scenario.priorities

    def key(k: int) -> tuple[int, int, int]:
        p = state.positions[k]
        if p is None:
            return (1, 0, fixed[k])
        plan = scenario.configuration.plans[k]
        behind = lat.dist(p, plan.destination) - lat.dist(plan.origin, plan.destination)
        return (0, -behind, fixed[k])

    order = sorted(range(scenario.n), key=key)
    prio = [0] * scenario.n
    for rank, k in enumerate(order):
        prio[k] = rank
    return tuple(prio)


class DynamicPriorityResolver(Resolver):
    """The collaborative round (with backtracking) under :func:`dynamic_priorities`."""

    name = "collaborative-dynamic"

    def decide(self, scenario: Scenario, state: State) -> Moves:
        agreed = Scenario.of(scenario.lattice, scenario.configuration, dynamic_priorities(scenario, state))
        return collaborative_decision(agreed, state, backtracking=True).moves

    def policy(self, scenario: Scenario) -> Policy:
        return lambda state: self.decide(scenario, state)
