"""proofs.terms builds the very terms Z3's public constructors build (they skip only the coercion).

Z3 hash-conses terms: two constructions of one term are one AST (same id), so "the same
encoding" is checked by id, for each builder and for whole symbolic steps built once with
the fast builders and once with ``z3.If``/``z3.And``/``==``/... patched in.
"""

from __future__ import annotations

import pytest
import z3

from models.lattice import Lattice, hex_lattice, parse_lattice
from proofs import encoding, terms
from proofs.encoding import LatticeGeometry, PlaneGeometry, fresh_pos, fresh_state, transition
from resolvers.rules import DEFAULT_RULES

#: hex:2 without its centre: not convex, so the distance is the lattice's table, not the hex norm
RING = Lattice("ring", tuple(c for c in hex_lattice(2).coords if c != (0, 0)))


def test_each_builder_is_the_public_constructor():
    x, y = z3.BitVec("x", 6), z3.BitVec("y", 6)
    i, j = z3.Int("i"), z3.Int("j")
    p, q = z3.Bool("p"), z3.Bool("q")
    pairs = [
        (terms.ite(p, x, y), z3.If(p, x, y)),
        (terms.ite(p, i, j), z3.If(p, i, j)),
        (terms.ite(p, q, p), z3.If(p, q, p)),
        (terms.eq(x, y), x == y),
        (terms.eq(i, z3.IntVal(3)), i == z3.IntVal(3)),  # "3 == i": Python tries the subclass first
        (terms.eq(z3.IntVal(3), i), z3.IntVal(3) == i),
        (terms.conj([p, q, p]), z3.And(p, q, p)),
        (terms.conj([p]), z3.And([p])),
        (terms.disj([p, q]), z3.Or(p, q)),
        (terms.disj([q]), z3.Or([q])),
        (terms.neg(p), z3.Not(p)),
    ]
    for fast, public in pairs:
        assert fast.get_id() == public.get_id(), (fast, public)
        assert type(fast) is type(public), (fast, public)
    assert len(pairs) == 11


def test_an_if_of_two_numbers_is_not_a_number():
    p = z3.Bool("p")
    t = terms.ite(p, z3.BitVecVal(1, 6), z3.BitVecVal(2, 6))
    assert type(t) is z3.BitVecRef and type(terms.ite(p, z3.IntVal(1), z3.IntVal(2))) is z3.ArithRef
    assert not z3.is_bv_value(t)


def test_a_sort_mismatch_is_refused_not_coerced():
    p = z3.Bool("p")
    with pytest.raises(z3.Z3Exception):
        terms.ite(p, z3.BitVec("x", 6), z3.BitVec("y", 7))
    with pytest.raises(z3.Z3Exception):
        terms.eq(z3.BitVec("x", 6), z3.Int("i"))
    with pytest.raises(z3.Z3Exception):
        terms.conj([p, z3.Int("i")])


def _public(monkeypatch) -> None:
    """Make the encoding build with Z3's public, coercing constructors."""
    assert set(terms.PUBLIC) == set(terms.__all__) - {"PUBLIC"}  # every builder has its stand-in
    for name, constructor in terms.PUBLIC.items():
        monkeypatch.setattr(encoding, name, constructor)


def _step_terms(geometry, rules, n: int) -> list[z3.ExprRef]:
    dests = [fresh_pos(geometry.sort, f"d{k}") for k in range(n)]
    step = transition(geometry, rules, fresh_state("s", dests))
    return [*step.decision.moves, *step.decision.give_way, *step.landed, *step.invalid,
            *step.vertex_loss.values(), *step.edge_loss.values(), *(c for p in step.arrived for c in p)]


NO_FOLLOWING = DEFAULT_RULES.with_(following="give_way", name="no-following")
HOLDS = DEFAULT_RULES.with_(hold="give_way", name="holds")
GEOMETRIES = {"hex:2": lambda: LatticeGeometry(parse_lattice("hex:2")), "plane": PlaneGeometry,
              "ring": lambda: LatticeGeometry(RING)}


# The ring's distance is an If chain over every pair of vertices: two aircraft are enough there.
@pytest.mark.parametrize(("geometry", "rules", "n"), [
    ("hex:2", DEFAULT_RULES, 3), ("hex:2", NO_FOLLOWING, 3), ("hex:2", HOLDS, 3), ("plane", DEFAULT_RULES, 4),
    ("plane", HOLDS, 3), ("ring", DEFAULT_RULES, 2), ("ring", NO_FOLLOWING, 2)],
    ids=lambda v: getattr(v, "name", str(v)))
def test_whole_steps_are_the_same_terms(monkeypatch, geometry, rules, n):
    geo = GEOMETRIES[geometry]
    fast = _step_terms(geo(), rules, n)
    with monkeypatch.context() as m:
        _public(m)
        public = _step_terms(geo(), rules, n)
    # moves, give-way flags, landings, invalid flags, 2 coordinates each, 2 losses per pair
    assert len(fast) == len(public) == 6 * n + n * (n - 1)
    # both lists are alive, so equal ids are one term (an id is reused only once its term is freed)
    assert [t.get_id() for t in fast] == [t.get_id() for t in public]
