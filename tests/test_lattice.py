import json

import pytest

from models.errors import LatticeError
from models.lattice import DIRECTIONS, NO_VERTEX, hex_lattice, para_lattice, parse_lattice, turn_left, turn_right


def test_hex2_is_the_papers_19_vertex_lattice():
    lat = parse_lattice("hex:2")
    assert lat.size == 19
    # ids sorted by (r, q): the first row is r = -2, q = 0..2
    assert lat.coords[:3] == ((0, -2), (1, -2), (2, -2))
    assert lat.coords[-3:] == ((-2, 2), (-1, 2), (0, 2))
    assert lat.vertex(0, 0) == 9
    interior = [v for v in range(lat.size) if all(lat.neighbour(v, d) != NO_VERTEX for d in range(6))]
    assert len(interior) == 7  # the centre and its ring


@pytest.mark.parametrize("radius, size", [(0, 1), (1, 7), (2, 19), (3, 37), (5, 91)])
def test_hex_sizes(radius, size):
    assert hex_lattice(radius).size == size


def test_para_shape_and_distances():
    lat = parse_lattice("para:4x3")
    assert lat.size == 12
    assert lat.dist(lat.vertex(0, 0), lat.vertex(3, 2)) == 5  # no diagonal shortcut that way
    assert lat.dist(lat.vertex(3, 0), lat.vertex(0, 2)) == 3  # the NW diagonal is an edge direction


def test_distance_is_hex_distance_on_convex_shapes():
    lat = hex_lattice(3)
    for u in range(lat.size):
        for v in range(lat.size):
            (q0, r0), (q1, r1) = lat.coords[u], lat.coords[v]
            dq, dr = q1 - q0, r1 - r0
            assert lat.dist(u, v) == max(abs(dq), abs(dr), abs(dq + dr))


def test_obstacles_make_graph_distance_longer(tmp_path):
    # a wall across hex:2 with one gap forces a detour
    full = hex_lattice(2)
    wall = {(0, 0), (1, -1), (2, -2), (-1, 1)}
    f = tmp_path / "walled.json"
    f.write_text(json.dumps({"vertices": [list(c) for c in full.coords if c not in wall]}))
    lat = parse_lattice(str(f))
    assert lat.size == 15
    a, b = lat.vertex(-1, 0), lat.vertex(1, 0)
    assert full.dist(full.vertex(-1, 0), full.vertex(1, 0)) == 2
    assert lat.dist(a, b) > 2


def test_turns_and_directions():
    assert turn_right(0) == 5 and turn_left(5) == 0 and turn_right(2, 2) == 0
    assert DIRECTIONS[1] == (0, 1) and DIRECTIONS[5] == (1, -1)
    lat = hex_lattice(1)
    c = lat.vertex(0, 0)
    assert sorted(lat.directions_from(c)) == list(range(6))
    assert lat.direction(c, lat.vertex(-1, 1)) == 2


def test_networkx_view_matches_tables():
    lat = parse_lattice("hex:2")
    g = lat.to_networkx()
    assert g.number_of_nodes() == 19 and g.number_of_edges() == 42


@pytest.mark.parametrize("spec, vertices", [("hex:1", 7), ("hex:2", 19), ("hex:3", 37), ("para:5x4", 20)])
def test_distance_table_is_networkx_shortest_paths(spec, vertices):
    # The hand-written BFS (kept for construction speed) against networkx's, pair by pair.
    import networkx as nx

    lat = parse_lattice(spec)
    nx_dist = dict(nx.all_pairs_shortest_path_length(lat.to_networkx()))
    pairs = [(u, v) for u in range(lat.size) for v in range(lat.size)]
    assert len(pairs) == vertices**2
    assert [lat.dist(u, v) for u, v in pairs] == [nx_dist[u][v] for u, v in pairs]


def test_disconnected_lattice_names_its_components(tmp_path):
    f = tmp_path / "islands.json"
    f.write_text("[[0, 0], [1, 0], [0, 1], [5, 5], [6, 5], [9, 9]]")
    with pytest.raises(LatticeError, match=r"disconnected: 3 components of 3, 2, 1 vertices; vertex \(5, 5\)"):
        parse_lattice(str(f))


@pytest.mark.parametrize(
    "spec, words",
    [
        ("hexagon:2", "unknown lattice"),
        ("hex:x", "unknown lattice shape"),
        ("para:3", "unknown lattice shape"),
        ("para:0x3", "must be ≥ 1"),
        ("hex:500", "too large"),
        ("/no/such/file.json", "unknown lattice"),
    ],
)
def test_bad_specs_are_named(spec, words):
    with pytest.raises(LatticeError, match=words):
        parse_lattice(spec)


@pytest.mark.parametrize(
    "content, words",
    [
        ("[]", "empty"),
        ("[[0, 0], [0, 0]]", "duplicate vertex"),
        ("[[0, 0], [1.5, 0]]", "not a pair of integers"),
        ("[[0, 0], [5, 5]]", "disconnected"),
        ("{not json", "not valid JSON"),
        ('{"verts": []}', "must be a list"),
        ('"hex"', "list of"),
    ],
)
def test_bad_lattice_files_are_named(tmp_path, content, words):
    f = tmp_path / "lat.json"
    f.write_text(content)
    with pytest.raises(LatticeError, match=words):
        parse_lattice(str(f))


def test_plain_list_file(tmp_path):
    f = tmp_path / "tri.json"
    f.write_text("[[0, 0], [1, 0], [0, 1]]")
    lat = parse_lattice(str(f))
    assert lat.size == 3 and lat.dist(0, 2) == 1
    assert lat == parse_lattice(str(f)) and lat != para_lattice(2, 2)
