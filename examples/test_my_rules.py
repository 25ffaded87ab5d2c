"""Property-based tests for a right-of-way rules file: copy this file, point it at yours.

Run it against the paper's default table, or against a rules file of your own::

    python3 -m pytest examples/test_my_rules.py
    AAM_RULES=my-rules.toml python3 -m pytest examples/test_my_rules.py
    AAM_RULES=my-rules.toml AAM_LATTICE=para:5x4 AAM_TRACE_DIR=traces/ python3 -m pytest examples/test_my_rules.py

Environment
-----------
AAM_RULES      rules file (TOML or JSON, the format of ``resolvers.rules``); default: the paper's table
AAM_LATTICE    lattice spec (``hex:R``, ``para:WxH`` or a JSON vertex file); default ``hex:2``
AAM_MAX_N      most aircraft per drawn configuration; default 3 (the paper's table is safe up
               to 3 on hex:2 and loses separation in 130 of 122,415 configurations of 4)
AAM_MAX_RATIO  allowed Σ landing times over the optimum's; default 1.5 (the paper's table
               reaches exactly 1.5 on hex:2 with 3 aircraft, 1.25 with 2)
AAM_EXHAUSTIVE_N  check *every* configuration of up to this many aircraft; default 3
               (on hex:2: 1,050 + 13,840 configurations of 2 and 3, in well under a second)
AAM_EXAMPLES   hypothesis examples per test; default 300
AAM_TRACE_DIR  where failing properties write their counterexample traces

Random examples miss rare faults (a table losing separation in 60 of 13,840
configurations passes hundreds of them), so the suite does two things more: it checks
every configuration of up to AAM_EXHAUSTIVE_N aircraft exhaustively
(``checkers.testing.exhaustive``, failing with the counterexample of fewest aircraft and
steps), and it draws configurations whose nominal paths meet
(``conflicting_configurations``), where the faults are.

The other tests draw inputs with ``checkers.strategies`` and check one ready-made property
of ``checkers.properties``.  When a property fails, hypothesis shrinks the input to a
small counterexample and the failure message ends with the path of an ``aam-trace/1``
trace: ``check-trace PATH`` replays it, ``show-trace PATH`` draws it.
"""

from __future__ import annotations

import os

from hypothesis import Phase, given, settings

from models.lattice import parse_lattice
from models.state import Scenario
from resolvers.implicit import ImplicitResolver
from resolvers.rules import load_rules

from checkers.testing.exhaustive import assert_exhaustively_safe
from checkers.testing.properties import (
    Conflict,
    assert_exactly_one_gives_way,
    assert_keeps_separation,
    assert_moves_are_edges,
    assert_no_livelock_within,
    assert_not_worse_than_optimal,
    assert_safe,
)
from checkers.testing.strategies import configurations, conflicting_configurations, conflicts, reachable_states, states

# -- what is under test ---------------------------------------------------------------
RULES = load_rules(os.environ.get("AAM_RULES"))  # None -> the paper's default table
LATTICE = parse_lattice(os.environ.get("AAM_LATTICE", "hex:2"))
RESOLVER = ImplicitResolver(rules=RULES)
MAX_N = int(os.environ.get("AAM_MAX_N", "3"))
MAX_RATIO = float(os.environ.get("AAM_MAX_RATIO", "1.5"))
EXHAUSTIVE_N = int(os.environ.get("AAM_EXHAUSTIVE_N", "3"))
FUEL = 20

# derandomize: the same examples on every run, so a CI failure reproduces on your laptop;
# database=None: no .hypothesis/ directory next to your rules (derandomized runs do not
# need it to find the failure again).  deadline=None: a long run is not a failure.
# No "explain" phase: the property's own message says what went wrong.
RULE_SETTINGS = settings(
    max_examples=int(os.environ.get("AAM_EXAMPLES", "300")),
    derandomize=True,
    database=None,
    deadline=None,
    phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.target, Phase.shrink),
)

