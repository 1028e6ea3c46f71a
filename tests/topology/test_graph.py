"""FloorGraph: floors by height, stair edges (add, merge, orient), routes, lossless archive."""

from __future__ import annotations

import json

import numpy as np
import pytest

from zonda.errors import InvalidInputError, NoPathError
from zonda.maps import FloorMap
from zonda.topology import FloorGraph, StairEdge


def _path(a, b, n=5):
    return np.linspace(a, b, n)


def test_floors_are_found_by_height_within_the_tolerance():
    g = FloorGraph(floor_match_tolerance_m=0.5)
    f0 = g.add_floor(0.0, None)
    f1 = g.add_floor(3.0, None)
    assert (f0, f1) == (0, 1) and g.floor_ids == [0, 1] and len(g) == 2 and 1 in g
    assert g.find_floor(0.49) == 0
    assert g.find_floor(2.6) == 1
    assert g.find_floor(1.5) is None
    assert g.find_floor(1.5, tolerance_m=1.6) == 0  # nearest when both match
    assert g.base_height(1) == 3.0
    with pytest.raises(InvalidInputError, match=r"base_height_m must differ by at least 0.5 m"):
        g.add_floor(3.2, None)


def test_one_edge_per_stair_and_merging_the_same_stair():
    g = FloorGraph(merge_radius_m=1.0)
    g.add_floor(0.0, None)
    g.add_floor(3.0, None)
    egress, entry = np.array([2.0, 1.5, 0.0]), np.array([6.0, 1.5, 3.0])
    k0 = g.add_edge(0, 1, egress, entry, _path(egress, entry) + np.array([0.0, 0.3, 0.0]))
    long_len = g.edges[0].length_m
    # The same stair walked again, from the other side and with a straighter path: merges.
    k1 = g.add_edge(1, 0, entry + 0.2, egress - 0.2, _path(entry + 0.2, egress - 0.2))
    assert k1 == k0 and len(g.edges) == 1
    assert g.edges[0].length_m < long_len
    # A longer walk of the same stair keeps the shorter recorded path.
    kept = g.edges[0].path.copy()
    g.add_edge(0, 1, egress, entry, _path(egress, entry, 3) + np.array([0.0, 0.9, 0.0]))
    assert np.array_equal(g.edges[0].path, kept)
    # A second staircase between the same floors is a second (parallel) edge.
    side = np.array([0.0, 8.0, 0.0])
    k2 = g.add_edge(0, 1, egress + side, entry + side)
    assert k2 != k0 and len(g.edges) == 2 and g.graph.number_of_edges(0, 1) == 2


def test_edges_store_egress_entry_and_path_and_orient_by_direction():
    g = FloorGraph()
    g.add_floor(0.0, None)
    g.add_floor(3.0, None)
    egress, entry = [2.0, 1.5, 0.0], [6.0, 1.5, 3.0]
    g.add_edge(0, 1, egress, entry, _path(egress, entry)[1:-1])  # ends are added
    (edge,) = g.edges_from(0)
    assert isinstance(edge, StairEdge)
    assert (edge.from_floor, edge.to_floor) == (0, 1)
    assert np.array_equal(edge.egress, egress) and np.array_equal(edge.entry, entry)
    assert np.array_equal(edge.path, _path(egress, entry))
    (back,) = g.edges_from(1)
    assert (back.from_floor, back.to_floor) == (1, 0)
    assert np.array_equal(back.egress, entry) and np.array_equal(back.path, edge.path[::-1])
    assert back.length_m == pytest.approx(edge.length_m)
    assert np.array_equal(back.reversed().path, edge.path)


def _three_floors():
    g = FloorGraph()
    for z in (0.0, 3.0, 6.0):
        g.add_floor(z, None)
    g.add_edge(0, 1, [2.0, 1.5, 0.0], [6.0, 1.5, 3.0])
    g.add_edge(1, 2, [8.0, 1.5, 3.0], [12.0, 1.5, 6.0])
    return g


def test_route_follows_the_stairs_in_order():
    g = _three_floors()
    up = g.route(0, 2)
    assert [(e.from_floor, e.to_floor) for e in up] == [(0, 1), (1, 2)]
    down = g.route(2, 0)
    assert [(e.from_floor, e.to_floor) for e in down] == [(2, 1), (1, 0)]
    assert np.array_equal(down[0].egress, up[1].entry)
    assert g.route(1, 1) == []
    # The shorter of two parallel stairs is used.
    g.add_edge(0, 1, [2.0, 9.0, 0.0], [3.0, 9.0, 3.0])
    assert g.route(0, 1)[0].key == 2
    g.add_floor(9.0, None)
    with pytest.raises(NoPathError, match="no stairs join floor 0 and floor 3"):
        g.route(0, 3)


