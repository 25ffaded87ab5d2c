"""Holds (SPEC §11) in the collaborative round (``--holds``) and the strategic MIP (waiting arcs).

The round with holds is checked against brute force over every joint move (hold the last
option of each aircraft, its resources its own vertex and no edge); the MIP's optimum with
holds is a lower bound of every holding resolver's flown times.
"""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings

from models.dynamics import LOSS_OF_SEPARATION, SAFE, simulate
from models.lattice import hex_lattice
from models.state import HOLD, Scenario
from models.traffic import ConfigurationSpace
from resolvers.collaborative import CollaborativeGreedyResolver, CollaborativeResolver, collaborative_decision
from resolvers.implicit import ImplicitResolver
from resolvers.registry import make_resolver
from resolvers.rules import DEFAULT_RULES

from checkers.testing.strategies import lattices, states
from tests.test_collaborative import _brute_force, _collide

HEX2 = hex_lattice(2)
N2 = ConfigurationSpace(HEX2, 2)
N4 = ConfigurationSpace(HEX2, 4)


def _brute_force_with_holds(scenario, state):
    """The lexicographically least conflict-free ranks when each aircraft may also hold last."""
    air, opts, _ = _brute_force(scenario, state)
    opts = {k: [*o, (HOLD, state.positions[k])] for k, o in opts.items()}
    best = None
    for ranks in itertools.product(*(range(len(opts[k])) for k in air)):
        targets = {k: opts[k][r][1] for k, r in zip(air, ranks)}
        if any(_collide(state.positions[i], targets[i], state.positions[j], targets[j])
               for i, j in itertools.combinations(air, 2)):
            continue
        if best is None or ranks < best:
            best = ranks
    return air, opts, best


@settings(max_examples=200, deadline=None)
@given(states(lattices(max_radius=2, max_side=4, max_obstacles=3, min_len=1), (1, 5), any_priorities=True))
def test_round_with_holds_equals_brute_force(drawn):
    scenario, state = drawn
    air, opts, best = _brute_force_with_holds(scenario, state)
    # Holding everyone is always conflict-free: a joint move exists, no fallback.
    assert best is not None
    dec = collaborative_decision(scenario, state, holds=True)
    assert not dec.fallback and dec.conflict_free
    assert tuple(dec.ranks[k] for k in air) == best
    assert dec.moves == tuple(opts[k][dec.ranks[k]][0] if k in air else None for k in range(scenario.n))


def test_holds_cure_the_cornered_greedy_round():
    # N = 4, configuration 48960: the round without backtracking loses separation (the
    # lowest priority cornered, SPEC §6); with holds the cornered aircraft holds instead.
    sc = Scenario.of(HEX2, N4.unrank(48960))
    plain = simulate(sc, CollaborativeGreedyResolver().policy(sc), fuel=20)
    assert plain.outcome == LOSS_OF_SEPARATION
    policy = CollaborativeGreedyResolver(holds=True).policy(sc)
    held = simulate(sc, policy, fuel=20)
    assert held.outcome == SAFE and sum(held.flown) == 18
    holds = [(t, k) for t, s in enumerate(held.states[:-1]) for k, m in enumerate(policy(s)) if m == HOLD]
    assert holds, "the cure is a hold"


def test_collaborative_holds_option_round_trips_through_the_registry():
    r = make_resolver("collaborative", holds=True)
    assert r.holds and r.options() == {"holds": True} and CollaborativeResolver().options() == {}
    from models.errors import ResolverError

    with pytest.raises(ResolverError, match="does not take the option 'holds'"):
        make_resolver("implicit", holds=True)


def test_holds_flag_errors_are_one_line_exit_2(capsys):
    from checkers.cli.check_safety import main

    assert main(["--n", "2", "--holds"]) == 2
    err = capsys.readouterr().err
    assert "--holds is for the collaborative, collaborative-greedy, strategic resolvers, not 'implicit'" in err
    assert 'hold = "fallback"' in err and len(err.strip().splitlines()) == 1


