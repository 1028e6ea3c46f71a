"""Top-down pictures of a building, its objects, a trajectory and pedestrian tracks.

Matplotlib (the ``viz`` extra) is imported only when a picture is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, FloatArray, IntArray, UInt8Array
from zonda._validation import check_array
from zonda.errors import InvalidInputError
from zonda.sim._building import CLASSES, Building
from zonda.sim._palette import colour_lut

__all__ = [
    "floor_of_points",
    "plot_trajectory",
    "render_top_down",
    "save_top_down_png",
    "top_down_image",
]


def top_down_image(building: Building, floor: int = 0) -> UInt8Array:
    """The plan of one floor as an RGB image, row 0 at the smallest y, shape (R, C, 3).

    Floors are tinted by room type (the camera's palette), walls are dark grey, objects and
    stairs have their class colours; stair steps get lighter as they rise.

    Raises
    ------
    InvalidInputError
        When ``floor`` is not a floor index of the building.

    Examples
    --------
    >>> from zonda.sim import generate_building
    >>> top_down_image(generate_building(0, floors=1)).dtype
    dtype('uint8')
    """
    if (
        isinstance(floor, bool)
        or not isinstance(floor, int)
        or not 0 <= floor < building.num_floors
    ):
        raise InvalidInputError(
            f"floor must be an integer in [0, {building.num_floors - 1}], got {floor!r}"
        )
    lut = colour_lut()
    cls = building.ground_class[floor].astype(np.int64)
    room = building.room_index[floor].astype(np.int64) + 1
    img = lut[cls, room, 0].astype(np.float64)
    wall = cls == CLASSES.index("wall")
    img[wall] = (60, 60, 60)
    stairs = cls == CLASSES.index("stairs")
    if stairs.any():
        base = building.floor_z_m[floor]
        rise = np.clip((building.ground_z[floor] - base) / 3.0, -1.0, 1.0)
        img[stairs] = img[stairs] * (0.6 + 0.4 * np.abs(rise[stairs, None]))
    out: UInt8Array = np.clip(img, 0, 255).astype(np.uint8)
    return out


def floor_of_points(building: Building, points: ArrayLike, name: str = "points") -> IntArray:
    """The floor each point is on: the floor whose base height is nearest its z, shape (T,).

    A point on a flight of stairs belongs to the floor it is closer to in height, so a path
    that climbs is split half-way up the flight and every point is on exactly one floor.

    Raises
    ------
    InvalidInputError
        When ``points`` is not of shape (T, 3) or not finite.

    Examples
    --------
    >>> from zonda.sim import generate_building
    >>> b = generate_building(0, floors=2)
    >>> z1 = float(b.floor_z_m[1])
    >>> floor_of_points(b, [[1.0, 1.0, 0.1], [1.0, 1.0, z1 - 0.2]]).tolist()
    [0, 1]
    """
    p = check_array(points, name, shape=(None, 3), finite=True)
    base = np.asarray(building.floor_z_m, dtype=np.float64)
    out: IntArray = np.argmin(np.abs(p[:, 2, None] - base[None, :]), axis=1).astype(np.int64)
    return out


def _on_floor(building: Building, points: ArrayLike, floor: int, name: str) -> FloatArray:
    """``points`` with the rows on other floors set to NaN (so a line breaks there)."""
    p = check_array(points, name, shape=(None, 3), finite=True).astype(np.float64)
    keep = floor_of_points(building, p, name) == floor
    out: FloatArray = np.where(keep[:, None], p, np.nan)
    return out


def plot_trajectory(ax: Any, points_xy: FloatArray) -> None:
    """Draw a robot path on a matplotlib axes: a blue line with a start dot and an end cross.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    points_xy : numpy.ndarray of shape (N, 2) or (N, 3), float
        World points in order; NaN rows are gaps (points on another floor). The start marker
        is drawn when the first point is finite, the end marker when the last one is.
    """
    p = np.asarray(points_xy, dtype=float)
    ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", linewidth=2.0, label="robot path", zorder=4)
    if len(p) and np.isfinite(p[0, 0]):
        ax.plot(
            p[:1, 0],
            p[:1, 1],
            "o",
            color="limegreen",
            markeredgecolor="black",
            markersize=10,
            label="start",
            zorder=8,
        )
    if len(p) and np.isfinite(p[-1, 0]):
        ax.plot(
            p[-1:, 0],
            p[-1:, 1],
            "X",
            color="tab:blue",
            markeredgecolor="white",
            markersize=11,
            label="end",
            zorder=8,
        )


def render_top_down(
    building: Building,
    *,
    floor: int = 0,
    trajectory: ArrayLike | None = None,
    pedestrian_tracks: Sequence[ArrayLike] = (),
    target: str | None = None,
    label_objects: bool = True,
    label_size: float = 7.0,
    legend: bool = True,
    ax: Any = None,
) -> Any:
    """Draw one floor with its objects, a robot trajectory and pedestrian tracks.

    Each point of a trajectory or track is drawn on one floor only, the floor
    [`floor_of_points`][zonda.sim.floor_of_points] gives it. The trajectory's first point is
    marked as the start and its last as the end, on their own floors; the target's instances
    are outlined in red and starred.

    Parameters
    ----------
    building : Building
    floor : int
        Floor to draw.
    trajectory : array-like of shape (T, 3), optional
        Robot positions (e.g. [`SimEnv.trajectory`][zonda.sim.SimEnv.trajectory]).
    pedestrian_tracks : sequence of array-like of shape (T, 3)
        Pedestrian positions (e.g.
        [`SimEnv.pedestrian_tracks`][zonda.sim.SimEnv.pedestrian_tracks]).
    target : str, optional
        Outline and star the instances of this class.
    label_objects : bool
        Write each object's class at its centre, on a light box.
    label_size : float
        Font size of the object labels (points).
    legend : bool
        Add a legend of what is drawn below the plan.
    ax : matplotlib Axes, optional
        Draw into this axes (a new figure otherwise).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidInputError
        On a bad floor index or trajectory shape.
    """
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    img = top_down_image(building, floor)
    x0, x1, y0, y1 = building.grid.extent_xy
    if ax is None:
        r, c = building.grid.shape
        fig, ax = plt.subplots(figsize=(max(4.0, c / 25.0), max(3.0, r / 25.0)), dpi=100)
    else:
        fig = ax.figure
    ax.imshow(img, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest")
    base = building.floor_z_m[floor]
    target_drawn = False
    for obj in building.objects:
        if obj.floor != floor:
            continue
        bx0, by0, bx1, by1 = obj.box_xy
        hit = target is not None and obj.label == target
        ax.add_patch(
            Rectangle(
                (bx0, by0),
                bx1 - bx0,
                by1 - by0,
                fill=False,
                edgecolor="red" if hit else "black",
                linewidth=2.5 if hit else 0.6,
                zorder=3,
            )
        )
        cx, cy = 0.5 * (bx0 + bx1), 0.5 * (by0 + by1)
        if hit:
            ax.plot(
                [cx],
                [cy],
                "*",
                color="red",
                markeredgecolor="white",
                markersize=14,
                zorder=9,
                label=None if target_drawn else f"goal: {target}",
            )
            target_drawn = True
        if label_objects:
            ax.text(
                cx,
                cy - 0.2 if hit else cy,
                obj.label,
                fontsize=label_size,
                ha="center",
                va="top" if hit else "center",
                zorder=7,
                clip_on=True,
                bbox={
                    "boxstyle": "round,pad=0.15",
                    "facecolor": "white",
                    "alpha": 0.75,
                    "linewidth": 0,
                },
            )
    if trajectory is not None:
        p = _on_floor(building, trajectory, floor, "trajectory")
        plot_trajectory(ax, p)
    for i, track in enumerate(pedestrian_tracks):
        p = _on_floor(building, track, floor, f"pedestrian_tracks[{i}]")
        ax.plot(
            p[:, 0],
            p[:, 1],
            "--",
            color="tab:red",
            linewidth=1.2,
            label="pedestrian" if i == 0 else None,
            zorder=4,
        )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{building.name}: floor {floor} (z = {base:.1f} m)")
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=5, fontsize=8, frameon=False)
    return fig


def save_top_down_png(path: str | Path, building: Building, **kwargs: Any) -> Path:
    """Draw with [`render_top_down`][zonda.sim.render_top_down] and save a PNG; returns the path.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from zonda.sim import generate_building
    >>> out = save_top_down_png(pathlib.Path(tempfile.mkdtemp()) / "b.png",
    ...                         generate_building(1, floors=1))
    >>> out.suffix
    '.png'
    """
    import matplotlib.pyplot as plt

    fig = render_top_down(building, **kwargs)
    p = Path(path)
    fig.savefig(p, bbox_inches="tight")
    plt.close(fig)
    return p
