"""The airspace: a finite set of vertices of the triangular lattice (SPEC §1).

Vertices are axial coordinates ``(q, r)``; a vertex's *id* is its rank when the vertices
are sorted by ``(r, q)``.  All hot tables (neighbours, distances) are flat tuples of ints
indexed by id, so that the simulators and the explorer never hash coordinates.
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator

if TYPE_CHECKING:
    import networkx

from .errors import LatticeError

__all__ = [
    "DIRECTIONS",
    "DIRECTION_NAMES",
    "NO_VERTEX",
    "Lattice",
    "parse_lattice",
    "hex_lattice",
    "para_lattice",
    "turn",
    "turn_right",
    "turn_left",
]

#: Axial offsets of the six directions; index ``d`` heads ``60·d`` degrees CCW from East.
DIRECTIONS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1))
DIRECTION_NAMES: tuple[str, ...] = ("E", "NE", "NW", "W", "SW", "SE")

#: Marker in neighbour tables for "this direction leaves the lattice".
NO_VERTEX = -1

Coord = tuple[int, int]


def turn(d: int, steps: int) -> int:
    """Direction ``d`` turned by ``steps`` × 60° (positive is left / counter-clockwise)."""
    return (d + steps) % 6


def turn_right(d: int, steps: int = 1) -> int:
    """Direction ``d`` turned right (clockwise) by ``steps`` × 60°."""
    return (d - steps) % 6


def turn_left(d: int, steps: int = 1) -> int:
    """Direction ``d`` turned left (counter-clockwise) by ``steps`` × 60°."""
    return (d + steps) % 6


@dataclass(frozen=True, eq=False)
class Lattice:
    """A connected finite set of triangular-lattice vertices.

    Parameters
    ----------
    spec : str
        The text the lattice was built from (``"hex:2"``, ``"para:4x3"``, a file path);
        written into results and traces so a run can be repeated.
    coords : iterable of (q, r)
        The vertices, in any order; they are stored sorted by ``(r, q)``.

    Notes
    -----
    Construction is :math:`O(V^2)` (all-pairs BFS for the distance table); every query
    afterwards is :math:`O(1)`.  The BFS is hand-written rather than networkx's: the
    lattice is built by every command, every worker process and thousands of times by the
    hypothesis kit, and importing networkx alone costs more (~0.5 s) than all of those
    BFS on the paper's lattice; :meth:`to_networkx` gives the graph for graph algorithms
    (tests pin the table to ``networkx.all_pairs_shortest_path_length``).  Two lattices are equal when they have the same vertices.

    Raises
    ------
    LatticeError
        If the set is empty, has a duplicate or non-integer coordinate, or is disconnected.
    """

    spec: str
    # Not in the repr: a V-long coordinate dump buries hypothesis's falsifying examples.
    coords: tuple[Coord, ...] = field(repr=False)
    _index: dict[Coord, int] = field(init=False, repr=False)
    #: ``neighbours[v * 6 + d]``: id of the vertex one step from ``v`` in direction ``d``,
    #: or :data:`NO_VERTEX`.
    neighbours: tuple[int, ...] = field(init=False, repr=False)
    #: ``distances[u * V + v]``: shortest-path length in the lattice graph.
    distances: tuple[int, ...] = field(init=False, repr=False)
    #: Per-lattice memo for derived tables (navigation, ...); never part of equality.
    cache: dict[object, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        coords = _validated_coords(self.coords, self.spec)
        object.__setattr__(self, "coords", coords)
        index = {c: i for i, c in enumerate(coords)}
        object.__setattr__(self, "_index", index)
        nbrs = []
        for q, r in coords:
            for dq, dr in DIRECTIONS:
                nbrs.append(index.get((q + dq, r + dr), NO_VERTEX))
        object.__setattr__(self, "neighbours", tuple(nbrs))
        object.__setattr__(self, "distances", self._all_pairs_distances())

    # -- identity -----------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        return isinstance(other, Lattice) and self.coords == other.coords

    def __hash__(self) -> int:
        return hash(self.coords)

    def __len__(self) -> int:
        return len(self.coords)

    def _repr_pretty_(self, printer: Any, cycle: bool) -> None:
        # IPython/hypothesis pretty-printer hook: the spec, not V coordinate pairs.
        printer.text(repr(self))

    @property
    def size(self) -> int:
        """Number of vertices ``V``."""
        return len(self.coords)

    # -- queries ------------------------------------------------------------------
    def vertex(self, q: int, r: int) -> int:
        """Id of vertex ``(q, r)``; :class:`LatticeError` if it is not in the lattice."""
        try:
            return self._index[(q, r)]
        except KeyError:
            raise LatticeError(f"vertex ({q}, {r}) is not in lattice {self.spec}") from None

    def has(self, q: int, r: int) -> bool:
        """Whether ``(q, r)`` is a vertex of the lattice."""
        return (q, r) in self._index

    def neighbour(self, v: int, d: int) -> int:
        """Vertex one edge from ``v`` in direction ``d``, or :data:`NO_VERTEX`."""
        return self.neighbours[v * 6 + d]

    def dist(self, u: int, v: int) -> int:
        """Shortest-path length (in edges) between vertex ids ``u`` and ``v``."""
        return self.distances[u * len(self.coords) + v]

    def direction(self, u: int, v: int) -> int:
        """The direction of edge ``u → v``; :class:`LatticeError` if they are not adjacent."""
        for d in range(6):
            if self.neighbours[u * 6 + d] == v:
                return d
        raise LatticeError(f"{self.coords[u]} and {self.coords[v]} are not adjacent")

    def directions_from(self, v: int) -> Iterator[int]:
        """Directions whose neighbour is in the lattice, in index order."""
        base = v * 6
        return (d for d in range(6) if self.neighbours[base + d] != NO_VERTEX)

    def to_networkx(self) -> networkx.Graph:
        """The lattice as an undirected :class:`networkx.Graph` on vertex ids."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(len(self.coords)))
        for v in range(len(self.coords)):
            for d in range(3):  # each undirected edge once
                u = self.neighbours[v * 6 + d]
                if u != NO_VERTEX:
                    g.add_edge(v, u)
        return g

    def to_json(self) -> dict[str, list[list[int]]]:
        """``{"vertices": [[q, r], ...]}``, the lattice-file format."""
        return {"vertices": [list(c) for c in self.coords]}

    # -- construction helpers -----------------------------------------------------
    def _all_pairs_distances(self) -> tuple[int, ...]:
        n = len(self.coords)
        table = [0] * (n * n)
        for s in range(n):
            seen = [-1] * n
            seen[s] = 0
            todo = deque([s])
            while todo:
                u = todo.popleft()
                for d in range(6):
                    w = self.neighbours[u * 6 + d]
                    if w != NO_VERTEX and seen[w] < 0:
                        seen[w] = seen[u] + 1
                        todo.append(w)
            if s == 0 and min(seen) < 0:
                raise LatticeError(self._disconnected(lost=self.coords[seen.index(-1)]))
            table[s * n : (s + 1) * n] = seen
        return tuple(table)

    def _disconnected(self, *, lost: Coord) -> str:
        # Only on the error path: networkx costs ~0.5 s to import, more than building
        # every lattice of a run, so the BFS above stays hand-written (one per source
        # over a flat table) and networkx describes what is wrong.
        import networkx as nx

        parts = sorted(nx.connected_components(self.to_networkx()), key=lambda c: (-len(c), min(c)))
        sizes = ", ".join(str(len(c)) for c in parts[:5]) + (", ..." if len(parts) > 5 else "")
        return (f"lattice {self.spec} is disconnected: {len(parts)} components of {sizes} vertices; "
                f"vertex {lost} cannot be reached from {self.coords[0]}")


