"""Z3 terms for the lattice world and the implicit rules (SPEC §1, §3, §4, §5).

One symbolic transition relation, built from the same data the Python resolver reads:

* positions are pairs of integer terms ``(q, r)`` (axial coordinates) in every geometry;
  a :class:`Geometry` says which points exist (:class:`LatticeGeometry`, a finite lattice
  of :mod:`models.lattice`; :class:`PlaneGeometry`, the unbounded plane) and what the
  distance is;
* navigation (SPEC §4) is ``D*`` computed from that distance, with the turn preference
  taken from :func:`models.navigation.turn_key`; the heading at ``t = 0`` is read from
  :func:`models.navigation.initial_table` (only bounded models need it);
* the right-of-way decision (SPEC §5) reads a :class:`resolvers.rules.RightOfWay`:
  its per-angle actions, head-on heading set and reference, give-way turn, re-choice and
  fallback lists — so a mutant of any of those fields is encoded too;
* one synchronous step (SPEC §3) with landing and the vertex / swap separation predicates.

Directions are integer terms in ``0..5``; rotations and offsets are small ``If`` chains
over the six values rather than ``mod`` so that every term stays linear.  Everything is
built once per (geometry, rules, N) and is :math:`O(N^2)` terms per step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Iterable, NamedTuple, Sequence

import z3

from models.errors import RulesError
from models.lattice import DIRECTIONS, Lattice
from models.navigation import initial_table, turn_key
from models.state import HOLD
from resolvers.rules import FOLLOW_GIVE_WAY, GIVE_WAY, HEAD_ON, RightOfWay

from .terms import conj, disj, eq, ite, neg

__all__ = [
    "Pos",
    "Geometry",
    "PlaneGeometry",
    "LatticeGeometry",
    "SymState",
    "SymDecision",
    "SymStep",
    "reach",
    "require_no_holds",
    "num",
    "var",
    "value_of",
    "fresh_pos",
    "const_pos",
    "select",
    "rotate",
    "neighbour",
    "same",
    "hex_norm",
    "nav",
    "gives_way",
    "decide",
    "transition",
    "fresh_state",
    "initial_plan_constraint",
]


class Pos(NamedTuple):
    """A symbolic point ``(q, r)`` in axial coordinates."""

    q: z3.ArithRef
    r: z3.ArithRef


def num(sort: z3.SortRef, value: int) -> z3.ExprRef:
    """The constant ``value`` in ``sort`` (integers, or signed bit-vectors)."""
    if isinstance(sort, z3.BitVecSortRef):
        return _constant(sort.size(), value, sort.ctx)
    return _constant(None, value, sort.ctx)


@functools.lru_cache(maxsize=1 << 14)
def _constant(size: int | None, value: int, ctx: z3.Context) -> z3.ExprRef:
    # Z3 shares equal terms anyway (hash-consing): a cached constant is the same term, built
    # once.  The encodings ask for the same few small constants over a thousand times per
    # concrete step; building them once took 14 % off building such a step.
    return z3.IntVal(value, ctx) if size is None else z3.BitVecVal(value, size, ctx)


def var(sort: z3.SortRef, name: str) -> z3.ExprRef:
    return z3.BitVec(name, sort.size()) if isinstance(sort, z3.BitVecSortRef) else z3.Int(name)


def value_of(term: z3.ExprRef) -> int:
    """The integer a constant term stands for (bit-vectors are read as signed)."""
    return term.as_signed_long() if z3.is_bv_value(term) else term.as_long()


def select(index: z3.ExprRef, values: Sequence) -> z3.ExprRef:
    """``values[index]`` for a term ``index`` known to lie in ``0..len(values)-1``.

    An ``If`` chain (the last value is the default), :math:`O(len(values))` terms;
    plain integers become constants of ``index``'s sort.
    """
    sort = index.sort()
    size, ctx = (sort.size() if isinstance(sort, z3.BitVecSortRef) else None), sort.ctx

    def term(v):
        return v if isinstance(v, z3.ExprRef) else _constant(size, v, ctx)

    out = term(values[-1])
    for i in range(len(values) - 2, -1, -1):
        out = ite(eq(index, _constant(size, i, ctx)), term(values[i]), out)
    return out


def rotate(d: z3.ArithRef, steps: int) -> z3.ArithRef:
    """Direction ``d`` turned by ``steps`` × 60° (positive left), without ``mod``."""
    return select(d, [(v + steps) % 6 for v in range(6)])


def neighbour(p: Pos, d: z3.ArithRef | int) -> Pos:
    """The point one edge from ``p`` in direction ``d`` (a term or a concrete index)."""
    if isinstance(d, int):
        dq, dr = DIRECTIONS[d]
        return Pos(p.q + dq, p.r + dr)
    return Pos(p.q + select(d, [o[0] for o in DIRECTIONS]), p.r + select(d, [o[1] for o in DIRECTIONS]))


def reach(p: Pos, d: z3.ArithRef) -> Pos:
    """Where move ``d`` takes an aircraft at ``p``: :func:`neighbour`, or ``p`` itself for a hold
    (:data:`models.state.HOLD`, SPEC §11).  Used only for rules with holds, so that the
    encodings of the others are unchanged."""
    n = neighbour(p, d)
    held = eq(d, num(d.sort(), HOLD))
    return Pos(ite(held, p.q, n.q), ite(held, p.r, n.r))


def same(a: Pos, b: Pos) -> z3.BoolRef:
    return conj([eq(a.q, b.q), eq(a.r, b.r)])


def _abs(x: z3.ArithRef) -> z3.ArithRef:
    return ite(x >= 0, x, -x)


def _max(*xs: z3.ArithRef) -> z3.ArithRef:
    out = xs[0]
    for x in xs[1:]:
        out = ite(x > out, x, out)
    return out


def hex_norm(dq: z3.ArithRef, dr: z3.ArithRef) -> z3.ArithRef:
    """Hex distance of an axial offset: ``max(|dq|, |dr|, |dq + dr|)``."""
    return _max(_abs(dq), _abs(dr), _abs(dq + dr))


class Geometry:
    """Which points exist, how far apart they are, and the sort of coordinates.

    Every coordinate and direction term of one encoding has the geometry's ``sort``:
    mathematical integers on the plane, signed bit-vectors wide enough for every sum
    the encoding forms on a finite lattice (bit-blasted, this is far faster for Z3).
    """

    name: str = "abstract"
    sort: z3.SortRef = z3.IntSort()

    def inside(self, p: Pos) -> z3.BoolRef:  # pragma: no cover - interface
        raise NotImplementedError

    def dist(self, a: Pos, b: Pos) -> z3.ArithRef:  # pragma: no cover - interface
        raise NotImplementedError


class PlaneGeometry(Geometry):
    """The unbounded triangular lattice ``Z²``: every point exists, hex distance."""

    name = "unbounded plane"

    def inside(self, p: Pos) -> z3.BoolRef:
        return z3.BoolVal(True)

    def dist(self, a: Pos, b: Pos) -> z3.ArithRef:
        return hex_norm(b.q - a.q, b.r - a.r)


class LatticeGeometry(Geometry):
    """A finite lattice of :mod:`models.lattice`: its vertices, its graph distance.

    Membership is a disjunction of row intervals (one per maximal run of ``q`` in a row).
    When the graph distance equals the hex distance for every pair (convex shapes such as
    ``hex:R`` and ``para:WxH``) the distance is the symbolic hex norm; otherwise (holes,
    concave shapes) it is a lookup in the lattice's own distance table, :math:`O(V^2)`.
    """

    def __init__(self, lattice: Lattice) -> None:
        self.lattice = lattice
        self.name = lattice.spec
        # Coordinates of vertices and their neighbours are within ±(M+1); hex norms of
        # differences stay below 4(M+1) in magnitude.
        bound = 4 * (max(max(abs(q), abs(r)) for q, r in lattice.coords) + 1) + 1
        self.sort = z3.BitVecSort(bound.bit_length() + 1)
        rows: dict[int, list[int]] = {}
        for q, r in lattice.coords:
            rows.setdefault(r, []).append(q)
        self._runs: list[tuple[int, int, int]] = []  # (r, q_lo, q_hi)
        for r, qs in sorted(rows.items()):
            qs.sort()
            lo = prev = qs[0]
            for q in qs[1:]:
                if q != prev + 1:
                    self._runs.append((r, lo, prev))
                    lo = q
                prev = q
            self._runs.append((r, lo, prev))
        #: inside(p) per point already asked (term ids -> (point, formula)): an encoding asks
        #: about the same neighbour points many times
        self._inside: dict[tuple[int, int], tuple[Pos, z3.BoolRef]] = {}
        V = lattice.size
        self.convex = all(
            lattice.distances[u * V + v] == _hex_int(lattice.coords[u], lattice.coords[v])
            for u in range(V)
            for v in range(V)
        )

    def inside(self, p: Pos) -> z3.BoolRef:
        key = (p.q.get_id(), p.r.get_id())
        hit = self._inside.get(key)
        if hit is None:
            c = functools.partial(num, self.sort)
            # the point is kept with its term: an id is unique only while its term lives
            hit = self._inside[key] = (p, disj([conj([eq(p.r, c(r)), p.q >= c(lo), p.q <= c(hi)])
                                                for r, lo, hi in self._runs]))
        return hit[1]

    def dist(self, a: Pos, b: Pos) -> z3.ArithRef:
        if self.convex:
            return hex_norm(b.q - a.q, b.r - a.r)
        lat = self.lattice
        V = lat.size
        # Outside points never reach here through D* (it is guarded by inside), so the
        # chain's default value is irrelevant.
        out = num(self.sort, 0)
        for u in range(V - 1, -1, -1):
            row = num(self.sort, 0)
            for v in range(V - 1, -1, -1):
                row = ite(same(b, const_pos(lat.coords[v], self.sort)), num(self.sort, lat.distances[u * V + v]), row)
            out = ite(same(a, const_pos(lat.coords[u], self.sort)), row, out)
        return out


def _hex_int(a: tuple[int, int], b: tuple[int, int]) -> int:
    dq, dr = b[0] - a[0], b[1] - a[1]
    return max(abs(dq), abs(dr), abs(dq + dr))


def const_pos(c: tuple[int, int], sort: z3.SortRef) -> Pos:
    return Pos(num(sort, c[0]), num(sort, c[1]))


# -- navigation (SPEC §4) -------------------------------------------------------------

#: For each heading, the six directions in nav's order of preference (keep, then the
#: smallest turn, right before left) — read from the Python definition, not retyped.
_PREFERENCE = tuple(tuple(sorted(range(6), key=lambda d, h=h: turn_key(h, d))) for h in range(6))


def nav(geometry: Geometry, p: Pos, h: z3.ArithRef, dest: Pos) -> z3.ArithRef:
    """``nav(p, h, dest)`` for an aircraft with a heading (rule 2 of SPEC §4).

    Meaningful when ``p ≠ dest`` (then ``D*`` is never empty on a connected lattice).
    """
    here = geometry.dist(p, dest)
    closer = []
    for d in range(6):
        w = neighbour(p, d)
        closer.append(conj([geometry.inside(w), eq(geometry.dist(w, dest), here - 1)]))
    per_heading = []
    sort = h.sort()
    for order in _PREFERENCE:
        out = num(sort, order[-1])
        for d in reversed(order[:-1]):
            out = ite(closer[d], num(sort, d), out)
        per_heading.append(out)
    return select(h, per_heading)


def initial_plan_constraint(
    lattice: Lattice, plans: Iterable, origin: Pos, dest: Pos, heading: z3.ArithRef
) -> z3.BoolRef:
    """``(origin, dest)`` is one of ``plans`` and ``heading`` its first nominal move.

    The first move comes from :func:`models.navigation.initial_table` (the bearing rule
    with its exact ties), so the SMT initial states are exactly the simulator's.
    """
    init = initial_table(lattice)
    V = lattice.size
    cases = []
    for plan in plans:
        o, d = lattice.coords[plan.origin], lattice.coords[plan.destination]
        cases.append(
            z3.And(
                origin.q == o[0], origin.r == o[1], dest.q == d[0], dest.r == d[1],
                heading == init[plan.origin * V + plan.destination],
            )
        )
    return z3.Or(cases)


# -- states ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SymState:
    """A symbolic collective state: per aircraft airborne flag, position, heading.

    ``dests`` are the destinations (fixed during a run).  Every field holds Z3 terms:
    ``airborne[k]`` is ``z3.BoolVal(True)``, not Python's ``True``, in models where
    everyone is airborne (the pairwise proof), since :mod:`proofs.terms` takes terms only.
    """

    airborne: tuple[z3.BoolRef, ...]
    positions: tuple[Pos, ...]
    headings: tuple[z3.ArithRef, ...]
    dests: tuple[Pos, ...]

    @property
    def n(self) -> int:
        return len(self.positions)

    def well_formed(self, geometry: Geometry) -> z3.BoolRef:
        """Invariants of :class:`models.state.State`: in the lattice, headings 0..5, not at
        the destination, airborne aircraft at distinct vertices."""
        parts = []
        for k in range(self.n):
            p, h, d = self.positions[k], self.headings[k], self.dests[k]
            parts += [geometry.inside(d), h >= 0, h <= 5]
            parts.append(z3.Implies(self.airborne[k], z3.And(geometry.inside(p), z3.Not(same(p, d)))))
            for j in range(k + 1, self.n):
                parts.append(
                    z3.Implies(z3.And(self.airborne[k], self.airborne[j]), z3.Not(same(p, self.positions[j])))
                )
        return z3.And(parts)

    def equals(self, other: "SymState") -> z3.BoolRef:
        """Same collective state (SPEC §5): same airborne set, same ``(p, h)`` for those."""
        parts = []
        for k in range(self.n):
            a, b = self.airborne[k], other.airborne[k]
            parts.append(a == b)
            parts.append(
                z3.Implies(a, z3.And(same(self.positions[k], other.positions[k]), self.headings[k] == other.headings[k]))
            )
        return z3.And(parts)


def fresh_pos(sort: z3.SortRef, name: str) -> Pos:
    return Pos(var(sort, f"{name}_q"), var(sort, f"{name}_r"))


def fresh_state(prefix: str, dests: Sequence[Pos], *, airborne: bool | None = None) -> SymState:
    """A state of fresh variables named ``{prefix}_p3_q`` etc. of the destinations' sort;
    ``airborne=True`` fixes the flags."""
    n = len(dests)
    sort = dests[0].q.sort()
    air = tuple(
        z3.BoolVal(True) if airborne else z3.Bool(f"{prefix}_air{k}") for k in range(n)
    )
    pos = tuple(fresh_pos(sort, f"{prefix}_p{k}") for k in range(n))
    heads = tuple(var(sort, f"{prefix}_h{k}") for k in range(n))
    return SymState(air, pos, heads, tuple(dests))


# -- the implicit decision (SPEC §5) ----------------------------------------------------


def gives_way(rules: RightOfWay, a_own: z3.ArithRef, a_intruder: z3.ArithRef, h_own: z3.ArithRef) -> z3.BoolRef:
    """Whether ownship gives way by the table alone (θ from the nominal directions).

    Mirrors :meth:`RightOfWay.gives_way`: every angle step ``s`` whose action is
    ``give_way``, or ``head_on`` with the reference heading in the head-on set.
    """
    ref = a_own if rules.head_on_reference == "nominal" else h_own
    cases = []
    for s in range(6):
        action = rules.action(s)
        at_angle = eq(a_intruder, rotate(a_own, s))
        if action == GIVE_WAY:
            cases.append(at_angle)
        elif action == HEAD_ON:
            head_on = [eq(ref, num(ref.sort(), d)) for d in sorted(rules.head_on_give_way)]
            cases.append(conj([at_angle, disj(head_on or [z3.BoolVal(False)])]))
    return disj(cases) if cases else z3.BoolVal(False)


def _conflict(p_i: Pos, u_i: Pos, p_j: Pos, u_j: Pos) -> tuple[z3.BoolRef, z3.BoolRef]:
    """(vertex, swap) conflict of moves ``p_i → u_i`` and ``p_j → u_j`` (both in the lattice)."""
    return same(u_i, u_j), conj([same(u_i, p_j), same(u_j, p_i)])


@dataclass(frozen=True)
class SymDecision:
    """Every intermediate of the symbolic decision, as in :class:`ImplicitDecision`."""

    nominal: tuple[z3.ArithRef, ...]
    conflict: dict  # (i, j) -> BoolRef, i < j, nominal moves conflict (both airborne)
    gives: dict  # (i, j) -> BoolRef, i gives way to j in their conflict (ordered pairs)
    give_way: tuple[z3.BoolRef, ...]  # membership in G
    first_order: tuple[z3.ArithRef, ...]
    moves: tuple[z3.ArithRef, ...]


def require_encodable(rules: RightOfWay) -> None:
    """Refuse a rule set this encoding does not model, rather than prove something else.

    The two-step look-ahead (``lookahead = 2``) is implemented by the Python resolver only.
    Holds (SPEC §11) are in the decision and the step; the methods whose facts assume every
    step is an edge (the history of :mod:`proofs.history`, the pairwise obligations, the
    liveness proof) refuse them through :func:`require_no_holds`.
    """
    if rules.lookahead != 1:
        raise RulesError(
            f"rules {rules.name!r}: the Z3 encoding covers lookahead = 1 only, not {rules.lookahead} "
            "(check-safety --engine explicit or simulate checks it)"
        )


def require_no_holds(rules: RightOfWay, method: str) -> None:
    """Refuse rules with holds (SPEC §11) for a proof ``method`` whose facts assume that every
    step flies an edge (a predecessor at ``p - h``), rather than prove something else."""
    if getattr(rules, "hold", "never") != "never":
        raise RulesError(
            f"rules {rules.name!r}: {method} covers hold = 'never' only, not {rules.hold!r} (holds, SPEC §11: "
            "its facts assume every step flies an edge); BMC, prove-step without --history, PDR and "
            "check-safety --engine kernel, explicit, simulate or spin check holds"
        )


def decide(
    geometry: Geometry,
    rules: RightOfWay,
    state: SymState,
    *,
    priorities: Sequence[int] | None = None,
    nominal: Sequence[z3.ArithRef] | None = None,
) -> SymDecision:
    """The implicit decision of every aircraft, as :func:`resolvers.implicit.implicit_decision`.

    ``nominal`` may be given to decide from chosen nominal directions (the conformance
    test does so); by default it is ``nav`` of each aircraft.  ``priorities[k]`` is
    aircraft ``k``'s rank (0 highest; default ``k``).  Complexity :math:`O(N^2)` terms.
    """
    require_encodable(rules)
    n = state.n
    prio = tuple(range(n)) if priorities is None else tuple(priorities)
    air, pos, heads = state.airborne, state.positions, state.headings
    a = tuple(nominal) if nominal is not None else tuple(
        nav(geometry, pos[k], heads[k], state.dests[k]) for k in range(n)
    )
    target = [neighbour(pos[k], a[k]) for k in range(n)]

    conflict, gives = {}, {}
    for i in range(n):
        for j in range(i + 1, n):
            vertex, swap = _conflict(pos[i], target[i], pos[j], target[j])
            c = conj([air[i], air[j], disj([vertex, swap])])
            conflict[i, j] = c
            gives[i, j] = conj([c, gives_way(rules, a[i], a[j], heads[i])])
            gives[j, i] = conj([c, gives_way(rules, a[j], a[i], heads[j])])
    # No following (SPEC §5 option): the follower of a non-swapping pair gives way, and a
    # give-way candidate entering any airborne aircraft's vertex is blocked.
    no_follow = rules.following == FOLLOW_GIVE_WAY
    follows = []
    if no_follow:
        for i in range(n):
            for j in range(n):
                if j != i:
                    _, swap = _conflict(pos[i], target[i], pos[j], target[j])
                    follows.append((i, conj([air[i], air[j], same(target[i], pos[j]), neg(swap)])))
    G = tuple(disj([gives[i, j] for j in range(n) if j != i] + [f for k, f in follows if k == i] or [z3.BoolVal(False)])
              for i in range(n))

    def occupied(i: int, u: Pos) -> z3.BoolRef:
        if not no_follow:
            return z3.BoolVal(False)
        return disj([conj([air[j], same(u, pos[j])]) for j in range(n) if j != i] or [z3.BoolVal(False)])

    holds = rules.hold != "never"
    hold_v = [num(a[k].sort(), HOLD) for k in range(n)]
    # hold = "give_way" (SPEC §11): the first-order move of a give-way aircraft is a hold.
    turned = [hold_v[k] if rules.hold == "give_way" else rotate(a[k], rules.give_way_turn) for k in range(n)]
    m1 = tuple(ite(G[k], turned[k], a[k]) for k in range(n))
    m1_target = [reach(pos[k], m1[k]) if holds else neighbour(pos[k], m1[k]) for k in range(n)]
    m1_inside = [geometry.inside(m1_target[k]) for k in range(n)]

    def clashes(i: int, u: Pos, judges: Iterable[tuple[int, z3.BoolRef]]) -> z3.BoolRef:
        # pair_conflict against each judge's m1; off-lattice moves conflict with nothing.
        terms = []
        for j, counts in judges:
            vertex, swap = _conflict(pos[i], u, pos[j], m1_target[j])
            terms.append(conj([counts, air[j], m1_inside[j], disj([vertex, swap])]))
        return disj(terms) if terms else z3.BoolVal(False)

    moves = []
    for i in range(n):
        others = [(j, z3.BoolVal(True)) for j in range(n) if j != i]
        binding = [(j, disj([neg(G[j]), z3.BoolVal(prio[j] < prio[i])])) for j in range(n) if j != i]
        keep = conj([m1_inside[i], neg(clashes(i, m1_target[i], binding)), neg(occupied(i, m1_target[i]))])
        # Built inside out: the fallback chain, then "m1 if in the lattice", then re-choices.
        chain: z3.ArithRef = m1[i]  # no fallback in the lattice: m1 (off-lattice, flagged invalid)
        for s in reversed(rules.fallback):
            d = rotate(a[i], s)
            chain = ite(geometry.inside(neighbour(pos[i], d)), d, chain)
        chain = ite(m1_inside[i], m1[i], chain)
        if holds:  # SPEC §11: no free re-choice holds, neither m1 nor the fallback list
            chain = hold_v[i]
        for s in reversed(rules.rechoice):
            d = rotate(a[i], s)
            u = neighbour(pos[i], d)
            chain = ite(conj([geometry.inside(u), neg(clashes(i, u, others)), neg(occupied(i, u))]), d, chain)
        moves.append(ite(neg(G[i]), a[i], ite(keep, m1[i], chain)))
    return SymDecision(a, conflict, gives, G, m1, tuple(moves))


# -- one step (SPEC §3) ---------------------------------------------------------------


@dataclass(frozen=True)
class SymStep:
    """One synchronous step: where everyone arrives, who lands, what went wrong."""

    decision: SymDecision
    arrived: tuple[Pos, ...]
    landed: tuple[z3.BoolRef, ...]
    vertex_loss: dict  # (i, j) -> BoolRef
    edge_loss: dict  # (i, j) -> BoolRef
    invalid: tuple[z3.BoolRef, ...]  # airborne and the final move leaves the lattice
    delayed: tuple[z3.BoolRef, ...] | None = None  # SPEC §10: stays on its vertex, keeps its heading
    holds: bool = False  # SPEC §11: a move may be HOLD (it stays, keeping its heading)

    @property
    def any_loss(self) -> z3.BoolRef:
        return z3.Or(list(self.vertex_loss.values()) + list(self.edge_loss.values()) or [z3.BoolVal(False)])

    @property
    def any_invalid(self) -> z3.BoolRef:
        return z3.Or(list(self.invalid) or [z3.BoolVal(False)])

    def successor_constraint(self, state: SymState, nxt: SymState) -> z3.BoolRef:
        """``nxt`` is the state after landing.  Landed aircraft keep their old values
        (they are ignored by :meth:`SymState.equals` and every predicate)."""
        parts = []
        for k in range(state.n):
            go = z3.And(state.airborne[k], z3.Not(self.landed[k]))
            parts.append(nxt.airborne[k] == go)
            kept = Pos(
                z3.If(go, self.arrived[k].q, state.positions[k].q),
                z3.If(go, self.arrived[k].r, state.positions[k].r),
            )
            parts.append(same(nxt.positions[k], kept))
            moved = self.decision.moves[k]
            if self.holds:
                moved = z3.If(moved == num(moved.sort(), HOLD), state.headings[k], moved)
            if self.delayed is not None:
                moved = z3.If(self.delayed[k], state.headings[k], moved)
            parts.append(nxt.headings[k] == z3.If(go, moved, state.headings[k]))
        return z3.And(parts)


def transition(
    geometry: Geometry, rules: RightOfWay, state: SymState, *, priorities: Sequence[int] | None = None,
    nominal: Sequence[z3.ArithRef] | None = None, delayed: Sequence[z3.BoolRef] | None = None,
    noncompliant: Sequence[z3.BoolRef] | None = None,
) -> SymStep:
    """Decide and move everybody one edge; separation is judged on the arrival vertices
    (a landing aircraft counts), exactly as :func:`models.dynamics.step`.

    Disturbances (SPEC §10), both optional: ``delayed[k]`` true keeps aircraft ``k`` on its
    vertex with its heading for the step (it cannot land; its decided move is still
    checked for validity); ``noncompliant[k]`` true makes ``k`` fly its nominal move
    instead of its decided one (the decision itself is unchanged).
    """
    dec = decide(geometry, rules, state, priorities=priorities, nominal=nominal)
    n = state.n
    air, pos = state.airborne, state.positions
    if noncompliant is not None:
        flown = tuple(ite(noncompliant[k], dec.nominal[k], dec.moves[k]) for k in range(n))
        dec = SymDecision(dec.nominal, dec.conflict, dec.gives, dec.give_way, dec.first_order, flown)
    holds = rules.hold != "never"
    arrived = tuple((reach if holds else neighbour)(pos[k], dec.moves[k]) for k in range(n))
    invalid = tuple(conj([air[k], neg(geometry.inside(arrived[k]))]) for k in range(n))
    if delayed is not None:
        arrived = tuple(Pos(ite(delayed[k], pos[k].q, arrived[k].q), ite(delayed[k], pos[k].r, arrived[k].r))
                        for k in range(n))
    landed = tuple(conj([air[k], same(arrived[k], state.dests[k])]) for k in range(n))
    vloss, eloss = {}, {}
    for i in range(n):
        for j in range(i + 1, n):
            both = conj([air[i], air[j]])
            vertex, swap = _conflict(pos[i], arrived[i], pos[j], arrived[j])
            vloss[i, j] = conj([both, vertex])
            eloss[i, j] = conj([both, swap])
    return SymStep(dec, arrived, landed, vloss, eloss, invalid, tuple(delayed) if delayed is not None else None,
                   holds=holds)