def test_three_floor_memory_round_trips_exactly(topo, tmp_path):
    world = topo.make_world(3, landing=True)
    g = FloorGraph(floor_match_tolerance_m=0.6, merge_radius_m=0.8)
    maps = [topo.floor_map(world, z) for z in world.floor_heights]
    for z, fmap in zip(world.floor_heights, maps, strict=True):
        g.add_floor(z, fmap)
    rng = np.random.default_rng(0)
    g.add_edge(0, 1, rng.normal(size=3), rng.normal(size=3), rng.normal(size=(7, 3)))
    g.add_edge(2, 1, rng.normal(size=3), rng.normal(size=3), rng.normal(size=(4, 3)))
    g.save(tmp_path / "memory")
    back = FloorGraph.load(tmp_path / "memory")
    assert back.floor_ids == g.floor_ids
    assert back.floor_match_tolerance_m == 0.6 and back.merge_radius_m == 0.8
    for fid in g.floor_ids:
        assert back.base_height(fid) == g.base_height(fid)
        loaded = back.floor_map(fid)
        assert isinstance(loaded, FloorMap)
        assert topo.same_contents(topo.map_contents(loaded), topo.map_contents(g.floor_map(fid)))
        assert loaded.grid == g.floor_map(fid).grid
    assert len(back.edges) == len(g.edges) == 2
    for a, b in zip(g.edges, back.edges, strict=True):
        assert (a.from_floor, a.to_floor, a.key) == (b.from_floor, b.to_floor, b.key)
        for name in ("egress", "entry", "path"):
            x, y = getattr(a, name), getattr(b, name)
            assert x.dtype == y.dtype and np.array_equal(x, y)
    # Saving the loaded memory again writes the same description.
    back.save(tmp_path / "again")
    first = json.loads((tmp_path / "memory" / "graph.json").read_text())
    second = json.loads((tmp_path / "again" / "graph.json").read_text())
    assert first == second
    assert not list((tmp_path / "memory").glob("*.pkl"))


def test_a_custom_map_type_is_archived_with_its_loader(tmp_path):
    class Note:
        def __init__(self, text):
            self.text = text

        def save(self, path):
            path.write_text(self.text)

        @classmethod
        def load(cls, path):
            return cls(path.read_text())

    g = FloorGraph()
    g.add_floor(0.0, Note("ground floor"))
    g.add_floor(3.0, None)
    g.save(tmp_path)
    back = FloorGraph.load(tmp_path, map_loader=Note.load)
    assert back.floor_map(0).text == "ground floor" and back.floor_map(1) is None


def test_replacing_a_floor_map_archives_the_new_one():
    g = FloorGraph()
    g.add_floor(0.0, "old")
    g.set_floor_map(0, "new")
    assert g.floor_map(0) == "new"
    assert g.summary() == [{"id": 0, "base_height_m": 0.0, "neighbours": []}]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda g: g.add_edge(0, 0, [0, 0, 0], [1, 1, 1]), "to_floor must differ from from_floor"),
        (lambda g: g.add_edge(0, 7, [0, 0, 0], [1, 1, 1]), r"to_floor must be a known floor id"),
        (lambda g: g.add_edge(True, 1, [0, 0, 0], [1, 1, 1]), "from_floor must be an integer"),
        (lambda g: g.add_edge(0, 1, [0, 0], [1, 1, 1]), r"egress must have shape \(3,\)"),
        (lambda g: g.add_edge(0, 1, [0, 0, 0], [1, 1, np.nan]), "entry must be finite"),
        (lambda g: g.add_edge(0, 1, [0, 0, 0], [1, 1, 1], np.zeros((0, 3))), "at least one"),
        (lambda g: g.add_edge(0, 1, [0, 0, 0], [1, 1, 1], np.zeros((3, 2))), r"\(M, 3\)"),
        (lambda g: g.route(0, 5), "to_floor must be a known floor id"),
        (lambda g: g.base_height(9), "floor_id must be a known floor id"),
        (lambda g: g.find_floor(float("nan")), "height_m must be a finite real number"),
        (lambda g: g.find_floor(1.0, tolerance_m=-1.0), "tolerance_m must be > 0"),
        (lambda g: g.add_floor(float("inf"), None), "base_height_m must be a finite"),
        (lambda g: FloorGraph(floor_match_tolerance_m=0.0), "floor_match_tolerance_m must be > 0"),
    ],
)
def test_bad_requests_raise(call, match):
    g = FloorGraph()
    g.add_floor(0.0, None)
    g.add_floor(3.0, None)
    with pytest.raises(InvalidInputError, match=match):
        call(g)


def test_archive_errors(tmp_path):
    g = FloorGraph()
    g.add_floor(0.0, object())
    with pytest.raises(InvalidInputError, match="must have a save"):
        g.save(tmp_path / "x")
    with pytest.raises(InvalidInputError, match=r"directory must hold graph\.json"):
        FloorGraph.load(tmp_path / "missing")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "graph.json").write_text("{not json")
    with pytest.raises(InvalidInputError, match="is not valid JSON"):
        FloorGraph.load(tmp_path / "bad")
    (tmp_path / "bad" / "graph.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(
        InvalidInputError, match=r"graph\.json must have format 'zonda\.floor_graph'"
    ):
        FloorGraph.load(tmp_path / "bad")
