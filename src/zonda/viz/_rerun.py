"""What every zonda rerun recording shares: importing rerun-sdk and logging camera frames."""

from __future__ import annotations

from typing import Any

import numpy as np

from zonda._typing import FloatArray
from zonda.types import Observation

__all__ = ["MIN_RERUN", "log_camera", "log_pose", "require_rerun"]

MIN_RERUN = (0, 23)
"""The oldest rerun-sdk release the recorders support."""


def require_rerun(purpose: str, extra: str = "viz") -> Any:
    """Import rerun-sdk for ``purpose``, or raise an ImportError saying how to install it.

    Parameters
    ----------
    purpose : str
        What needs rerun, for the message (``"zonda.viz.Recorder"``, ``"--rerun"``).
    extra : str
        The zonda extra that installs it.

    Returns
    -------
    module
        The ``rerun`` module.

    Raises
    ------
    ImportError
        When rerun-sdk is not installed or older than `MIN_RERUN`.
    """
    try:
        import rerun as rr
    except ImportError:
        raise ImportError(
            f"{purpose} needs rerun-sdk >= {MIN_RERUN[0]}.{MIN_RERUN[1]}: "
            f"pip install 'zonda[{extra}]'"
        ) from None
    version = str(getattr(rr, "__version__", "0.0"))
    parts = tuple(int(p) if p.isdigit() else 0 for p in version.split(".")[:2])
    if parts < MIN_RERUN:
        raise ImportError(
            f"{purpose} needs rerun-sdk >= {MIN_RERUN[0]}.{MIN_RERUN[1]}, found {version}: "
            f"pip install -U 'zonda[{extra}]'"
        )
    return rr


def log_pose(stream: Any, rr: Any, entity: str, pose: FloatArray) -> None:
    """Log a 4x4 pose as ``entity``'s transform."""
    stream.log(entity, rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]))


def log_camera(
    stream: Any,
    rr: Any,
    entity: str,
    obs: Observation,
    *,
    depth_mm: bool = False,
    pinhole: bool = True,
) -> None:
    """Log one frame at ``entity``: its pinhole (OpenCV axes: x right, y down, z forward;
    only with ``pinhole``, for a camera whose intrinsics changed), ``entity/depth`` and, when
    the frame has colour, ``entity/rgb``.

    With ``depth_mm`` the depth is stored as uint16 millimetres (half the bytes of float32
    metres; depths past 65.5 m are clipped), otherwise as float32 metres.
    """
    k = obs.intrinsics
    if pinhole:
        stream.log(
            entity,
            rr.Pinhole(
                image_from_camera=k.matrix(),
                resolution=[k.width, k.height],
                camera_xyz=rr.ViewCoordinates.RDF,
            ),
        )
    if depth_mm:
        depth = np.where(np.isfinite(obs.depth), obs.depth, 0.0)
        mm = np.clip(np.rint(depth * 1000.0), 0, 65535).astype(np.uint16)
        stream.log(f"{entity}/depth", rr.DepthImage(mm, meter=1000.0))
    else:
        stream.log(f"{entity}/depth", rr.DepthImage(obs.depth, meter=1.0))
    if obs.rgb is not None:
        stream.log(f"{entity}/rgb", rr.Image(obs.rgb))