def test_check_safety_collaborative_holds_n2(capsys):
    import json

    from checkers.cli.check_safety import main

    assert main(["--n", "2", "--resolver", "collaborative", "--holds", "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # at N = 2 no round needs a hold: the figures of the round without holds
    assert doc["outcomes"]["safe"] == 1050 and round(doc["inefficiency"], 4) == 1.0250


def test_kernel_refuses_collaborative_holds():
    pytest.importorskip("numba")
    from checkers.explore import kernel

    why = kernel.refuses(resolver=CollaborativeResolver(holds=True), lattice=HEX2, n=3)
    assert why is not None and "{holds}" in why  # an option in braces: a command prints its flag
    from checkers.cli import FLAGS
    from checkers.vocabulary import spell

    assert "with --holds (SPEC §11) is not compiled" in spell(why, FLAGS)
    assert kernel.refuses(resolver=CollaborativeResolver(), lattice=HEX2, n=3) is None


# -- the strategic MIP with waiting arcs ------------------------------------------------
pulp = pytest.importorskip("pulp")


def test_plan_moves_fly_a_waiting_step_as_a_hold():
    from models.traffic import Configuration, FlightPlan
    from resolvers.plans import Plan, plan_is_valid, plan_moves

    c = HEX2.coords.index
    wait = (c((0, 0)), c((0, 0)), c((1, 0)), c((2, 0)))  # wait one step, then two edges East
    move = (c((0, -2)), c((1, -2)), c((2, -2)), c((2, -1)))  # the other flies on meanwhile
    conf = Configuration((FlightPlan(wait[0], wait[-1]), FlightPlan(move[0], move[-1])))
    plan = Plan((wait, move))
    assert not plan_is_valid(HEX2, conf, plan) and plan_is_valid(HEX2, conf, plan, holds=True)
    assert list(plan_moves(HEX2, plan).values()) == [(HOLD, 0), (0, 0), (0, 1)]


def test_waiting_arcs_are_in_the_model_and_never_raise_the_optimum():
    from resolvers.mip import OPTIMAL, solve_mip
    from resolvers.strategic import strategic_optimum

    space = ConfigurationSpace(HEX2, 3)
    checked = 0
    for i in (7532, 9170, 12656):  # N = 3 configurations the shortcuts leave to the MIP
        conf = space.unrank(i)
        plain = strategic_optimum(HEX2, conf, fuel=20)
        held = strategic_optimum(HEX2, conf, fuel=20, holds=True)
        assert plain.method == "mip" and held.total <= plain.total
        a = solve_mip(HEX2, conf, horizons=[8] * 3)
        b = solve_mip(HEX2, conf, horizons=[8] * 3, holds=True)
        assert a.status == b.status == OPTIMAL and b.variables > a.variables and b.total <= a.total
        checked += 1
    assert checked == 3


def test_the_oracle_with_holds_is_a_lower_bound_of_the_holding_resolvers_on_n2():
    from resolvers.strategic import strategic_optimum

    resolvers = [ImplicitResolver(rules=DEFAULT_RULES.with_(hold=h)) for h in ("fallback", "give_way")]
    resolvers += [CollaborativeResolver(holds=True), CollaborativeGreedyResolver(holds=True)]
    compared = 0
    for conf in N2:
        opt = strategic_optimum(HEX2, conf, fuel=20, holds=True)
        sc = Scenario.of(HEX2, conf)
        for r in resolvers:
            run = simulate(sc, r.policy(sc), fuel=20, margins=False)
            assert run.outcome == SAFE and opt.total <= sum(run.flown), (conf.index, r)
            compared += 1
    assert compared == 4 * 1050


def test_strategic_resolver_with_holds_flies_its_plans():
    r = make_resolver("strategic", fuel=20, holds=True)
    assert r.options()["holds"] is True
    for i in range(0, len(N2), 150):
        sc = Scenario.of(HEX2, N2.unrank(i))
        run = simulate(sc, r.policy(sc), fuel=20)
        assert run.outcome == SAFE


def test_check_safety_oracle_uses_waiting_arcs_for_a_holding_resolver(tmp_path, capsys):
    import json

    from checkers.campaigns.oracle import may_hold
    from checkers.cli.check_safety import main

    assert may_hold(ImplicitResolver(rules=DEFAULT_RULES.with_(hold="give_way")))
    assert may_hold(CollaborativeResolver(holds=True)) and not may_hold(ImplicitResolver())
    rules = tmp_path / "gw.toml"
    rules.write_text('hold = "give_way"\n')
    assert main(["--n", "2", "--rules", str(rules), "--oracle", "--json", "--no-progress"]) == 0
    doc = json.loads(capsys.readouterr().out)
    oracle = doc["oracle"]
    assert doc["outcomes"]["safe"] == 1050 and oracle["statuses"]["optimal"] == 1050
    assert oracle["errors"] == [] and oracle["gap_max"] == 3 and oracle["at_optimum"] == 756
