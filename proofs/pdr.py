"""Whole-run safety by IC3/PDR: Z3's Spacer engine on constrained Horn clauses.

The system is the one transition relation of :mod:`proofs.encoding`, as three Horn
clauses over one uninterpreted predicate ``Inv`` of a state of ``N`` aircraft (airborne
flag, position, heading per aircraft; destinations fixed during a run):

* ``init(s) → Inv(s)``: ``s`` is a configuration's ``t = 0`` state
  (:func:`proofs.history.initial_constraint`, canonical priorities);
* ``Inv(s) ∧ T(s, s') → Inv(s')``: ``T`` is one step that keeps separation, makes no
  invalid move, and leads to ``s'`` (:meth:`proofs.encoding.SymStep.successor_constraint`);
  a run stops at its first loss, so lossy steps have no successor;
* ``Inv(s) ∧ bad(s) → false``: ``bad(s)``, the next step loses separation or leaves the lattice.

``unsat`` of the query (Spacer's "safe") comes with an interpretation of ``Inv``: an
**inductive invariant**, a certificate that does not depend on the fuel ``F``.  It is
turned into three obligations (:class:`proofs.smtlib.Obligation`), each the negation of
one fact, expected ``unsat``, self-contained (the transition relation is inside):

* ``initiation``: ``init(s) ∧ ¬inv(s)``;
* ``consecution``: ``inv(s) ∧ T(s, s') ∧ ¬inv(s')``;
* ``safety``: ``inv(s) ∧ bad(s)``.

Every obligation is re-decided by a fresh Z3 solver before the result is returned (a
Spacer answer that is not a certificate raises :class:`CertificateError`, never a proof).
``sat`` (Spacer's "unsafe"): some run loses separation, at some time; the configuration is
found by the caller (:mod:`proofs.safety`: the flight of every configuration, confirmed
by bounded model checking).  The claim has no fuel bound: "for ever" implies "within ``F``".
Finite lattices only (the initial states are the configurations of a lattice).

May import: models, resolvers, proofs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import z3

from models.lattice import Lattice
from resolvers.rules import RightOfWay

from .encoding import LatticeGeometry, SymState, fresh_pos, fresh_state, transition
from .history import initial_constraint
from .smtlib import Obligation
from .verdicts import PROVED, REFUTED, UNKNOWN, UNSAT

__all__ = ["CertificateError", "HornSystem", "PdrResult", "horn_system", "prove_pdr", "invariant_size"]


class CertificateError(RuntimeError):
    """Spacer's invariant fails one of its own obligations: a solver bug, never a proof."""


@dataclass(frozen=True)
class HornSystem:
    """The state ``s``, its successor ``t`` (same destinations), and the three formulas."""

    s: SymState
    t: SymState
    init: z3.BoolRef
    trans: z3.BoolRef
    bad: z3.BoolRef

    def args(self, st: SymState) -> list[z3.ExprRef]:
        """The predicate's arguments for state ``st``: per aircraft (airborne, q, r, h), then destinations."""
        out: list[z3.ExprRef] = []
        for k in range(st.n):
            out += [st.airborne[k], st.positions[k].q, st.positions[k].r, st.headings[k]]
        for d in st.dests:
            out += [d.q, d.r]
        return out


def horn_system(*, lattice: Lattice, rules: RightOfWay, n: int, min_len: int = 4) -> HornSystem:
    """The transition system of ``n`` aircraft on ``lattice`` (one :func:`transition` term)."""
    geometry = LatticeGeometry(lattice)
    dests = tuple(fresh_pos(geometry.sort, f"dest{k}") for k in range(n))
    s, t = fresh_state("s", dests), fresh_state("t", dests)
    step = transition(geometry, rules, s)
    ok = z3.And(s.well_formed(geometry), z3.Not(step.any_loss), z3.Not(step.any_invalid),
                step.successor_constraint(s, t))
    bad = z3.And(s.well_formed(geometry), z3.Or(step.any_loss, step.any_invalid))
    return HornSystem(s, t, initial_constraint(lattice, s, min_len=min_len), ok, bad)


