"""The kernel's continuous margins: closest approach per step, and the min-distance rule.

Compiled from :func:`models.geometry.min_sq_parts` itself (numba compiles the plain
Python function), so the kernel's squared distances are the reference's ``num / den``
bit for bit.  :func:`fly_rows <checkers.explore.kernel.nominal.fly_rows>` calls
:func:`step_closest` once per step when ``--margins`` (or a min-distance rule) asks for
it; nothing else of the kernel knows any geometry.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from models.geometry import min_sq_parts

__all__ = ["pair_sq", "step_closest", "coordinate_tables"]

_parts = njit(cache=True, nogil=True, inline="always")(min_sq_parts)


@njit(cache=True, nogil=True, inline="always")
def pair_sq(pi, ui, pj, uj, cq, cr):
    """Squared closest approach of ``pi → ui`` and ``pj → uj`` (vertex ids) in one step."""
    num, den = _parts(cq[pi] - cq[pj], cr[pi] - cr[pj], (cq[ui] - cq[pi]) - (cq[uj] - cq[pj]),
                      (cr[ui] - cr[pi]) - (cr[uj] - cr[pj]))
    return num / den


#: √3/2: the closest two lattice points at hex distance m are m·√3/2 apart.
_HALF_ROOT3 = 0.8660254037844386


@njit(cache=True, nogil=True, inline="always")
def step_closest(n, air, pos, arr, cq, cr, thr, cutoff):
    """``(smallest squared distance, any pair below thr)`` over the airborne pairs of a step.

    ``inf`` with fewer than two airborne; ``thr <= 0`` is no rule.  A pair that cannot come
    below ``cutoff`` (squared) is skipped: at hex distance ``m ≥ 3`` at ``t`` two aircraft
    stay ``≥ m·√3/2 − 2`` apart (each moves at most one edge; proofs/margin.py's far lemma),
    so with ``cutoff`` = the run's closest approach so far (and the rule's ``thr``) the
    result is still exact where it matters: the run's minimum and the rule.  The value
    returned is then the step's minimum over the pairs not skipped (``≥ cutoff`` when all
    are).  :math:`O(N^2)`; pairs are compared as exact fractions (cross-multiplied integers),
    one division per step (and one per pair under a rule).
    """
    bnum = -1
    bden = 1
    below = False
    for i in range(n):
        if not air[i]:
            continue
        pi = pos[i]
        ui = arr[i]
        for j in range(i + 1, n):
            if not air[j]:
                continue
            pj = pos[j]
            uj = arr[j]
            dq = cq[pi] - cq[pj]
            dr = cr[pi] - cr[pj]
            m = max(abs(dq), abs(dr), abs(dq + dr))
            if m >= 3:
                low = m * _HALF_ROOT3 - 2.0
                if low * low > cutoff * (1.0 + 1e-12):  # cannot matter: skipped (margin for rounding)
                    continue
            num, den = _parts(dq, dr, (cq[ui] - cq[pi]) - (cq[uj] - cq[pj]), (cr[ui] - cr[pi]) - (cr[uj] - cr[pj]))
            if bnum < 0 or num * bden < bnum * den:
                bnum = num
                bden = den
            if thr > 0 and num / den < thr:
                below = True
    if bnum < 0:
        return np.inf, below
    return bnum / bden, below


def coordinate_tables(lattice) -> tuple[np.ndarray, np.ndarray]:
    """``(q, r)`` per vertex id, as int64 arrays (the kernel's view of the planar embedding)."""
    coords = np.asarray(lattice.coords, dtype=np.int64).reshape(-1, 2)
    return np.ascontiguousarray(coords[:, 0]), np.ascontiguousarray(coords[:, 1])
