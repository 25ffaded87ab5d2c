"""Exact polynomials in one variable: evaluate, differentiate, bound, isolate roots (Sturm).

The probabilities of ``check-probability --parametric`` are polynomials in the delay
probability ``p`` (:mod:`.parametric`).  A polynomial is a tuple of coefficients of
``p^0, p^1, …`` in the power basis — Python ints (per configuration) or
:class:`~fractions.Fraction` (scenario means) — with trailing zeros trimmed; the zero
polynomial is ``(0,)``.  Everything here is exact rational arithmetic: no float decides
a sign.

:func:`p_star` answers the inverse question of ``--target R``: the largest ``p*`` with
``P(p) ≤ R`` for every ``p`` in ``[0, p*]``, with a certificate (Sturm sequences of the
odd-multiplicity part of ``P - R``: no sign change in ``(0, lo]``, exactly one in
``(lo, hi]``, ``P(hi) > R``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Sequence, Union

__all__ = ["Poly", "trim", "add", "scale", "evaluate", "derivative", "enclosure", "integer_form", "sturm_sequence",
           "sign_changes", "roots_in", "odd_part", "PStar", "p_star", "p_star_fast", "nonpositive_on", "poly_text"]

Number = Union[int, Fraction]
Poly = tuple  # of int or Fraction: coefficients of p^0, p^1, ...


def trim(coeffs: Sequence[Number]) -> Poly:
    """``coeffs`` as a tuple without trailing zeros; ``(0,)`` for the zero polynomial."""
    out = list(coeffs)
    while len(out) > 1 and out[-1] == 0:
        out.pop()
    return tuple(out) if out else (0,)


def add(a: Sequence[Number], b: Sequence[Number]) -> Poly:
    """``a + b``."""
    n = max(len(a), len(b))
    return trim([(a[j] if j < len(a) else 0) + (b[j] if j < len(b) else 0) for j in range(n)])


def scale(a: Sequence[Number], c: Number) -> Poly:
    """``c · a``."""
    return trim([c * x for x in a])


def evaluate(poly: Sequence[Number], x: Number) -> Number:
    """``poly(x)`` exactly (Horner); ``x`` an int or a Fraction (a float gives a float).

    Parameters
    ----------
    poly : sequence of int or Fraction
        The coefficients of ``p^0, p^1, ...``.
    x : int, Fraction or float
        Where to evaluate.

    Returns
    -------
    int, Fraction or float
        ``poly(x)``, exact unless ``x`` is a float.  :math:`O(\\text{len(poly)})`.

    Raises
    ------
    TypeError
        A coefficient or ``x`` that is not a number.

    Examples
    --------
    >>> from fractions import Fraction
    >>> evaluate((0, 2, 1), Fraction(1, 2))
    Fraction(5, 4)
    """
    acc: Number = 0
    for c in reversed(poly):
        acc = acc * x + c
    return acc


def derivative(poly: Sequence[Number]) -> Poly:
    """``d poly / dp``.

    Parameters
    ----------
    poly : sequence of int or Fraction
        The coefficients of ``p^0, p^1, ...``.

    Returns
    -------
    tuple
        The derivative's coefficients, trimmed (the zero polynomial is ``(0,)``).

    Raises
    ------
    TypeError
        A coefficient that is not a number.

    Examples
    --------
    >>> derivative((1, 2, 3))
    (2, 6)
    """
    return trim([j * poly[j] for j in range(1, len(poly))]) if len(poly) > 1 else (0,)


def enclosure(poly: Sequence[Number], lo: Number, hi: Number) -> tuple[Fraction, Fraction]:
    """A certified ``[min, max]`` enclosure of ``poly`` over ``[lo, hi]`` (``lo < hi``).

    The extreme Bernstein coefficients of ``poly`` on ``[lo, hi]``: every value on the
    interval is a convex combination of them.  Exact; tight at the end points (the first
    and last coefficients are ``poly(lo)`` and ``poly(hi)``).  Complexity :math:`O(d^2)`.

    Parameters
    ----------
    poly : sequence of int or Fraction
        The coefficients of ``p^0, p^1, ...``.
    lo, hi : int or Fraction
        The interval.

    Returns
    -------
    tuple of (Fraction, Fraction)
        Certified bounds: ``lower ≤ poly(p) ≤ upper`` for every ``p`` in ``[lo, hi]``.

    Raises
    ------
    ValueError
        If ``lo >= hi``.

    Examples
    --------
    >>> enclosure((0, 1), 0, 1)
    (Fraction(0, 1), Fraction(1, 1))
    """
    lo, hi = Fraction(lo), Fraction(hi)
    if lo >= hi:
        raise ValueError(f"enclosure: the interval [{lo}, {hi}] is empty")
    d = len(poly) - 1
    # poly(lo + (hi - lo) x): Taylor shift, then the power basis on [0, 1] to Bernstein.
    shifted = [Fraction(c) for c in poly]
    for i in range(d):
        for j in range(d - 1, i - 1, -1):
            shifted[j] += lo * shifted[j + 1]
    width = hi - lo
    a = [shifted[j] * width**j for j in range(d + 1)]
    bern = []
    for i in range(d + 1):
        bern.append(sum((Fraction(math.comb(i, j), math.comb(d, j)) * a[j] for j in range(i + 1)), Fraction(0)))
    return min(bern), max(bern)


def integer_form(poly: Sequence[Number]) -> tuple[int, ...]:
    """``poly`` times the positive least common denominator of its coefficients (same signs, same roots)."""
    den = math.lcm(*(Fraction(c).denominator for c in poly)) if poly else 1
    return trim([int(Fraction(c) * den) for c in poly])


def _primitive(poly: list[int]) -> list[int]:
    g = 0
    for c in poly:
        g = math.gcd(g, c)
    return [c // g for c in poly] if g > 1 else poly


def _prem(a: list[int], b: list[int]) -> list[int]:
    """``|lc(b)|^(deg a - deg b + 1) · a`` modulo ``b`` (a positive multiple of the remainder)."""
    r = list(a)
    lb = b[-1]
    db = len(b) - 1
    sign = 1 if lb > 0 else -1
    lb_abs = abs(lb)
    while len(r) - 1 >= db and any(r):
        lr = r[-1]
        shift = len(r) - 1 - db
        # r <- |lb| r - sign(lb) lr x^shift b
        r = [lb_abs * c for c in r]
        for j, c in enumerate(b):
            r[j + shift] -= sign * lr * c
        r.pop()
        while len(r) > 1 and r[-1] == 0:
            r.pop()
        if len(r) - 1 < db:
            break
    return r


def sturm_sequence(poly: Sequence[Number]) -> list[tuple[int, ...]]:
    """A Sturm sequence of ``poly`` (integer polynomials; each a positive multiple of the classical one)."""
    p0 = _primitive(list(integer_form(poly)))
    seq = [p0]
    if len(p0) == 1:
        return [tuple(p0)]
    seq.append(_primitive(list(integer_form(derivative(p0)))))
    while len(seq[-1]) > 1:
        r = _prem(seq[-2], seq[-1])
        r = trim(r)
        if r == (0,):
            break
        seq.append(_primitive([-c for c in r]))
    return [tuple(s) for s in seq]


def _sign_at(poly: Sequence[int], x: Fraction) -> int:
    """The sign of an integer polynomial at a rational ``x = u/v`` (integers only)."""
    u, v = x.numerator, x.denominator
    d = len(poly) - 1
    acc = 0
    for j, c in enumerate(poly):
        acc += c * u**j * v ** (d - j)
    return (acc > 0) - (acc < 0)


def sign_changes(seq: Sequence[Sequence[int]], x: Fraction) -> int:
    """Sign changes of the Sturm sequence ``seq`` at ``x`` (zeros dropped)."""
    signs = [s for s in (_sign_at(p, x) for p in seq) if s]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def roots_in(seq: Sequence[Sequence[int]], lo: Fraction, hi: Fraction) -> int:
    """Distinct real roots in ``(lo, hi]`` of the square-free polynomial whose Sturm sequence is ``seq``."""
    return sign_changes(seq, Fraction(lo)) - sign_changes(seq, Fraction(hi))


def _divide(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
    """The exact quotient ``a / b`` (``b`` divides ``a``)."""
    a = list(a)
    q = [Fraction(0)] * (len(a) - len(b) + 1)
    for i in range(len(q) - 1, -1, -1):
        q[i] = a[i + len(b) - 1] / b[-1]
        for j, c in enumerate(b):
            a[i + j] -= q[i] * c
    return q


def _gcd(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
    a, b = list(trim(a)), list(trim(b))
    while b != [0]:
        r = list(a)
        while len(r) >= len(b) and r != [0]:
            f = r[-1] / b[-1]
            shift = len(r) - len(b)
            for j, c in enumerate(b):
                r[j + shift] -= f * c
            r = list(trim(r[:-1] if r[-1] == 0 else r))
        a, b = b, r
    return [c / a[-1] for c in a]


def odd_part(poly: Sequence[Number]) -> Poly:
    """The product of the square-free factors of odd multiplicity of ``poly`` (Yun's algorithm).

    ``poly`` changes sign exactly at the real roots of the result, which has only simple
    roots: its Sturm sequence counts the sign changes.
    """
    f = [Fraction(c) for c in trim(poly)]
    if len(f) == 1:
        return tuple(f)
    df = [Fraction(c) for c in derivative(f)]
    a = _gcd(f, df)
    b = _divide(f, a)
    c = _divide(df, a)
    out = [Fraction(1)]
    i = 1
    while len(b) > 1:
        db = [Fraction(x) for x in derivative(b)]
        d = list(trim([x - y for x, y in zip(c + [Fraction(0)] * (len(db) - len(c)),
                                             db + [Fraction(0)] * (len(c) - len(db)))]))
        g = _gcd(b, d)
        if i % 2 == 1:
            out = _multiply(out, g)
        b = _divide(b, g)
        c = _divide(d, g) if d != [0] else [Fraction(0)]
        i += 1
    return trim(out)


def _multiply(a: Sequence[Number], b: Sequence[Number]) -> list:
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


@dataclass(frozen=True)
class PStar:
    """The answer of :func:`p_star`.

    ``value``: the certified lower bound on ``p*`` (``None``: ``P(0) > R`` already);
    ``upper``: ``p* ≤ upper``; ``exact``: ``value`` is ``p*`` itself (a rational root,
    or 1, or 0).  ``certificate``: the polynomial ``Q = P - R`` in integer form, the
    interval, the Sturm counts and the signs that prove it (JSON-ready strings).
    """

    value: Fraction | None
    upper: Fraction | None
    exact: bool
    reason: str
    certificate: dict = field(default_factory=dict)


def p_star(poly: Sequence[Number], target: Number, *, rel: Fraction = Fraction(1, 10**6)) -> PStar:
    """The largest ``p*`` in ``[0, 1]`` with ``poly(p) ≤ target`` for every ``p`` in ``[0, p*]``.

    Returns ``value ≤ p* ≤ upper`` with ``upper - value ≤ rel · value`` (``value`` is never
    above ``p*``).  Method: ``Q = poly - target``; its odd part ``f`` (:func:`odd_part`)
    changes sign where ``Q`` does; the first root of ``f`` in ``(0, 1]`` is isolated
    with Sturm counts and refined by bisection on dyadic rationals, signs evaluated exactly.

    Parameters
    ----------
    poly : sequence of int or Fraction
        P(p), the coefficients of ``p^0, p^1, ...``.
    target : int or Fraction
        R, the tolerable probability.
    rel : Fraction, default 1e-6
        The relative width of the enclosure of ``p*``.

    Returns
    -------
    PStar
        ``value``, ``upper``, whether ``p*`` is 1, a reason and the certificate's figures.

    Raises
    ------
    TypeError
        A coefficient that is not a number.

    Examples
    --------
    >>> star = p_star((0, 1), "1/2")
    >>> star.value <= 0.5 <= star.upper
    True
    """
    target = Fraction(target)
    q = trim([Fraction(c) - (target if j == 0 else 0) for j, c in enumerate(poly)])
    qi = integer_form(q)
    cert: dict = {"Q": "P(p) - R", "Q_integer_coefficients": [str(c) for c in qi]}
    q0 = q[0]
    if q0 > 0:
        return PStar(None, None, False, f"P(0) = {q0 + target} already exceeds R", cert)
    if q0 == 0:
        lowest = next((c for c in q[1:] if c != 0), 0)
        if lowest > 0:
            return PStar(Fraction(0), Fraction(0), True, "P(0) = R and P increases from 0", cert)
    f = odd_part(q)
    seq = sturm_sequence(f)
    cert["odd_part_degree"] = len(f) - 1
    cert["sturm_sequence_length"] = len(seq)
    total = roots_in(seq, Fraction(0), Fraction(1)) if len(f) > 1 else 0
    cert["sign_changes_of_Q_in_(0,1]"] = total
    if total == 0:
        cert["interval"] = ["1/1", "1/1"]
        return PStar(Fraction(1), Fraction(1), True, "Q <= 0 on [0, 1]: no sign change of Q in (0, 1]", cert)
    lo, hi = Fraction(0), Fraction(1)
    # isolate the first root: (lo, hi] holds it and nothing of f lies in (0, lo]
    while True:
        if roots_in(seq, lo, hi) == 1 and lo > 0 and hi - lo <= rel * lo:
            break
        mid = (lo + hi) / 2
        below = roots_in(seq, lo, mid)
        if below == 1 and _sign_at(integer_form(f), mid) == 0:  # the first sign change is at mid itself
            cert.update({"interval": [_frac(mid), _frac(mid)], "root": "exact",
                         "sturm_roots_in_(0,mid)": roots_in(seq, Fraction(0), mid) - 1})
            return PStar(mid, mid, True, "Q <= 0 on [0, p*] and Q changes sign at the rational p*", cert)
        if below >= 1:
            hi = mid
        else:
            lo = mid
    cert.update({
        "interval": [_frac(lo), _frac(hi)],
        "sturm_roots_in_(0,lo]": roots_in(seq, Fraction(0), lo),
        "sturm_roots_in_(lo,hi]": roots_in(seq, lo, hi),
        "sign_Q(0)": _sign_at(qi, Fraction(0)), "sign_Q(lo)": _sign_at(qi, lo), "sign_Q(hi)": _sign_at(qi, hi),
    })
    return PStar(lo, hi, False, "Q <= 0 on [0, lo] (no sign change of Q there), Q(hi) > 0", cert)


def nonpositive_on(poly: Sequence[int], lo: Fraction, hi: Fraction, *, depth: int = 8) -> bool:
    """A proof that the integer polynomial ``poly`` is ``≤ 0`` on ``[lo, hi]``, or ``False`` (no proof found).

    Every Bernstein coefficient of ``poly`` on the interval ``≤ 0`` proves it (the
    polynomial is their combination with non-negative weights); otherwise the interval
    is halved (de Casteljau), at most ``depth`` times.  Exact: integers on ``[0, hi]``,
    Fractions after a split.  ``False`` never means the polynomial is positive somewhere.
    """
    d = len(poly) - 1
    lo, hi = Fraction(lo), Fraction(hi)
    if lo == 0:  # the common case, integers only: C(d,i)·b_i = Σ_j C(d-j, i-j) A_j, A_j = c_j u^j v^(d-j)
        u, v = hi.numerator, hi.denominator
        A = [c * u**j * v ** (d - j) for j, c in enumerate(poly)]
        if all(sum(math.comb(d - j, i - j) * A[j] for j in range(i + 1)) <= 0 for i in range(d + 1)):
            return True
    bmin, bmax = enclosure(poly, lo, hi)
    if bmax <= 0:
        return True
    if depth == 0 or bmin > 0:
        return False
    mid = (lo + hi) / 2
    return nonpositive_on(poly, lo, mid, depth=depth - 1) and nonpositive_on(poly, mid, hi, depth=depth - 1)


def p_star_fast(poly: Sequence[Number], target: Number, *, rel: Fraction = Fraction(1, 10**6)) -> PStar:
    """:func:`p_star` for one configuration, usually without Sturm sequences.

    The first sign change of ``Q = poly - target`` is bracketed by exact signs on a
    geometric grid of dyadic points and bisection; then ``Q ≤ 0`` on ``[0, lo]`` is proved
    by Bernstein coefficients (:func:`nonpositive_on`) and ``Q(hi) > 0`` is evaluated.
    Where that proof is not found, :func:`p_star` (Sturm) decides.
    """
    target = Fraction(target)
    q = trim([Fraction(c) - (target if j == 0 else 0) for j, c in enumerate(poly)])
    qi = integer_form(q)
    if q[0] >= 0:
        return p_star(poly, target, rel=rel)
    grid = [Fraction(1, 2**k) for k in range(40, 0, -1)] + [Fraction(3, 4), Fraction(1)]
    lo, hi = Fraction(0), None
    for x in grid:
        if _sign_at(qi, x) > 0:
            hi = x
            break
        lo = x
    if hi is None:
        if nonpositive_on(qi, Fraction(0), Fraction(1)):
            return PStar(Fraction(1), Fraction(1), True, "Q <= 0 on [0, 1] (Bernstein coefficients)",
                         {"Q": "P(p) - R", "method": "bernstein", "interval": ["1/1", "1/1"]})
        return p_star(poly, target, rel=rel)
    while hi - lo > rel * lo:
        mid = (lo + hi) / 2
        if _sign_at(qi, mid) > 0:
            hi = mid
        else:
            lo = mid
    if nonpositive_on(qi, Fraction(0), lo):
        return PStar(lo, hi, False, "Q <= 0 on [0, lo] (Bernstein coefficients), Q(hi) > 0",
                     {"Q": "P(p) - R", "method": "bernstein", "interval": [_frac(lo), _frac(hi)]})
    return p_star(poly, target, rel=rel)


def _frac(x: Fraction) -> str:
    return f"{x.numerator}/{x.denominator}"


def poly_text(poly: Sequence[Number], *, var: str = "p", terms: int = 4) -> str:
    """A short human form: the first ``terms`` nonzero terms, then how many more."""
    parts = [(j, c) for j, c in enumerate(poly) if c != 0]
    if not parts:
        return "0"
    shown = []
    for j, c in parts[:terms]:
        coeff = f"{float(c):.6g}" if isinstance(c, Fraction) and c.denominator != 1 else f"{c}"
        shown.append(coeff if j == 0 else f"{coeff}·{var}" + (f"^{j}" if j > 1 else ""))
    text = " + ".join(shown).replace("+ -", "- ")
    more = len(parts) - terms
    return text + (f" + … ({more} more terms, degree {len(poly) - 1})" if more > 0 else "")
