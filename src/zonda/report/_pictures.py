"""Pictures of a re-simulated episode: the agent's own map of each floor beside the ground truth.

Matplotlib (the ``viz`` extra) is imported only when a picture is drawn.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from zonda._typing import UInt8Array
from zonda._validation import describe
from zonda.errors import InvalidInputError

__all__ = ["BELIEF_COLOURS", "belief_image", "episode_figure", "episode_png"]

BELIEF_COLOURS: dict[str, tuple[int, int, int]] = {
    "unknown": (190, 190, 190),
    "seen": (232, 232, 232),
    "free": (255, 255, 255),
    "obstacle": (70, 70, 70),
}
"""Colours of the agent's map: cells never observed, observed, traversable, obstacles."""

_OTHER_LABEL = (150, 110, 170)  # an object label the simulator has no colour for
_UNLABELLED = ("stairs",)  # drawn in their class colour without text: flights hold many


def _class_colours(names: list[str]) -> UInt8Array:
    """(K, 3) colour of each label: the simulator's class colour, or a neutral purple."""
    from zonda.sim import CLASSES, colour_lut

    lut = colour_lut()
    out = np.array([_OTHER_LABEL] * len(names), dtype=np.uint8).reshape(len(names), 3)
    for k, name in enumerate(names):
        if name in CLASSES:
            out[k] = lut[CLASSES.index(name), 0, 0]
    return out


def belief_image(floor_map: Any) -> UInt8Array:
    """The agent's map of one floor as an RGB image, row 0 at the smallest y, shape (R, C, 3).

    Cells are grey where never observed, white where traversable, dark where an obstacle
    stands (`BELIEF_COLOURS`); cells with an object label take that class's colour (the
    simulator's palette), blended with the background by the label's confidence.

    Raises
    ------
    InvalidInputError
        When ``floor_map`` is not a [`FloorMap`][zonda.maps.FloorMap].

    Examples
    --------
    >>> from zonda.maps import FloorMap
    >>> img = belief_image(FloorMap.create((0.0, 0.0), 0.0))
    >>> img.shape[2], img.dtype, img[0, 0].tolist()
    (3, dtype('uint8'), [190, 190, 190])
    """
    from zonda.maps import FloorMap

    if not isinstance(floor_map, FloorMap):
        raise InvalidInputError(f"floor_map must be a FloorMap, got {describe(floor_map)}")
    trav = floor_map.traversable
    img = np.empty((*floor_map.grid.shape, 3), dtype=np.float64)
    img[:] = BELIEF_COLOURS["unknown"]
    img[trav.observed] = BELIEF_COLOURS["seen"]
    img[trav.traversable] = BELIEF_COLOURS["free"]
    img[trav.obstacle] = BELIEF_COLOURS["obstacle"]
    objects = floor_map.objects
    labels = objects.bev_labels()
    has = labels >= 0
    if has.any():
        colours = _class_colours(list(objects.class_names)).astype(np.float64)
        weight = (0.35 + 0.65 * np.clip(objects.bev_confidence(), 0.0, 1.0))[has, None]
        img[has] = weight * colours[labels[has]] + (1.0 - weight) * img[has]
    out: UInt8Array = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    return out


