"""Space-time plans: one path per aircraft through the time-expanded lattice (SPEC §7).

A *plan* gives every aircraft its vertex at ``t = 0, 1, …`` up to and including its
landing time (the last vertex is its destination, visited nowhere before).  It is the
strategic resolver's answer and the object the MIP, the shortest-path shortcut and the
prioritised planner all produce, so they can be checked against one another.

The dynamics are those of :mod:`models.dynamics`: one edge per step — or, for plans made
with holds (SPEC §11), a step on the same vertex, flown as :data:`~models.state.HOLD` —, landing
on first arrival removes the aircraft, separation by :func:`models.dynamics.pair_conflict`
(same vertex — a landing aircraft counts — or a swap).

Why the shortcut is exact: every aircraft moves one edge per step, so it cannot land
before ``dist(origin, destination)``; hence ``Σ dist`` is a lower bound of the sum of
landing times of *every* plan, and a conflict-free plan of shortest paths attains it, so
it is optimal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Sequence

from models.dynamics import pair_conflict
from models.lattice import NO_VERTEX, Lattice
from models.state import HOLD, Moves, State
from models.traffic import Configuration

__all__ = [
    "Plan",
    "plan_conflict",
    "plan_is_valid",
    "shortest_paths",
    "shortest_path_plan",
    "prioritised_plan",
    "without_cycles",
    "plan_moves",
    "plan_following_moves",
]

Path = tuple[int, ...]


@dataclass(frozen=True)
class Plan:
    """``paths[k]``: aircraft ``k``'s vertices at ``t = 0 … landing``."""

    paths: tuple[Path, ...]

    @property
    def landing_times(self) -> tuple[int, ...]:
        return tuple(len(p) - 1 for p in self.paths)

    @property
    def total(self) -> int:
        """Sum of landing times: the strategic objective (= Σ flown of a safe run)."""
        return sum(len(p) - 1 for p in self.paths)

    def at(self, k: int, t: int) -> int | None:
        """Aircraft ``k``'s vertex at ``t``, ``None`` once it has landed."""
        path = self.paths[k]
        return path[t] if t < len(path) else None


def _pair_conflict_at(a: Path, b: Path, t: int) -> str | None:
    """Conflict of two paths in step ``t-1 → t`` (both must be airborne at ``t-1``)."""
    return pair_conflict(a[t - 1], a[t], b[t - 1], b[t])


def plan_conflict(plan: Plan) -> tuple[int, int, int, str] | None:
    """The first ``(t, i, j, kind)`` where two paths lose separation, else ``None``.

    Complexity :math:`O(T·N^2)`.
    """
    paths = plan.paths
    horizon = max((len(p) for p in paths), default=0)
    for t in range(1, horizon):
        for i in range(len(paths)):
            if len(paths[i]) <= t:
                continue
            for j in range(i + 1, len(paths)):
                if len(paths[j]) > t and (kind := _pair_conflict_at(paths[i], paths[j], t)):
                    return (t, i, j, kind)
    return None


def plan_is_valid(lattice: Lattice, configuration: Configuration, plan: Plan, *, fuel: int | None = None,
                  holds: bool = False) -> bool:
    """Whether ``plan`` flies ``configuration`` by the rules: edges (and, with ``holds``, steps
    on the same vertex), first-arrival landing, separation, fuel."""
    if len(plan.paths) != configuration.n:
        return False
    for path, fp in zip(plan.paths, configuration.plans):
        if not path or path[0] != fp.origin or path[-1] != fp.destination or fp.destination in path[:-1]:
            return False
        if fuel is not None and len(path) - 1 > fuel:
            return False
        if any(v not in _neighbours(lattice, u) and not (holds and u == v) for u, v in zip(path, path[1:])):
            return False
    return plan_conflict(plan) is None


def _neighbours(lattice: Lattice, v: int) -> tuple[int, ...]:
    return tuple(w for w in lattice.neighbours[v * 6 : v * 6 + 6] if w != NO_VERTEX)


def shortest_paths(lattice: Lattice, origin: int, destination: int) -> Iterator[Path]:
    """Every shortest path ``origin → destination``, neighbours in direction order.

    Deterministic order; lazily generated.  A shortest path never visits its
    destination early, so each is a legal flight.
    """
    dist = lattice.dist
    nbrs = lattice.neighbours

    def extend(path: list[int]) -> Iterator[Path]:
        v = path[-1]
        if v == destination:
            yield tuple(path)
            return
        here = dist(v, destination)
        for d in range(6):
            w = nbrs[v * 6 + d]
            if w != NO_VERTEX and dist(w, destination) == here - 1:
                path.append(w)
                yield from extend(path)
                path.pop()

    return extend([origin])


def _clashes(path: Path, fixed: Sequence[Path]) -> bool:
    """Whether ``path`` loses separation with any of ``fixed`` at any step."""
    for other in fixed:
        for t in range(1, min(len(path), len(other))):
            if _pair_conflict_at(path, other, t):
                return True
    return False


def shortest_path_plan(
    lattice: Lattice, configuration: Configuration, *, max_paths: int = 10_000
) -> tuple[Plan | None, bool]:
    """A conflict-free combination of shortest paths, if one exists.

    Depth-first over aircraft in canonical order, each trying its shortest paths in
    :func:`shortest_paths` order.  Returns ``(plan, exhausted)``: ``plan`` is ``None``
    when no combination was found, and ``exhausted`` tells whether the search covered
    every combination (``False`` when it stopped after ``max_paths`` path trials, so a
    ``None`` then proves nothing).  A plan found is optimal (module docstring).

    Complexity: at most ``max_paths`` trials of :math:`O(N·d)` each.
    """
    options = [tuple(shortest_paths(lattice, p.origin, p.destination)) for p in configuration.plans]
    chosen: list[Path] = []
    trials = 0

    def place(k: int) -> bool:
        nonlocal trials
        if k == len(options):
            return True
        for path in options[k]:
            trials += 1
            if trials > max_paths:
                return False
            if not _clashes(path, chosen):
                chosen.append(path)
                if place(k + 1):
                    return True
                chosen.pop()
        return False

    found = place(0)
    return (Plan(tuple(chosen)) if found else None), trials <= max_paths


