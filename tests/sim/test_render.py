"""Top-down rendering of buildings, trajectories and pedestrian tracks."""

from __future__ import annotations

import numpy as np
import pytest

from zonda import DiscreteAction
from zonda.errors import InvalidInputError
from zonda.sim import (
    CLASSES,
    SimEnv,
    floor_of_points,
    generate_building,
    make_episodes,
    render_top_down,
    save_top_down_png,
    top_down_image,
)


def test_plan_image_marks_walls_and_objects():
    b = generate_building(4, floors=2)
    img = top_down_image(b, 1)
    assert img.shape == (*b.grid.shape, 3) and img.dtype == np.uint8
    wall = b.ground_class[1] == CLASSES.index("wall")
    assert np.all(img[wall] == (60, 60, 60))
    with pytest.raises(InvalidInputError, match="floor must be an integer"):
        top_down_image(b, 2)


def test_png_with_trajectory_and_pedestrian(tmp_path):
    pytest.importorskip("matplotlib")
    env = SimEnv()
    ep = make_episodes("dyna", 1, seed=0)[0]
    env.reset(ep)
    for _ in range(5):
        env.step(DiscreteAction.MOVE_FORWARD)
    out = save_top_down_png(
        tmp_path / "ep.png",
        env.building,
        floor=ep.start_floor,
        trajectory=env.trajectory,
        pedestrian_tracks=env.pedestrian_tracks,
        target=ep.target,
    )
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    with pytest.raises(InvalidInputError, match="trajectory must have shape"):
        save_top_down_png(tmp_path / "bad.png", env.building, trajectory=np.zeros((3, 2)))


def test_floor_of_points_splits_a_climb_half_way_up():
    b = generate_building(4, floors=2)
    z0, z1 = (float(z) for z in b.floor_z_m)
    z = np.linspace(z0, z1, 11)
    points = np.column_stack([np.ones(11), np.ones(11), z])
    floors = floor_of_points(b, points)
    assert floors.tolist() == [0] * 6 + [1] * 5 or floors.tolist() == [0] * 5 + [1] * 6
    with pytest.raises(InvalidInputError, match="points must have shape"):
        floor_of_points(b, np.zeros((3, 2)))


def test_each_floor_draws_only_its_own_part_of_the_path():
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    b = generate_building(4, floors=2)
    z0, z1 = (float(z) for z in b.floor_z_m)
    path = np.array([[1.0, 1.0, z0], [2.0, 1.0, z0], [3.0, 1.0, z1], [4.0, 1.0, z1]])
    drawn = {}
    for floor in (0, 1):
        fig = render_top_down(b, floor=floor, trajectory=path, target="bed")
        ax = fig.axes[0]
        line = next(li for li in ax.get_lines() if li.get_label() == "robot path")
        drawn[floor] = np.isfinite(np.asarray(line.get_xdata(), dtype=float))
        labels = {t.get_text() for t in ax.get_legend().get_texts()}
        assert ("start" in labels) == (floor == 0) and ("end" in labels) == (floor == 1)
        plt.close(fig)
    assert drawn[0].tolist() == [True, True, False, False]
    assert drawn[1].tolist() == [False, False, True, True]


def test_plot_trajectory_marks_start_and_end_only_where_the_path_is_on_the_floor() -> None:
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from zonda.sim import plot_trajectory

    fig, ax = plt.subplots()
    plot_trajectory(ax, np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, np.nan]]))
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["robot path", "start"]  # the last point is on another floor: no end
    ax.clear()
    plot_trajectory(ax, np.array([[np.nan, np.nan], [1.0, 0.0], [2.0, 1.0]]))
    assert [line.get_label() for line in ax.get_lines()] == ["robot path", "end"]
    plt.close(fig)
