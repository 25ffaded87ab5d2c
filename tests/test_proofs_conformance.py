"""The SMT transition relation agrees with the Python step (models.dynamics + resolvers.implicit).

Exhaustive on every 2-aircraft state of hex:2, in two factors that cover all of them:
navigation on every ``(p, h, dest)`` (2,052 triples), and the decision plus step on every
pair of positions and nominal directions (the implicit decision reads a destination
only through ``nav``, and the default table reads no heading).  Hypothesis-drawn 2-, 3-
and 4-aircraft states, under drawn rule tables, check the whole step at once.
"""

import itertools

import z3
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.dynamics import step
from models.lattice import NO_VERTEX, parse_lattice
from models.navigation import nav_table
from models.state import Scenario, State
from models.traffic import Configuration, FlightPlan
from proofs.concrete import concrete_state, evaluate_step
from proofs.encoding import LatticeGeometry, fresh_pos, fresh_state, nav, num, transition, value_of, var
from resolvers.implicit import implicit_decision
from resolvers.rules import DEFAULT_RULES

from checkers.testing.strategies import rule_tables, states

HEX2 = parse_lattice("hex:2")
GEOMETRY = LatticeGeometry(HEX2)
SORT = GEOMETRY.sort


def _sub(term, pairs):
    return value_of(z3.simplify(z3.substitute(term, *pairs)))


def test_navigation_agrees_on_every_position_heading_and_destination():
    p, d, h = fresh_pos(SORT, "p"), fresh_pos(SORT, "d"), var(SORT, "h")
    term = nav(GEOMETRY, p, h, d)
    table, V = nav_table(HEX2), HEX2.size
    checked = 0
    for pv, dv, hv in itertools.product(range(V), range(V), range(6)):
        if pv == dv:
            continue
        (pq, pr), (dq, dr) = HEX2.coords[pv], HEX2.coords[dv]
        pairs = [(p.q, num(SORT, pq)), (p.r, num(SORT, pr)), (d.q, num(SORT, dq)), (d.r, num(SORT, dr)), (h, num(SORT, hv))]
        assert _sub(term, pairs) == table[(pv * 6 + hv) * V + dv], (pv, hv, dv)
        checked += 1
    assert checked == 19 * 18 * 6


def _symbolic_pair_step():
    dests = (fresh_pos(SORT, "d0"), fresh_pos(SORT, "d1"))
    state = fresh_state("s", dests, airborne=True)
    nominal = (var(SORT, "a0"), var(SORT, "a1"))
    return state, nominal, transition(GEOMETRY, DEFAULT_RULES, state, nominal=nominal)