def _validated_coords(coords: Iterable[Any], spec: str) -> tuple[Coord, ...]:
    out: list[Coord] = []
    seen: set[Coord] = set()
    for item in coords:
        if (
            not isinstance(item, (list, tuple))
            or len(item) != 2
            or not all(isinstance(x, int) and not isinstance(x, bool) for x in item)
        ):
            raise LatticeError(f"lattice {spec}: vertex {item!r} is not a pair of integers [q, r]")
        c = (int(item[0]), int(item[1]))
        if c in seen:
            raise LatticeError(f"lattice {spec}: duplicate vertex {list(c)}")
        seen.add(c)
        out.append(c)
    if not out:
        raise LatticeError(f"lattice {spec} is empty")
    out.sort(key=lambda c: (c[1], c[0]))
    return tuple(out)


def hex_lattice(radius: int) -> Lattice:
    """``hex:R``: every ``(q, r)`` with ``max(|q|, |r|, |q + r|) ≤ R`` (3R² + 3R + 1 vertices)."""
    if radius < 0:
        raise LatticeError(f"hex:{radius}: the radius must be ≥ 0")
    coords = [
        (q, r)
        for r in range(-radius, radius + 1)
        for q in range(-radius, radius + 1)
        if abs(q + r) <= radius
    ]
    return Lattice(f"hex:{radius}", tuple(coords))