def prioritised_plan(
    lattice: Lattice, configuration: Configuration, *, order: Sequence[int], horizon: int
) -> Plan | None:
    """Prioritised planning: each aircraft in ``order`` takes its earliest landing
    that keeps separation from the paths already fixed (breadth-first in space-time).

    A quick feasible plan, hence an upper bound of the optimum; ``None`` when some
    aircraft finds no path landing by ``horizon``.  Complexity :math:`O(N·V·T·6)` per
    aircraft, checks against the fixed paths included.
    """
    nbrs = lattice.neighbours
    fixed: dict[int, Path] = {}
    for k in order:
        o, dest = configuration.plans[k].origin, configuration.plans[k].destination
        others = list(fixed.values())
        # parent[(v, t)] = vertex at t-1; breadth first by t gives the earliest landing.
        layer = {o: None}
        parents: list[dict[int, int | None]] = [layer]
        landed = False
        for t in range(1, horizon + 1):
            nxt: dict[int, int] = {}
            for v in layer:
                for d in range(6):
                    w = nbrs[v * 6 + d]
                    if w == NO_VERTEX or w in nxt:
                        continue
                    if any(len(p) > t and pair_conflict(p[t - 1], p[t], v, w) for p in others):
                        continue
                    nxt[w] = v
            # Landing removes the aircraft: the destination has no successors.
            layer = {w: v for w, v in nxt.items()}
            parents.append(layer)
            if dest in layer:
                landed = True
                break
            layer.pop(dest, None)
            if not layer:
                break
        if not landed:
            return None
        path = [dest]
        for t in range(len(parents) - 1, 0, -1):
            path.append(parents[t][path[-1]])
        fixed[k] = tuple(reversed(path))
    return Plan(tuple(fixed[k] for k in range(configuration.n)))


def without_cycles(plan: Plan) -> Plan:
    """``plan`` with every repeated collective position cut out (still valid, landings earlier).

    If the airborne aircraft are at the same vertices at ``t1 < t2``, the plan can jump
    from ``t1`` straight to ``t2``'s continuation: every step of the result is a step of
    ``plan``, so edges and separation hold, and every later landing comes earlier.  An
    optimal plan has no such repetition; a time-limited incumbent may.  The result never
    repeats a collective state, which the simulator would take for a livelock, and its
    joint positions identify the time step (what :func:`plan_moves` relies on).
    """
    paths = [list(p) for p in plan.paths]
    while True:
        seen: dict[tuple[int | None, ...], int] = {}
        cut = None
        for t in range(max(len(p) for p in paths)):
            joint = tuple(_airborne_at(p, t) for p in paths)
            if joint in seen:
                cut = (seen[joint], t)
                break
            seen[joint] = t
        if cut is None:
            return Plan(tuple(tuple(p) for p in paths))
        t1, t2 = cut
        paths = [p[:t1] + p[t2:] if len(p) - 1 > t2 else p for p in paths]


def _airborne_at(path: Sequence[int], t: int) -> int | None:
    # The collective state after landing: an aircraft at its destination is gone.
    return path[t] if t < len(path) - 1 else None


def _move(lattice: Lattice, v: int, w: int) -> int:
    """The move from ``v`` to ``w``: a direction, or :data:`HOLD` for a waiting step (SPEC §11)."""
    return HOLD if v == w else lattice.direction(v, w)


def plan_moves(lattice: Lattice, plan: Plan) -> dict[tuple[int | None, ...], Moves]:
    """The plan as a policy table: airborne positions at each ``t`` → everyone's move.

    The keys are distinct when the plan has no cycles (:func:`without_cycles`), so the
    positions alone tell the time step.  Complexity :math:`O(T·N)`.
    """
    table: dict[tuple[int | None, ...], Moves] = {}
    for t in range(max(len(p) for p in plan.paths) - 1):
        positions = tuple(_airborne_at(p, t) for p in plan.paths)
        table[positions] = tuple(
            None if v is None else _move(lattice, v, path[t + 1]) for v, path in zip(positions, plan.paths)
        )
    return table


def plan_following_moves(lattice: Lattice, plan: Plan):
    """``(state, progress) -> moves``: each aircraft flies its plan by its own progress.

    Aircraft ``k`` at ``progress[k] = c`` (its undelayed steps so far) flies the plan's
    ``c``-th move, from ``paths[k][c]`` to ``paths[k][c + 1]`` (SPEC §10, plan-following).
    An aircraft that is not at ``paths[k][c]`` is off its plan (a non-compliant one) and
    gets ``None``: its flown move is decided elsewhere.  Complexity :math:`O(N)` a call.
    """
    paths = plan.paths

    def moves(state: State, progress: Sequence[int]) -> Moves:
        out: list[int | None] = []
        for k, v in enumerate(state.positions):
            c = progress[k]
            path = paths[k]
            if v is None or c + 1 >= len(path) or path[c] != v:
                out.append(None)
            else:
                out.append(_move(lattice, v, path[c + 1]))
        return tuple(out)

    return moves
