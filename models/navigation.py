"""Navigation: the nominal move of a free-flying aircraft (SPEC §4).

Defined once here and read by every resolver, the explorer and (through the same
tables) the SMT encoding.  The rule:

* ``D*`` = directions from ``p`` whose neighbour is in the lattice and one closer to
  ``dest``;
* at ``t = 0`` the direction of ``D*`` closest to the Euclidean bearing of ``dest``,
  exact ties going to the one clockwise of the bearing;
* afterwards keep heading ``h`` if it is in ``D*``, else the smallest turn from ``h``,
  ties to the right (a 180° turn counts as right).

All ties are decided in integer arithmetic: with a direction written as
``2·u_d = (a_d, b_d·√3)`` and the doubled bearing as ``(X, Y·√3)`` where
``X = 2·dq + dr`` and ``Y = dr``, the dot product is ``a_d·X + 3·b_d·Y`` and the sign of
the cross product ``bearing × u_d`` is the sign of ``X·b_d − Y·a_d``.
"""

from __future__ import annotations

from .lattice import NO_VERTEX, Lattice

__all__ = [
    "closer_directions",
    "initial_direction",
    "nominal_direction",
    "turn_key",
    "nav_table",
    "initial_table",
    "is_initial_tie",
    "nominal_path",
]

# (a_d, b_d) with 2·u_d = (a_d, b_d·√3).
_UNIT2 = ((2, 0), (1, 1), (-1, 1), (-2, 0), (-1, -1), (1, -1))


def closer_directions(lattice: Lattice, p: int, dest: int) -> tuple[int, ...]:
    """``D*``: directions from ``p`` to an in-lattice neighbour one closer to ``dest``."""
    here = lattice.dist(p, dest)
    out = []
    for d in range(6):
        w = lattice.neighbours[p * 6 + d]
        if w != NO_VERTEX and lattice.dist(w, dest) == here - 1:
            out.append(d)
    return tuple(out)


def _bearing(lattice: Lattice, p: int, dest: int) -> tuple[int, int]:
    (q0, r0), (q1, r1) = lattice.coords[p], lattice.coords[dest]
    dq, dr = q1 - q0, r1 - r0
    return 2 * dq + dr, dr


def _initial_key(d: int, X: int, Y: int) -> tuple[int, int]:
    a, b = _UNIT2[d]
    dot = a * X + 3 * b * Y
    clockwise = X * b - Y * a < 0  # u_d lies clockwise of the bearing
    return (-dot, 0 if clockwise else 1)


def initial_direction(lattice: Lattice, p: int, dest: int) -> int:
    """The first nominal move at ``t = 0`` (rule 1 of SPEC §4).

    Raises ``ValueError`` if ``p == dest`` (an aircraft at its destination has landed).
    """
    cands = closer_directions(lattice, p, dest)
    if not cands:
        raise ValueError(f"no move from {lattice.coords[p]} brings it closer to itself")
    X, Y = _bearing(lattice, p, dest)
    return min(cands, key=lambda d: _initial_key(d, X, Y))


def is_initial_tie(lattice: Lattice, p: int, dest: int) -> bool:
    """Whether two directions of ``D*`` are exactly equally close to the bearing."""
    cands = closer_directions(lattice, p, dest)
    X, Y = _bearing(lattice, p, dest)
    dots = sorted((_initial_key(d, X, Y)[0] for d in cands))
    return len(dots) > 1 and dots[0] == dots[1]


def turn_key(h: int, d: int) -> tuple[int, int]:
    """Sort key of turning from ``h`` to ``d``: (magnitude in 60° steps, 0 right / 1 left).

    A 180° turn counts as right.
    """
    k = (d - h) % 6
    if k == 0:
        return (0, 0)
    if k >= 3:
        return (6 - k, 0)
    return (k, 1)


def nominal_direction(lattice: Lattice, p: int, h: int, dest: int) -> int:
    """``nav(p, h, dest)`` for an aircraft that already has a heading (rule 2)."""
    cands = closer_directions(lattice, p, dest)
    if not cands:
        raise ValueError(f"no move from {lattice.coords[p]} brings it closer to itself")
    if h in cands:
        return h
    return min(cands, key=lambda d: turn_key(h, d))


def nav_table(lattice: Lattice) -> tuple[int, ...]:
    """Flat table ``nav[(p * 6 + h) * V + dest]`` of :func:`nominal_direction`.

    Entries with ``p == dest`` hold -1.  Built once per lattice (:math:`O(36·V^2)`) and
    memoised on it; the hot paths index it instead of calling the function.
    """
    cached = lattice.cache.get("nav")
    if cached is None:
        V = lattice.size
        table = [-1] * (V * 6 * V)
        for p in range(V):
            for dest in range(V):
                if p == dest:
                    continue
                cands = closer_directions(lattice, p, dest)
                for h in range(6):
                    table[(p * 6 + h) * V + dest] = (
                        h if h in cands else min(cands, key=lambda d: turn_key(h, d))
                    )
        cached = lattice.cache["nav"] = tuple(table)
    return cached


def initial_table(lattice: Lattice) -> tuple[int, ...]:
    """Flat table ``init[p * V + dest]`` of :func:`initial_direction` (-1 on the diagonal)."""
    cached = lattice.cache.get("init")
    if cached is None:
        V = lattice.size
        cached = lattice.cache["init"] = tuple(
            -1 if p == dest else initial_direction(lattice, p, dest)
            for p in range(V)
            for dest in range(V)
        )
    return cached


def nominal_path(lattice: Lattice, origin: int, destination: int) -> tuple[int, ...]:
    """Where an aircraft from ``origin`` to ``destination`` is at t = 0, 1, ... flying alone.

    Its nominal moves (SPEC §4: the initial heading, then ``nav``), the destination last
    (at its landing time).  The one definition of a free flight: the hypothesis kit's
    conflict bias and the SMC pair sampler read it.

    Parameters
    ----------
    lattice
        The lattice flown.
    origin, destination
        Vertex ids, different.

    Returns
    -------
    tuple of int
        The vertices at t = 0 (``origin``) to the landing time (``destination``).

    Raises
    ------
    ValueError
        If ``origin == destination`` (no flight).

    Examples
    --------
    >>> from models.lattice import hex_lattice
    >>> lat = hex_lattice(1)
    >>> path = nominal_path(lat, 0, 3)
    >>> path[0], path[-1], len(path) - 1 == lat.dist(0, 3)
    (0, 3, True)
    """
    if origin == destination:
        raise ValueError(f"a flight needs a destination other than its origin {lattice.coords[origin]}")
    V = lattice.size
    nav = nav_table(lattice)
    nbrs = lattice.neighbours
    p, h = origin, initial_table(lattice)[origin * V + destination]
    path = [p]
    while p != destination and len(path) <= 4 * V:  # navigation reaches it; the bound only guards a bug
        h = nav[(p * 6 + h) * V + destination]
        p = nbrs[p * 6 + h]
        path.append(p)
    return tuple(path)