@dataclass(frozen=True)
class PdrResult:
    """``status``: PROVED (with ``invariant`` and its three ``obligations``), REFUTED (a
    loss is reachable from some configuration, at some time) or UNKNOWN (``reason``)."""

    status: str
    seconds: float
    invariant: z3.BoolRef | None = field(default=None, repr=False)
    lemmas: int = 0
    nodes: int = 0
    reason: str | None = None
    obligations: tuple[Obligation, ...] = field(default=(), repr=False)
    check_seconds: float = 0.0  # z3's re-decision of the three obligations


def invariant_size(inv: z3.BoolRef) -> tuple[int, int]:
    """``(lemmas, nodes)``: top-level conjuncts and distinct sub-terms of the invariant."""
    lemmas = len(inv.children()) if z3.is_and(inv) else (0 if z3.is_true(inv) else 1)
    seen: set[int] = set()
    todo = [inv]
    while todo:
        e = todo.pop()
        if e.get_id() in seen:
            continue
        seen.add(e.get_id())
        todo.extend(e.children())
    return lemmas, len(seen)


def certificate(system: HornSystem, inv_s: z3.BoolRef, inv_t: z3.BoolRef, *, name: str, where: str) -> tuple[Obligation, ...]:
    """The three obligations of an invariant (``inv_s`` over ``s``, ``inv_t`` the same over ``t``)."""
    return (
        Obligation(f"{name}-initiation", f"every configuration's initial state satisfies the invariant\n{where}",
                   (system.init, z3.Not(inv_s))),
        Obligation(f"{name}-consecution",
                   f"a loss-free step from a state satisfying the invariant leads to one satisfying it\n{where}",
                   (inv_s, system.trans, z3.Not(inv_t))),
        Obligation(f"{name}-safety", f"no state satisfying the invariant has a step that loses separation\n{where}",
                   (inv_s, system.bad)),
    )


def prove_pdr(*, lattice: Lattice, rules: RightOfWay, n: int, min_len: int = 4, timeout: float = 600.0) -> PdrResult:
    """Decide whole-run safety of ``n`` aircraft with Spacer; see the module docstring.

    ``timeout`` (seconds) bounds Spacer's query and each re-decision of an obligation.
    """
    system = horn_system(lattice=lattice, rules=rules, n=n, min_len=min_len)
    s_args, t_args = system.args(system.s), system.args(system.t)
    inv = z3.Function("Inv", *[a.sort() for a in s_args], z3.BoolSort())
    fp = z3.Fixedpoint()
    fp.set(engine="spacer")
    fp.set("timeout", max(1, int(timeout * 1000)))
    fp.register_relation(inv)
    fp.declare_var(*{a.get_id(): a for a in s_args + t_args}.values())
    fp.rule(inv(*s_args), system.init)
    fp.rule(inv(*t_args), [inv(*s_args), system.trans])
    start = time.perf_counter()
    try:
        answer = fp.query(z3.And(inv(*s_args), system.bad))
    except z3.Z3Exception as exc:  # Spacer raises "canceled" when its timeout strikes
        return PdrResult(UNKNOWN, time.perf_counter() - start, reason=f"no answer within {timeout:g} s ({exc})")
    seconds = time.perf_counter() - start
    if answer == z3.unknown:
        return PdrResult(UNKNOWN, seconds, reason=fp.reason_unknown())
    if answer == z3.sat:
        return PdrResult(REFUTED, seconds)
    body = fp.get_cover_delta(-1, inv)
    # The cover is over the predicate's arguments as de Bruijn variables 0..k-1.
    inv_s = z3.substitute_vars(body, *s_args)
    inv_t = z3.substitute_vars(body, *t_args)
    obligations = certificate(system, inv_s, inv_t, name=f"pdr-n{n}-{lattice.spec}",
                              where=f"on {lattice.spec}, {n} aircraft, rules {rules.name!r}")
    check_start = time.perf_counter()
    for ob in obligations:
        solver = z3.SolverFor("QF_BV")
        solver.set("timeout", max(1, int(timeout * 1000)))
        solver.add(*ob.assertions)
        verdict = solver.check()
        if verdict != z3.unsat:
            raise CertificateError(f"Spacer's invariant: obligation {ob.name} is {verdict}, not unsat")
    lemmas, nodes = invariant_size(inv_s)
    return PdrResult(PROVED, seconds, inv_s, lemmas, nodes,
                     obligations=tuple(ob.with_expected(UNSAT) for ob in obligations),
                     check_seconds=time.perf_counter() - check_start)