def test_decision_and_step_agree_on_every_pair_of_positions_and_nominal_directions():
    state, nominal, sym = _symbolic_pair_step()
    nbrs = HEX2.neighbours
    outputs = [*sym.decision.moves, *sym.vertex_loss.values(), *sym.edge_loss.values()]
    # One term holding every output, so each state costs one substitute + simplify.
    packed = z3.Concat(*[z3.If(o, z3.BitVecVal(1, SORT.size()), z3.BitVecVal(0, SORT.size())) if z3.is_bool(o) else o for o in outputs])
    width = SORT.size()
    moves_seen, cases = set(), 0
    for p0, p1 in itertools.permutations(range(HEX2.size), 2):
        for a0, a1 in itertools.product(range(6), repeat=2):
            t0, t1 = nbrs[p0 * 6 + a0], nbrs[p1 * 6 + a1]
            if NO_VERTEX in (t0, t1):
                continue  # a nominal move is always a lattice edge
            # Heading = nominal and destination one edge ahead make nav return a exactly.
            scenario = Scenario.of(HEX2, Configuration((FlightPlan(p0, t0), FlightPlan(p1, t1))), (0, 1))
            py_state = State((p0, p1), (a0, a1))
            decision = implicit_decision(scenario, py_state, DEFAULT_RULES)
            assert decision.nominal == (a0, a1)
            result = step(scenario, py_state, decision.moves, 0)
            pairs = []
            for k, (p, t, a) in enumerate(((p0, t0, a0), (p1, t1, a1))):
                pq, pr = HEX2.coords[p]
                tq, tr = HEX2.coords[t]
                pairs += [(state.positions[k].q, num(SORT, pq)), (state.positions[k].r, num(SORT, pr)),
                          (state.headings[k], num(SORT, a)), (nominal[k], num(SORT, a)),
                          (state.dests[k].q, num(SORT, tq)), (state.dests[k].r, num(SORT, tr))]
            value = z3.simplify(z3.substitute(packed, *pairs)).as_long()
            fields = [(value >> (width * (len(outputs) - 1 - i))) & ((1 << width) - 1) for i in range(len(outputs))]
            smt_moves = tuple(fields[:2])
            smt_vertex, smt_edge = fields[2], fields[3]
            assert smt_moves == decision.moves, (p0, a0, p1, a1)
            py_kinds = {los.kind for los in result.losses}
            assert (smt_vertex == 1) == ("vertex" in py_kinds) and (smt_edge == 1) == ("edge" in py_kinds)
            moves_seen.add(decision.moves != decision.nominal)
            cases += 1
    # 84 directed edges, degrees 6 (7 vertices), 4 (6), 3 (6): 84² − Σ deg² = 7056 − 402.
    assert cases == 6_654
    assert moves_seen == {True, False}  # conflicts were resolved, not only free flights


def _compare(scenario, state, rules):
    sym = transition(LatticeGeometry(scenario.lattice), rules, concrete_state(scenario, state), priorities=scenario.priorities)
    smt = evaluate_step(sym, [p is not None for p in state.positions])
    decision = implicit_decision(scenario, state, rules)
    assert smt.nominal == decision.nominal
    assert smt.give_way == decision.give_way
    assert smt.first_order == decision.first_order
    assert smt.moves == decision.moves
    assert smt.invalid == ()
    result = step(scenario, state, decision.moves, 0)
    lat = scenario.lattice
    assert smt.arrived == tuple(None if v is None else lat.coords[v] for v in result.arrived)
    assert smt.landed == result.landed
    assert smt.losses == tuple((x.aircraft[0], x.aircraft[1], x.kind) for x in result.losses)


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(drawn=states(HEX2, n=st.integers(2, 4), any_priorities=True))
def test_whole_step_agrees_on_drawn_2_to_4_aircraft_states(drawn):
    scenario, state = drawn
    _compare(scenario, state, DEFAULT_RULES)


@SETTINGS
@given(drawn=states(HEX2, n=st.integers(3, 4)), rules=rule_tables())
def test_whole_step_agrees_under_drawn_rule_tables(drawn, rules):
    scenario, state = drawn
    _compare(scenario, state, rules)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(drawn=states(None, n=st.integers(2, 4)), rules=rule_tables())
def test_whole_step_agrees_on_drawn_lattices(drawn, rules):
    scenario, state = drawn
    _compare(scenario, state, rules)


def test_whole_step_agrees_with_no_following_on_run_states():
    # The "no following" option (SPEC §5) in the Z3 encoding against the Python resolver,
    # on every state of the runs of a spread of N = 3 configurations (following occurs).
    from models.dynamics import simulate
    from models.traffic import ConfigurationSpace
    from resolvers.implicit import ImplicitResolver

    rules = DEFAULT_RULES.with_(following="give_way", name="no-following")
    space = ConfigurationSpace(HEX2, 3, min_len=4)
    states_checked = followings = 0
    for index in range(0, len(space), 1384):
        scenario = Scenario.of(HEX2, space.unrank(index))
        run = simulate(scenario, ImplicitResolver(rules=rules).policy(scenario), fuel=20)
        for state in run.states[:-1]:
            _compare(scenario, state, rules)
            followings += bool(implicit_decision(scenario, state, rules).followings)
            states_checked += 1
    assert (states_checked, followings) == (58, 10)
