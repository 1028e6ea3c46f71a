"""Seeing what the agent believes: a rerun recording of every step (see ``docs/guide/viewer.md``).

[`Recorder`][zonda.viz.Recorder] writes an episode to a ``.rrd`` file that ``rerun FILE.rrd``
opens: per floor the agent's maps, frontiers and blocks, goal and path, pose and trail, MPPI
rollouts, tracked people with their predictions, candidates; the floor graph; each verification
with the views sent; the camera frames. It needs rerun-sdk (``pip install 'zonda[viz]'``),
imported when a recorder is built: importing this package does not import rerun.
"""

from __future__ import annotations

from zonda.viz._layers import (
    TRAVERSABLE_CLASSES,
    MapWindow,
    cells_to_pixels,
    heat_rgba,
    traversable_classes,
    world_to_pixels,
)
from zonda.viz._recorder import Recorder
from zonda.viz._rerun import MIN_RERUN, log_camera, log_pose, require_rerun

__all__ = [
    "MIN_RERUN",
    "TRAVERSABLE_CLASSES",
    "MapWindow",
    "Recorder",
    "cells_to_pixels",
    "heat_rgba",
    "log_camera",
    "log_pose",
    "require_rerun",
    "traversable_classes",
    "world_to_pixels",
]
