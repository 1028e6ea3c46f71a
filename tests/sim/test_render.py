"""Top-down rendering of buildings, trajectories and pedestrian tracks."""

from __future__ import annotations

import numpy as np
import pytest

from zonda import DiscreteAction
from zonda.errors import InvalidInputError
from zonda.sim import (
    CLASSES,
    SimEnv,
    generate_building,
    make_episodes,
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
