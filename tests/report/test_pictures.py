"""The agent's map as an image, and the picture of a failed episode."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from zonda.errors import InvalidInputError
from zonda.geometry import cam2base_forward, compose, pose_from_xyz_yaw
from zonda.maps import FloorMap
from zonda.report import BELIEF_COLOURS, belief_image, episode_figure, episode_png, replay_episode
from zonda.types import CameraIntrinsics, Detections, Observation


def _mapped_floor() -> FloorMap:
    """A floor map after one frame of a flat floor 2 m ahead."""
    k = CameraIntrinsics.from_hfov(64, 48, np.radians(79.0))
    base2world = pose_from_xyz_yaw(0.0, 0.0, 0.0, 0.0)
    cam2world = compose(base2world, cam2base_forward(0.88, pitch_rad=0.5))
    obs = Observation(np.full((48, 64), 2.0, np.float32), k, cam2world, base2world, 0.0)
    fmap = FloorMap.create((0.0, 0.0), 0.0)
    fmap.integrate(obs, Detections.empty(), 0.7)
    return fmap


def test_belief_image_colours_unknown_free_and_obstacle_cells() -> None:
    fmap = _mapped_floor()
    img = belief_image(fmap)
    assert img.shape == (*fmap.grid.shape, 3) and img.dtype == np.uint8
    trav = fmap.traversable
    assert trav.traversable.any()
    assert np.all(img[~trav.observed] == BELIEF_COLOURS["unknown"])
    assert np.all(img[trav.traversable] == BELIEF_COLOURS["free"])
    assert np.all(img[trav.obstacle] == BELIEF_COLOURS["obstacle"])
    with pytest.raises(InvalidInputError, match="floor_map must be a FloorMap"):
        belief_image(np.zeros((4, 4)))


@pytest.fixture(scope="module")
def replay(reports: dict[str, Any]) -> Any:
    data = reports["a"]
    eps = data["variants"]["full"]["episodes"]
    i = next(i for i, e in enumerate(eps) if not e["success"])
    return replay_episode(
        eps[i],
        suite=data["suite"],
        seed=data["seed"],
        n=len(eps),
        index=i,
        variant="full",
        sim_config=reports["sim"],
    )


def test_the_figure_has_a_row_per_floor_and_map(replay: Any) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    fig = episode_figure(replay)
    try:
        extra = sum(not v.primary for v in replay.maps)
        assert len(fig.axes) == 2 * (replay.building.num_floors + extra)
        titles = [ax.get_title() for ax in fig.axes]
        assert titles[1] == "ground truth, floor 0"
        assert any(t.startswith("agent's floor") for t in titles[::2])
        labels = {t.get_text() for t in fig.legends[0].get_texts()}
        assert {"robot path", "start", "end", f"goal: {replay.target}"} <= labels
    finally:
        plt.close(fig)
    png = episode_png(replay, dpi=40)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