#: Configurations from take-off; drawing N shrinks a failure to the fewest aircraft.
#: (One aircraft alone cannot lose separation: start at two.)
#: A (min, max) pair rather than st.integers: hypothesis then deletes whole aircraft.
CONFIGURATIONS = configurations(LATTICE, (min(2, MAX_N), MAX_N))


#: Configurations whose nominal paths meet: two aircraft at least, each meeting another.
CONFLICTING = conflicting_configurations(LATTICE, (2, max(2, MAX_N)))


# -- every small configuration, exhaustively ---------------------------------------------
def test_every_configuration_of_few_aircraft_is_safe() -> None:
    """Every configuration of 1..AAM_EXHAUSTIVE_N aircraft lands everyone, without a loss.

    Not a sample: all of them, through the explorer.  A failure names how many violate and
    gives the shortest counterexample of the fewest aircraft as a trace.
    """
    reports = assert_exhaustively_safe(RESOLVER, LATTICE, max_n=EXHAUSTIVE_N, fuel=FUEL)
    assert reports, f"no N in 1..{EXHAUSTIVE_N} fits on {LATTICE.spec}: nothing was checked"


# -- the rule table alone ---------------------------------------------------------------
@RULE_SETTINGS
@given(conflicts())
def test_every_pairwise_conflict_has_exactly_one_give_way(conflict: Conflict) -> None:
    """Two aircraft in conflict: one gives way, the other stands on (never both, never neither)."""
    assert_exactly_one_gives_way(RULES, conflict)


# -- one decision, from any state ---------------------------------------------------------
@RULE_SETTINGS
@given(states(LATTICE, (1, MAX_N + 1)))
def test_moves_are_lattice_edges_in_any_state(pair) -> None:
    """Even in states no run reaches, the resolver moves everyone along a lattice edge."""
    scenario, state = pair
    assert_moves_are_edges(RESOLVER, scenario, state)


# -- whole runs from take-off --------------------------------------------------------------
@RULE_SETTINGS
@given(CONFIGURATIONS)
def test_no_loss_of_separation_from_take_off(configuration) -> None:
    """Fly the configuration from t = 0 to the end: no two aircraft ever lose separation."""
    assert_keeps_separation(RESOLVER, Scenario.of(LATTICE, configuration), fuel=FUEL)


@RULE_SETTINGS
@given(CONFLICTING)
def test_conflicting_configurations_are_safe(configuration) -> None:
    """Aircraft whose nominal paths meet: everyone lands within the fuel, no loss of separation."""
    assert_safe(RESOLVER, Scenario.of(LATTICE, configuration), fuel=FUEL)


@RULE_SETTINGS
@given(CONFIGURATIONS)
def test_no_livelock_within_the_fuel(configuration) -> None:
    """No collective state repeats before the fuel runs out (a repeat cycles for ever)."""
    assert_no_livelock_within(RESOLVER, Scenario.of(LATTICE, configuration), steps=FUEL, fuel=FUEL)


@RULE_SETTINGS
@given(reachable_states(RESOLVER, LATTICE, (min(2, MAX_N), MAX_N), fuel=FUEL))
def test_every_reached_state_lands_everyone_in_time(pair) -> None:
    """From any state the rules reach, the rest of the run is safe within the fuel left.

    (The fuel is counted from the drawn state here, so this is weaker than a run from
    take-off for fuel, and as strong for separation.)
    """
    scenario, state = pair
    assert_safe(RESOLVER, scenario, state, fuel=FUEL)


@RULE_SETTINGS
@given(CONFIGURATIONS)
def test_within_a_ratio_of_the_strategic_optimum(configuration) -> None:
    """Safe, and the sum of landing times at most MAX_RATIO × the MIP optimum (SPEC §7).

    The oracle proves each optimum (shortest-path shortcuts first, CBC at worst); an
    optimum it cannot prove within its time limit is skipped, never guessed.
    """
    assert_not_worse_than_optimal(RESOLVER, Scenario.of(LATTICE, configuration), fuel=FUEL, max_ratio=MAX_RATIO)