def _draw_belief(ax: Any, replay: Any, view: Any, floor: int, label_size: float) -> None:
    from zonda.sim import floor_of_points, plot_trajectory

    building = replay.building
    x0, x1, y0, y1 = building.grid.extent_xy
    fmap = None if view is None else view.floor_map
    ax.set_facecolor(np.asarray(BELIEF_COLOURS["unknown"]) / 255.0)
    if fmap is None:
        ax.text(
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            "the agent never mapped this floor",
            ha="center",
            va="center",
            fontsize=10,
        )
    else:
        ax.imshow(
            belief_image(fmap),
            origin="lower",
            extent=fmap.grid.extent_xy,
            interpolation="nearest",
        )
        if replay.target:
            mask = fmap.objects.label_mask(replay.target)
            if mask.any():
                gx0, gx1, gy0, gy1 = fmap.grid.extent_xy
                ax.contour(
                    mask.astype(np.float64),
                    levels=[0.5],
                    colors="red",
                    linewidths=1.5,
                    origin="lower",
                    extent=(gx0, gx1, gy0, gy1),
                )
        for inst in fmap.objects.instances():
            if inst.label in _UNLABELLED:
                continue
            cx, cy = float(inst.centroid_world[0]), float(inst.centroid_world[1])
            hit = inst.label == replay.target
            ax.text(
                cx,
                cy,
                f"{inst.label} {inst.confidence:.2f}",
                fontsize=label_size,
                ha="center",
                va="center",
                color="darkred" if hit else "black",
                clip_on=True,
                zorder=7,
                bbox={
                    "boxstyle": "round,pad=0.15",
                    "facecolor": "white",
                    "alpha": 0.75,
                    "linewidth": 1.0 if hit else 0.0,
                    "edgecolor": "red",
                },
            )
    traj = replay.trajectory
    on = floor_of_points(building, traj, "trajectory") == floor
    p = np.where(on[:, None], traj, np.nan)
    plot_trajectory(ax, p)
    active = view is not None and view.active
    if active and replay.path_xy is not None:
        ax.plot(
            replay.path_xy[:, 0],
            replay.path_xy[:, 1],
            "--",
            color="darkorange",
            linewidth=2.0,
            label="last planned path",
            zorder=5,
        )
    if active and replay.goal_xy is not None:
        ax.plot(
            [replay.goal_xy[0]],
            [replay.goal_xy[1]],
            "D",
            color="darkorange",
            markeredgecolor="black",
            markersize=9,
            label="last goal",
            zorder=8,
        )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(view.title if view is not None else f"agent's map of floor {floor}: none")


def episode_figure(replay: Any, *, label_size: float = 7.0) -> Any:
    """One row per floor: the agent's map at the end (left) beside the ground truth (right).

    A map the agent holds that matches no building floor (a floor it believes in that the
    building does not have, or the map it was building on a stair) gets a row of its own,
    beside the nearest floor's ground truth. Both panels of a row share the building's extent
    and show the robot's path on that floor with its start and end; the agent's panel adds its
    object labels with their confidences, the cells it labels as the target (red outline), and
    on its active map its last planned path and goal.

    Parameters
    ----------
    replay : EpisodeReplay
    label_size : float
        Font size of the labels (points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from zonda.sim import render_top_down

    building = replay.building
    rows: list[tuple[Any, int]] = []
    for floor in range(int(building.num_floors)):
        primary = [v for v in replay.maps if v.primary and v.floor == floor]
        rows.append((primary[0] if primary else None, floor))
    rows += [(v, v.floor) for v in replay.maps if not v.primary]
    n = len(rows)
    r, c = building.grid.shape
    width = 6.0
    height = max(2.5, (width - 0.9) * r / c + 1.0)
    fig, axes = plt.subplots(n, 2, figsize=(2 * width, n * height + 0.4), squeeze=False)
    handles: dict[str, Any] = {}
    for (view, floor), (left, right) in zip(rows, axes, strict=True):
        _draw_belief(left, replay, view, floor, label_size)
        render_top_down(
            building,
            floor=floor,
            trajectory=replay.trajectory,
            pedestrian_tracks=replay.pedestrian_tracks,
            target=replay.target,
            label_size=label_size,
            legend=False,
            ax=right,
        )
        right.set_title(f"ground truth, floor {floor}")
        for ax in (left, right):
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
                handles.setdefault(label, handle)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="lower center",
        ncol=min(len(handles), 7) or 1,
        fontsize=9,
        frameon=False,
    )
    fig.tight_layout(rect=(0.0, 0.4 / (n * height + 0.4), 1.0, 1.0))
    return fig


def episode_png(replay: Any, *, dpi: int = 100) -> bytes:
    """[`episode_figure`][zonda.report.episode_figure] as PNG bytes."""
    import matplotlib.pyplot as plt

    fig = episode_figure(replay)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()
