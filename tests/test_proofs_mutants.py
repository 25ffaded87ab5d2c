"""Seeded rule mutants: each is caught by prove-pairwise or by the N = 3 explorer, while
the default table is proved pairwise and has no violation at N = 3.

Which check catches which mutant is itself a finding (docs/proofs.md): the pairwise
theorem only sees the table's symmetry; mutants of the manoeuvre (turn direction,
re-choice list) keep two aircraft safe and fail only with a third aircraft.
"""

import pytest

from models.dynamics import LOSS_OF_SEPARATION, SAFE
from models.lattice import parse_lattice
from models.traffic import ConfigurationSpace
from proofs.pairwise import COUNTEREXAMPLE, PROVED, counterexample_run, prove_pairwise, trace_lattice
from resolvers.implicit import ImplicitResolver
from resolvers.rules import DEFAULT_RULES, GIVE_WAY, STAND_ON

from .helpers import every_outcome

HEX2 = parse_lattice("hex:2")


def _angle(angle: int, action: str, name: str):
    return DEFAULT_RULES.with_(
        actions=tuple((a, action if a == angle else act) for a, act in DEFAULT_RULES.actions), name=name
    )


#: name -> (mutant, obligations refuted by prove-pairwise on hex:2 and on the plane)
PAIRWISE_MUTANTS = {
    "120-stands-on": (_angle(120, STAND_ON, "120-stands-on"), {"separation", "give_way"}),
    "60-stands-on": (_angle(60, STAND_ON, "60-stands-on"), {"separation", "give_way"}),
    "240-gives-way": (_angle(240, GIVE_WAY, "240-gives-way"), {"give_way"}),
    "head-on-east-gives-way": (DEFAULT_RULES.with_(head_on_give_way=frozenset({0, 3, 4, 5}), name="east"), {"give_way"}),
    "head-on-west-stands-on": (DEFAULT_RULES.with_(head_on_give_way=frozenset({4, 5}), name="west"), {"separation", "give_way"}),
    "head-on-by-last-heading": (DEFAULT_RULES.with_(head_on_reference="heading", name="heading"), {"separation", "give_way"}),
}

#: name -> (mutant, number of N = 3 configurations of hex:2 that lose separation)
# regression pin: 132 and 703 are counts this program measured, not derived independently
EXPLORER_MUTANTS = {
    "give-way-turns-left": (DEFAULT_RULES.with_(give_way_turn=1, name="left"), 132),
    "no-re-choice": (DEFAULT_RULES.with_(rechoice=(), name="no-rechoice"), 703),
}


def test_the_default_table_is_proved_pairwise_and_safe_at_n3():
    for lattice in (HEX2, None):
        assert prove_pairwise(lattice=lattice, rules=DEFAULT_RULES, timeout=60).status == PROVED
    assert _n3_losses(DEFAULT_RULES) == 0


@pytest.mark.parametrize("name", sorted(PAIRWISE_MUTANTS))
@pytest.mark.parametrize("lattice", [HEX2, None], ids=["hex2", "plane"])
def test_prove_pairwise_refutes_table_mutants(name, lattice):
    rules, refuted = PAIRWISE_MUTANTS[name]
    result = prove_pairwise(lattice=lattice, rules=rules, timeout=60)
    assert result.status == COUNTEREXAMPLE
    assert {o.name for o in result.obligations if o.status == COUNTEREXAMPLE} == refuted
    sep = result.obligations[0]
    if sep.status == COUNTEREXAMPLE:  # the simulator loses separation from that state too
        lat = lattice if lattice is not None else trace_lattice(sep.counterexample)
        run = counterexample_run(sep.counterexample, lattice=lat, rules=rules)
        assert run.los is not None and run.los.t == 1


def _n3_losses(rules) -> int:
    """How many of hex:2's 13,840 N = 3 configurations lose separation under ``rules``
    (the compiled explorer over all of them, the simulator again on a sample)."""
    outcomes = every_outcome(ConfigurationSpace(HEX2, 3), ImplicitResolver(rules=rules))
    assert outcomes[SAFE] + outcomes[LOSS_OF_SEPARATION] == 13840
    return outcomes[LOSS_OF_SEPARATION]


@pytest.mark.parametrize("name", sorted(EXPLORER_MUTANTS))
def test_manoeuvre_mutants_survive_the_pairwise_proof_but_not_the_n3_explorer(name):
    rules, losses = EXPLORER_MUTANTS[name]
    assert prove_pairwise(lattice=HEX2, rules=rules, timeout=60).status == PROVED
    assert _n3_losses(rules) == losses


def test_reversed_re_choice_order_survives_n3_and_is_caught_at_n4_by_bmc():
    # With two aircraft the re-choice is never reached, and at N = 3 on hex:2 no run
    # tells the two orders apart.  At N = 4 the mutant loses separation in 224
    # configurations against the default's 130, the first being 1820, which the default
    # flies safely: BMC on that configuration tells them apart.
    from proofs.bmc import bmc_configurations

    rules = DEFAULT_RULES.with_(rechoice=tuple(reversed(DEFAULT_RULES.rechoice)), name="reversed")
    assert prove_pairwise(lattice=HEX2, rules=rules, timeout=60).status == PROVED
    assert _n3_losses(rules) == 0
    conf = ConfigurationSpace(HEX2, 4).unrank(1820)
    # Depth 6 covers the default's whole run (everyone has landed at t = 5: checked below);
    # the mutant loses separation at t = 3. (Depth 20 cost ~20 s for the same answer.)
    [(_, mutant, _)] = bmc_configurations(lattice=HEX2, rules=rules, configurations=[conf], depth=6)
    [(_, default, _)] = bmc_configurations(lattice=HEX2, rules=DEFAULT_RULES, configurations=[conf], depth=6)
    assert mutant is not None and mutant.kind == LOSS_OF_SEPARATION and mutant.t == 3
    from models.dynamics import simulate
    from models.state import Scenario

    scenario = Scenario.of(HEX2, conf)
    run = simulate(scenario, ImplicitResolver().policy(scenario), fuel=20)
    assert run.outcome == SAFE and run.end_t == 5
    assert default is None


def test_changed_fallback_order_is_invisible_to_the_plane_proof_and_at_n3():
    # The fallback list is reached only when the give-way move leaves the lattice: never
    # on the plane, so prove-step --n 3 --unbounded proves the mutant too (it cannot refute
    # it), and on hex:2 at N = 3 no run tells the orders apart. Measured (docs/proofs.md):
    # at N = 4 on hex:2 the mutant loses separation in 79 configurations, the default in
    # 130 (both first at 7961) — only enumeration tells them apart.
    from proofs.step import PROVED as STEP_PROVED
    from proofs.step import prove_step

    rules = DEFAULT_RULES.with_(fallback=tuple(reversed(DEFAULT_RULES.fallback)), name="reversed-fallback")
    assert rules.fallback != DEFAULT_RULES.fallback
    assert prove_step(lattice=None, rules=rules, n=3, timeout=300).status == STEP_PROVED
    assert _n3_losses(rules) == 0