def para_lattice(width: int, height: int) -> Lattice:
    """``para:WxH``: every ``(q, r)`` with ``0 ≤ q < W`` and ``0 ≤ r < H``."""
    if width < 1 or height < 1:
        raise LatticeError(f"para:{width}x{height}: width and height must be ≥ 1")
    return Lattice(
        f"para:{width}x{height}", tuple((q, r) for r in range(height) for q in range(width))
    )


_HEX = re.compile(r"hex:(\d+)")
_PARA = re.compile(r"para:(\d+)x(\d+)")
#: Keeps a typo such as ``hex:200000`` from allocating a V² distance table for minutes.
#: The table is built in O(V²) Python steps: hex:30 (2,791 vertices) took 19 s and 138 MiB
#: (measured on a shared machine), so 20,000 meant hours and gigabytes; 4,000 is about a minute.
MAX_VERTICES = 4_000


def parse_lattice(spec: str) -> Lattice:
    """Build a lattice from ``hex:R``, ``para:WxH`` or the path of a JSON vertex file.

    The JSON file is either a list of ``[q, r]`` or ``{"vertices": [[q, r], ...]}``;
    obstacles are simply absent vertices.

    Raises
    ------
    LatticeError
        For an unknown shape, an unreadable or malformed file, or an invalid vertex set.
    """
    spec = spec.strip()
    if m := _HEX.fullmatch(spec):
        radius = int(m.group(1))
        if 3 * radius * radius + 3 * radius + 1 > MAX_VERTICES:
            raise LatticeError(f"lattice {spec} is too large (over {MAX_VERTICES} vertices)")
        return hex_lattice(radius)
    if m := _PARA.fullmatch(spec):
        w, h = int(m.group(1)), int(m.group(2))
        if w * h > MAX_VERTICES:
            raise LatticeError(f"lattice {spec} is too large (over {MAX_VERTICES} vertices)")
        return para_lattice(w, h)
    if spec.startswith(("hex:", "para:")) or ":" in spec and not Path(spec).exists():
        raise LatticeError(
            f"unknown lattice shape {spec!r} (expected hex:R, para:WxH or a JSON vertex file)"
        )
    path = Path(spec)
    if not path.is_file():
        raise LatticeError(
            f"unknown lattice {spec!r}: not hex:R, para:WxH, nor an existing JSON file"
        )
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise LatticeError(f"cannot read lattice file {spec}: {exc}") from None
    from .jsontext import loads  # duplicate keys, numbers too long, [[[[... (json recurses per level)

    data = loads(text, what=f"lattice file {spec}", kind="vertex list", error=LatticeError)
    if isinstance(data, dict):
        if set(data) - {"vertices", "name", "description"} or "vertices" not in data:
            raise LatticeError(
                f'lattice file {spec} must be a list of [q, r] or {{"vertices": [[q, r], ...]}}'
            )
        data = data["vertices"]
    if not isinstance(data, list):
        raise LatticeError(f"lattice file {spec} must hold a list of [q, r] vertices")
    if len(data) > MAX_VERTICES:
        raise LatticeError(f"lattice file {spec} is too large (over {MAX_VERTICES} vertices)")
    return Lattice(spec, tuple(data))
