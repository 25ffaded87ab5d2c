"""Continuous geometry of one step: how close two aircraft come along their straight segments.

On the lattice, separation is discrete (SPEC §3: not at one vertex, not swapping along one
edge).  In the airspace the lattice stands for, an aircraft flies the straight segment from
its vertex at ``t`` to its vertex at ``t + 1`` at constant speed, one edge per step.  This
module gives the closed-form minimum distance between two aircraft during one step, in edge
lengths, on the lattice's planar embedding (SPEC §1: ``x = q + r/2``, ``y = r·√3/2``).

Semantics (docs/margins.md, one definition for every engine):

* Aircraft ``k`` flies, during step ``t → t+1``, ``a(s) = p_k(t) + s·(p_k(t+1) − p_k(t))``
  for ``s ∈ [0, 1]``.  It takes part in the step if it is airborne at ``t``; one that lands
  at ``t+1`` flies the whole segment *into* its destination, endpoint included (the same
  closed segment on which a vertex loss of separation with a landing aircraft is counted);
  one landed at ``t`` is gone (SPEC §3).  An aircraft that stays on its vertex for the step
  (a delay, SPEC §10) is a segment of length 0.
* The step's distance of a pair is ``min_s |a_i(s) − a_j(s)|``; a run's ``min_distance`` is
  the minimum over its steps and the pairs airborne together (``None`` when no two aircraft
  are ever airborne together).
* Everything is exact: with axial integer coordinates the squared distance
  ``|D₀ + s·W|²`` is a quadratic in ``s`` with integer coefficients (the squared norm of an
  axial vector ``(q, r)`` is ``q² + q·r + r²``), so its minimum is a rational
  ``num / den`` with ``den ∈ {1, 4, 12, 16}``.  :func:`min_sq_parts` returns that pair of
  integers; a float is ``num / den`` (one correctly rounded division), which the compiled
  kernel computes bit for bit the same (it compiles :func:`min_sq_parts` itself).

Complexity: :math:`O(1)` per pair, :math:`O(N^2)` per step.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import TYPE_CHECKING, Sequence

if TYPE_CHECKING:
    import numpy as np

__all__ = [
    "cartesian",
    "sq_norm",
    "min_sq_parts",
    "min_sq_fraction",
    "min_sq_arrays",
    "pair_min_sq",
    "step_min_sq",
    "closer_than",
    "distance",
    "parse_min_distance",
]

Coord = tuple[int, int]


def cartesian(q: float, r: float) -> tuple[float, float]:
    """The planar position of axial ``(q, r)`` in edge lengths (SPEC §1)."""
    return (q + r / 2.0, r * math.sqrt(3.0) / 2.0)


def sq_norm(q: int, r: int) -> int:
    """Squared length of the axial vector ``(q, r)``: ``q² + q·r + r²`` (exact)."""
    return q * q + q * r + r * r


def min_sq_parts(dq: int, dr: int, wq: int, wr: int) -> tuple[int, int]:
    """``(num, den)``: the minimum over ``s ∈ [0, 1]`` of ``|D + s·W|²`` is ``num / den``.

    ``D = (dq, dr)`` is the relative position at the start of the step and
    ``W = (wq, wr)`` the relative displacement over the step, both axial integer
    vectors.  Plain integer arithmetic only, so that numba compiles this very function
    for the kernel (:mod:`checkers.explore.kernel._margins`).

    ``f(s) = a·s² + B·s + c`` with ``a = |W|²``, ``B = 2⟨D, W⟩``, ``c = |D|²``; the
    minimum is at ``s = 0`` when ``a = 0`` or ``B ≥ 0``, at ``s = 1`` when ``−B ≥ 2a``, else
    at ``s* = −B / 2a`` where it is ``(4ac − B²) / 4a``.
    """
    c = dq * dq + dq * dr + dr * dr
    a = wq * wq + wq * wr + wr * wr
    b = 2 * dq * wq + dq * wr + dr * wq + 2 * dr * wr
    if a == 0 or b >= 0:
        return c, 1
    if -b >= 2 * a:
        return a + b + c, 1
    return 4 * a * c - b * b, 4 * a


def min_sq_fraction(dq: int, dr: int, wq: int, wr: int) -> Fraction:
    """:func:`min_sq_parts` as an exact :class:`~fractions.Fraction`."""
    num, den = min_sq_parts(dq, dr, wq, wr)
    return Fraction(num, den)


def min_sq_arrays(dq: np.ndarray, dr: np.ndarray, wq: np.ndarray, wr: np.ndarray) -> np.ndarray:
    """:func:`min_sq_parts` elementwise over NumPy integer arrays, as float64 ``num / den``.

    The vectorised explorer's form; equal bit for bit to ``num / den`` of the scalar
    function (the same integers, one division).  Complexity :math:`O(\text{size})`.
    """
    import numpy as np

    c = dq * dq + dq * dr + dr * dr
    a = wq * wq + wq * wr + wr * wr
    b = 2 * dq * wq + dq * wr + dr * wq + 2 * dr * wr
    at_start = (a == 0) | (b >= 0)
    at_end = ~at_start & (-b >= 2 * a)
    num = np.where(at_start, c, np.where(at_end, a + b + c, 4 * a * c - b * b))
    den = np.where(at_start | at_end, 1, 4 * a)
    ratio: np.ndarray = num / den
    return ratio


def pair_min_sq(a0: Coord, a1: Coord, b0: Coord, b1: Coord) -> Fraction:
    """Exact squared minimum distance of ``a0 → a1`` and ``b0 → b1`` flown in one step.

    Axial coordinates; ``a1 == a0`` is an aircraft that stays put for the step.
    """
    return min_sq_fraction(a0[0] - b0[0], a0[1] - b0[1],
                           (a1[0] - a0[0]) - (b1[0] - b0[0]), (a1[1] - a0[1]) - (b1[1] - b0[1]))


def step_min_sq(
    coords: Sequence[Coord], before: Sequence[int | None], after: Sequence[int | None]
) -> tuple[Fraction, tuple[int, int]] | None:
    """The closest pair of one step: ``(squared distance, (i, j))``, or ``None`` (< 2 flying).

    ``before[k]`` is aircraft ``k``'s vertex id at ``t`` (``None``: not airborne at ``t``)
    and ``after[k]`` its vertex at ``t + 1`` before landing (its destination if it lands;
    ``before[k]`` if it stays put).  Ties go to the smallest pair ``(i, j)``.
    Complexity :math:`O(N^2)`.
    """
    best_num, best_den, pair = -1, 1, (-1, -1)
    n = len(before)
    for i in range(n):
        bi = before[i]
        if bi is None:
            continue
        ai = after[i]
        assert ai is not None  # airborne at t: a vertex at t + 1 (before landing)
        (iq0, ir0), (iq1, ir1) = coords[bi], coords[ai]
        for j in range(i + 1, n):
            bj = before[j]
            if bj is None:
                continue
            aj = after[j]
            assert aj is not None
            (jq0, jr0), (jq1, jr1) = coords[bj], coords[aj]
            num, den = min_sq_parts(iq0 - jq0, ir0 - jr0, (iq1 - iq0) - (jq1 - jq0), (ir1 - ir0) - (jr1 - jr0))
            if best_num < 0 or num * best_den < best_num * den:  # exact: no Fraction per pair
                best_num, best_den, pair = num, den, (i, j)
    return None if best_num < 0 else (Fraction(best_num, best_den), pair)


def closer_than(d2: Fraction | float, min_distance: float) -> bool:
    """The min-distance rule (``check-safety --min-distance D``): ``√d2 < D``.

    Decided as ``float(d2) < D·D`` in IEEE double, the comparison the compiled kernel
    makes, so that every engine draws the line at the same place.
    """
    return float(d2) < min_distance * min_distance


def distance(d2: Fraction | float | None) -> float | None:
    """Edge lengths from a squared distance (``None`` stays ``None``)."""
    return None if d2 is None else math.sqrt(float(d2))


def parse_min_distance(text: str | float, *, name: str = "{min_distance}") -> float:
    """``D`` of ``--min-distance D``: a number with ``0 < D ≤ 1``; :class:`OptionError` otherwise.

    ``name`` is how the message names the option, in braces (``{min_distance}``: the reader of
    the error spells it, :func:`models.errors.name_options`).

    One edge is the most the rule can ask: two aircraft on adjacent vertices are one edge
    apart, so a larger ``D`` would make every following and every parallel flight a loss.
    """
    from .errors import OptionError

    try:
        value = float(text)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a number of edge lengths in (0, 1], got {text!r}") from None
    if not (0.0 < value <= 1.0):  # NaN fails both comparisons
        raise OptionError(f"{name} must be in (0, 1] edge lengths, got {text!r}")
    return value
