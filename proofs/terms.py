"""Term builders for the hot paths of the encodings: Z3's own constructors, minus the coercion.

``z3.If`` and ``z3.And`` first coerce their arguments in Python (Python numbers to
constants, sorts compared, contexts looked up): measured here, 42 µs and 36 µs a call
against 4 µs and 5 µs for the same term built below (``==``: 8 µs against 4 µs).  A
concrete step of up to four aircraft makes about a thousand ``If`` terms, so that coercion
was most of the time of every concrete-state check and conformance test (building such a
step: 3× faster).  The functions here take arguments that are already Z3 expressions and
call the same ``Z3_mk_*`` function as the public constructor, so they build **the same
term** (Z3 hash-conses: equal terms are one AST; ``tests/test_proofs_terms.py`` pins this).

Invariant: every argument is a ``z3.ExprRef`` of one context; ``ite``'s branches and
``eq``'s sides have one sort.  A mismatch is not coerced: Z3 itself rejects it
(``z3.Z3Exception``, its sort check), so a wrong call fails, it never builds another term.
"""

from __future__ import annotations

from collections.abc import Sequence

import z3

__all__ = ["ite", "eq", "conj", "disj", "neg", "PUBLIC"]


#: A constant's class -> the class of other terms of its sort (an ``If`` of two numbers is
#: not a number: ``z3.If`` would not call it ``BitVecNumRef`` either).
_NOT_A_NUMBER = {z3.IntNumRef: z3.ArithRef, z3.RatNumRef: z3.ArithRef, z3.AlgebraicNumRef: z3.ArithRef,
                 z3.BitVecNumRef: z3.BitVecRef}


def ite(c: z3.BoolRef, a: z3.ExprRef, b: z3.ExprRef) -> z3.ExprRef:
    """``z3.If(c, a, b)``; ``a`` and ``b`` share a sort, whose class the result has."""
    ctx = a.ctx
    cls = type(a)
    return _NOT_A_NUMBER.get(cls, cls)(z3.Z3_mk_ite(ctx.ref(), c.as_ast(), a.as_ast(), b.as_ast()), ctx)


def eq(a: z3.ExprRef, b: z3.ExprRef) -> z3.BoolRef:
    """``a == b`` for two terms of one sort: the term Python's ``==`` builds.

    Python lets a right operand of a subclass go first, so ``x == BitVecVal(0, 6)`` is
    ``0 == x`` (``BitVecNumRef`` derives from ``BitVecRef``); the sides are swapped the same way.
    """
    ta, tb = type(a), type(b)
    if ta is not tb and issubclass(tb, ta):
        a, b = b, a
    ctx = a.ctx
    return z3.BoolRef(z3.Z3_mk_eq(ctx.ref(), a.as_ast(), b.as_ast()), ctx)


def _array(parts: Sequence[z3.ExprRef]):
    out = (z3.Ast * len(parts))()
    for i, p in enumerate(parts):
        out[i] = p.as_ast()
    return out


def conj(parts: Sequence[z3.BoolRef]) -> z3.BoolRef:
    """``z3.And(parts)`` for a non-empty sequence of Boolean terms."""
    ctx = parts[0].ctx
    return z3.BoolRef(z3.Z3_mk_and(ctx.ref(), len(parts), _array(parts)), ctx)


def disj(parts: Sequence[z3.BoolRef]) -> z3.BoolRef:
    """``z3.Or(parts)`` for a non-empty sequence of Boolean terms."""
    ctx = parts[0].ctx
    return z3.BoolRef(z3.Z3_mk_or(ctx.ref(), len(parts), _array(parts)), ctx)


def neg(a: z3.BoolRef) -> z3.BoolRef:
    """``z3.Not(a)``."""
    ctx = a.ctx
    return z3.BoolRef(z3.Z3_mk_not(ctx.ref(), a.as_ast()), ctx)


#: Each builder's name -> the public, coercing constructor it stands for, same signature: what
#: the test and the bench put in the encoding's place to compare the terms and the time.
PUBLIC = {"ite": z3.If, "eq": lambda a, b: a == b, "conj": lambda parts: z3.And(list(parts)),
          "disj": lambda parts: z3.Or(list(parts)), "neg": z3.Not}
