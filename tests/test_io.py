"""Loaders on the real public data in ../shared/data, and their error paths."""

from __future__ import annotations

import numpy as np
import pytest

from zonda import InvalidInputError
from zonda.io import (
    load_movingai_map,
    load_movingai_scenarios,
    load_ros_occupancy_map,
    read_pgm,
)


@pytest.mark.parametrize(
    ("name", "shape"), [("arena", (49, 49)), ("lak507d", (84, 84)), ("rmtst01", (50, 182))]
)
def test_movingai_maps_load_with_their_header_shape(shared_data, name, shape):
    grid = load_movingai_map(shared_data / "movingai_grids" / f"{name}.map")
    assert grid.shape == shape and grid.dtype == bool
    text = (shared_data / "movingai_grids" / f"{name}.map").read_text().splitlines()
    rows = text[text.index("map") + 1 :]
    assert int(grid.sum()) == sum(r.count(".") + r.count("G") + r.count("S") for r in rows)
    scen = load_movingai_scenarios(shared_data / "movingai_grids" / f"{name}.map.scen")
    assert scen and all(s.width == shape[1] and s.height == shape[0] for s in scen)
    # every scenario's start and goal are passable cells (x = column, y = row)
    starts = np.array([s.start_rc for s in scen])
    goals = np.array([s.goal_rc for s in scen])
    assert grid[starts[:, 0], starts[:, 1]].all() and grid[goals[:, 0], goals[:, 1]].all()


def test_movingai_errors(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nmap\n...\n")
    with pytest.raises(InvalidInputError, match="needs 'height H' and 'width W'"):
        load_movingai_map(bad)
    short = tmp_path / "short.map"
    short.write_text("type octile\nheight 3\nwidth 3\nmap\n...\n..\n")
    with pytest.raises(InvalidInputError, match="expected 3 rows of 3 characters"):
        load_movingai_map(short)
    scen = tmp_path / "bad.scen"
    scen.write_text("version 1\n0\tm.map\t3\t3\t0\t0\n")
    with pytest.raises(InvalidInputError, match=r"bad.scen:2: expected 9 fields"):
        load_movingai_scenarios(scen)


def test_ros_maps_follow_map_server_semantics(shared_data):
    sandbox = load_ros_occupancy_map(
        shared_data / "ros_occupancy_maps/nav2_tb3_sandbox/tb3_sandbox.yaml"
    )
    assert sandbox.grid.resolution_m == pytest.approx(0.05)
    assert sandbox.grid.origin_xy == (-10.0, -10.0)
    pixels = read_pgm(sandbox.image_path).astype(float)
    p = (255.0 - pixels) / 255.0
    assert int(sandbox.occupied.sum()) == int((p > 0.65).sum())
    assert int(sandbox.free.sum()) == int((p < 0.196).sum())
    assert (sandbox.free ^ sandbox.occupied ^ sandbox.unknown).all()
    # image row 0 is the top (largest y): zonda's row 0 is the image's last row
    np.testing.assert_array_equal(sandbox.occupied[0], (p > 0.65)[-1])
    depot = load_ros_occupancy_map(shared_data / "ros_occupancy_maps/nav2_depot/depot.yaml")
    assert depot.grid.shape == (307, 604) and depot.grid.origin_xy == (0.0, 0.0)
    assert depot.free.sum() > 0 and depot.occupied.sum() > 0


def test_ros_map_errors(tmp_path):
    (tmp_path / "a.yaml").write_text("image: a.pgm\nresolution: 0.05\n")
    with pytest.raises(InvalidInputError, match="needs the key 'origin'"):
        load_ros_occupancy_map(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("image: b.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n")
    with pytest.raises(InvalidInputError, match="rotated origin"):
        load_ros_occupancy_map(tmp_path / "b.yaml")
    (tmp_path / "c.yaml").write_text("image: c.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InvalidInputError, match=r"image .c\.pgm. not found"):
        load_ros_occupancy_map(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("image: d.pgm\nresolution: 0.05\norigin: 3\n")
    with pytest.raises(InvalidInputError, match=r"origin must be \[x, y, yaw\]"):
        load_ros_occupancy_map(tmp_path / "d.yaml")


def test_pgm_reader_formats(tmp_path):
    ascii_pgm = tmp_path / "a.pgm"
    ascii_pgm.write_text("P2\n# comment\n3 2\n255\n0 1 2\n3 4 255\n")
    np.testing.assert_array_equal(read_pgm(ascii_pgm), [[0, 1, 2], [3, 4, 255]])
    binary = tmp_path / "b.pgm"
    binary.write_bytes(b"P5\n2 2\n255\n" + bytes([0, 254, 205, 7]))
    np.testing.assert_array_equal(read_pgm(binary), [[0, 254], [205, 7]])
    wrong = tmp_path / "c.pgm"
    wrong.write_bytes(b"P6\n1 1\n255\n\x00\x00\x00")
    with pytest.raises(InvalidInputError, match="expected a P5 or P2 PGM image"):
        read_pgm(wrong)
