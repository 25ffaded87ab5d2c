"""How fast the testing kit draws and checks: examples per second per strategy and property.

Prints numbers, asserts nothing (SPEC speed targets live in bench/, never in tests).
Run: python3 bench/bench_strategies.py
"""

from __future__ import annotations

import time

from hypothesis import HealthCheck, given, settings

from models.lattice import hex_lattice
from models.state import Scenario
from resolvers.implicit import ImplicitResolver

from checkers.testing.properties import assert_keeps_separation, assert_moves_are_edges, assert_not_worse_than_optimal
from checkers.testing.strategies import configurations, conflicts, lattices, reachable_states, rule_tables, scenarios, states

H2 = hex_lattice(2)
RESOLVER = ImplicitResolver()
N = 300
FAST = settings(max_examples=N, derandomize=True, database=None, deadline=None, suppress_health_check=list(HealthCheck))


def rate(name: str, strategy, check=lambda x: None) -> None:
    @FAST
    @given(strategy)
    def run(x):
        check(x)

    start = time.perf_counter()
    run()
    seconds = time.perf_counter() - start
    print(f"{name:<58} {N / seconds:9.0f} examples/s  ({seconds:.2f} s for {N})")


def main() -> None:
    rate("lattices(max_obstacles=4)", lattices(max_obstacles=4))
    rate("configurations(hex:2, (1, 4))", configurations(H2, (1, 4)))
    rate("scenarios(lattices(), (1, 4))", scenarios(None, (1, 4)))
    rate("states(hex:2, (1, 6))", states(H2, (1, 6)))
    rate("reachable_states(implicit, hex:2, (1, 4))", reachable_states(RESOLVER, H2, (1, 4)))
    rate("rule_tables()", rule_tables())
    rate("conflicts()", conflicts())
    rate("states + assert_moves_are_edges", states(H2, (1, 6)), lambda p: assert_moves_are_edges(RESOLVER, *p))
    rate("configurations(3) + assert_keeps_separation (whole run)", configurations(H2, 3),
         lambda c: assert_keeps_separation(RESOLVER, Scenario.of(H2, c)))
    rate("configurations(3) + assert_not_worse_than_optimal(1.5)", configurations(H2, 3),
         lambda c: assert_not_worse_than_optimal(RESOLVER, Scenario.of(H2, c), max_ratio=1.5))


if __name__ == "__main__":
    main()
