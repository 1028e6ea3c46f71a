"""A rerun recording (``.rrd``) of a replay: poses, camera, depth, colour and the final map.

Needs ``rerun-sdk`` (``pip install 'zonda[rerun]'``), imported when a recorder is built. Open the
file with ``rerun FILE.rrd``. Entities: ``world`` (z up), ``world/base`` and ``world/camera``
(4x4 poses), ``world/camera/image`` (pinhole, OpenCV axes: x right, y down, z forward) with
``depth`` (metres) and ``rgb``, and ``map/traversable`` (the map_server image of the final
traversable map). Frames are on the ``stamp`` timeline (the depth stamps) and the ``frame``
sequence.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from zonda.geometry import GridSpec
from zonda.types import Observation
from zonda.viz import log_camera, log_pose, require_rerun

__all__ = ["RerunRecorder"]


class RerunRecorder:
    """Writes the frames of a replay to a rerun recording file.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (its folder is created).

    Raises
    ------
    ImportError
        When rerun-sdk is not installed.
    """

    def __init__(self, path: str | Path) -> None:
        rr = require_rerun("--rerun", "rerun")
        self._rr: Any = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec: Any = rr.RecordingStream("zonda_replay")
        self._rec.save(self.path)
        self._rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.frames = 0

    def log_frame(self, obs: Observation) -> None:
        """Log one frame: the base and camera poses, the pinhole, depth and colour."""
        rr = self._rr
        self._rec.set_time("stamp", timestamp=obs.timestamp_s)
        self._rec.set_time("frame", sequence=self.frames)
        log_pose(self._rec, rr, "world/base", obs.base2world)
        log_pose(self._rec, rr, "world/camera", obs.cam2world)
        log_camera(self._rec, rr, "world/camera/image", obs)
        self.frames += 1

    def log_map(self, values: Any, grid: GridSpec) -> None:
        """Log ``OccupancyGrid`` values (R, C) as map_server's image (free white, top row +y)."""
        arr = np.asarray(values)
        pixels = np.where(arr < 0, 205, np.where(arr == 0, 254, 0)).astype(np.uint8)
        self._rec.log("map/traversable", self._rr.Image(np.flipud(pixels)), static=True)
        self._rec.log(
            "map/info",
            self._rr.TextDocument(
                f"resolution {grid.resolution_m} m, origin {grid.origin_xy}, shape {grid.shape}"
            ),
            static=True,
        )

    def close(self) -> None:
        """Flush and close the file."""
        self._rec.flush()
        self._rec.disconnect()
