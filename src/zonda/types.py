"""Core value types exchanged between zonda and a robot stack.

All are dataclasses validated in ``__post_init__``: a wrong shape, dtype or range raises
[`InvalidInputError`][zonda.errors.InvalidInputError] naming the field, the expected form and what
arrived.
Depth *values* that are 0, NaN, inf or out of range are allowed (they are treated as invalid
pixels later); wrong depth *shapes and dtypes* are not.

Dimension names: ``(H, W)`` image, ``N`` detections.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Mapping
from dataclasses import InitVar, dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from zonda._typing import BoolArray, Float32Array, FloatArray, UInt8Array
from zonda._validation import as_array, check_array, check_finite_scalar, check_pose, describe
from zonda.errors import InvalidInputError

__all__ = [
    "CameraIntrinsics",
    "Detections",
    "DiscreteAction",
    "Observation",
    "VelocityCommand",
    "Verdict",
    "View",
]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a camera in the OpenCV optical frame (x right, y down, z forward).

    Parameters
    ----------
    fx, fy : float
        Focal lengths in pixels, > 0.
    cx, cy : float
        Principal point in pixels.
    width, height : int
        Image size in pixels, > 0.

    Examples
    --------
    >>> k = CameraIntrinsics.from_hfov(640, 480, math.radians(90.0))
    >>> round(k.fx, 6), k.cx, k.cy
    (320.0, 319.5, 239.5)
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy"):
            value = check_finite_scalar(getattr(self, name), name)
            if value <= 0.0:
                raise InvalidInputError(f"{name} must be > 0 pixels, got {value}")
            object.__setattr__(self, name, value)
        for name in ("cx", "cy"):
            object.__setattr__(self, name, check_finite_scalar(getattr(self, name), name))
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
                raise InvalidInputError(f"{name} must be a positive integer, got {describe(value)}")
            object.__setattr__(self, name, int(value))

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_rad: float) -> CameraIntrinsics:
        """Square-pixel intrinsics from a horizontal field of view, principal point at the centre.

        ``fx = fy = (width / 2) / tan(hfov / 2)``, ``cx = (width - 1) / 2``,
        ``cy = (height - 1) / 2``.

        Raises
        ------
        InvalidInputError
            When ``hfov_rad`` is not in (0, pi) or the size is not positive.
        """
        hfov = check_finite_scalar(hfov_rad, "hfov_rad")
        if not 0.0 < hfov < math.pi:
            raise InvalidInputError(f"hfov_rad must be in (0, pi), got {hfov}")
        if isinstance(width, bool) or not isinstance(width, int | np.integer) or width <= 0:
            raise InvalidInputError(f"width must be a positive integer, got {describe(width)}")
        f = (width / 2.0) / math.tan(hfov / 2.0)
        return cls(f, f, (width - 1) / 2.0, (height - 1) / 2.0, int(width), height)

    @property
    def hfov_rad(self) -> float:
        """Horizontal field of view in radians."""
        return 2.0 * math.atan((self.width / 2.0) / self.fx)

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(H, W)``."""
        return (self.height, self.width)

    def matrix(self) -> FloatArray:
        """The 3x3 camera matrix ``K``."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )


def _frozen_arrays(mapping: Mapping[str, Any] | None, name: str) -> Mapping[str, Any]:
    if mapping is None:
        return MappingProxyType({})
    if not isinstance(mapping, Mapping):
        raise InvalidInputError(
            f"{name} must be a mapping of names to arrays, got {describe(mapping)}"
        )
    for key in mapping:
        if not isinstance(key, str):
            raise InvalidInputError(f"{name} keys must be str, got {describe(key)}")
    return MappingProxyType(dict(mapping))


def _depth_in_metres(raw: np.ndarray[Any, Any], depth_scale: float | None) -> Float32Array:
    """Float32 metres from raw depth: as is for float without a scale, else times the scale."""
    if depth_scale is None:
        if raw.dtype.kind in "iu":
            raise InvalidInputError(
                f"depth is an integer array ({raw.dtype}) and needs a unit: pass "
                "depth_scale=0.001 for millimetres (a 16UC1 image from RealSense, Azure Kinect "
                "or Orbbec drivers), the sensor's metres per unit otherwise, or give float "
                "depth in metres"
            )
        metres: Float32Array = raw.astype(np.float32, copy=False)
        return metres
    if isinstance(depth_scale, bool):
        raise InvalidInputError(
            f"depth_scale must be metres per depth unit (> 0), got {describe(depth_scale)}"
        )
    scale = check_finite_scalar(depth_scale, "depth_scale")
    if scale <= 0.0:
        raise InvalidInputError(f"depth_scale must be > 0 metres per depth unit, got {scale}")
    scaled: Float32Array = np.multiply(raw, scale, dtype=np.float64).astype(np.float32)
    return scaled


@dataclass(frozen=True, eq=False)
class Observation:
    """One synchronised sensor frame.

    Parameters
    ----------
    depth : array-like of shape (H, W)
        Depth along the optical axis, stored as float32 metres. A float array is read as
        metres unless ``depth_scale`` is given. An integer array (e.g. a ``16UC1`` image in
        millimetres) needs ``depth_scale``. 0, NaN, inf and values outside the configured
        depth range are invalid pixels, not errors.
    intrinsics : CameraIntrinsics
        Must match the depth shape.
    cam2world : array-like of shape (4, 4)
        Pose of the optical frame (OpenCV: x right, y down, z forward) in the world (z up).
    base2world : array-like of shape (4, 4)
        Pose of the robot base (x forward, z up) in the world.
    timestamp_s : float
        Time stamp in seconds.
    rgb : array-like of shape (H, W, 3), uint8, optional
        Colour image aligned with the depth image.
    extras : mapping of str to array, optional
        Named extra channels (e.g. a simulator's ``"instance_id"`` image). Never read by core
        code; plug-ins may read them.
    depth_scale : float, optional, keyword-only
        Metres per unit of ``depth`` (``0.001`` for millimetres), > 0; the stored depth is
        ``float32(depth * depth_scale)``, the product taken in float64. Required for integer
        depth. Not a field of the frame: its depth is in metres once built.

    Raises
    ------
    InvalidInputError
        Wrong shapes or dtypes, integer depth without ``depth_scale``, or a non-positive
        ``depth_scale``.

    Examples
    --------
    >>> k = CameraIntrinsics.from_hfov(2, 1, math.radians(90.0))
    >>> mm = np.array([[1500, 0]], dtype=np.uint16)
    >>> Observation(mm, k, np.eye(4), np.eye(4), 0.0, depth_scale=0.001).depth.tolist()
    [[1.5, 0.0]]
    """

    depth: Float32Array
    intrinsics: CameraIntrinsics
    cam2world: FloatArray
    base2world: FloatArray
    timestamp_s: float
    rgb: UInt8Array | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)
    depth_scale: InitVar[float | None] = field(default=None, kw_only=True)

    def __post_init__(self, depth_scale: float | None) -> None:
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise InvalidInputError(
                f"intrinsics must be a CameraIntrinsics, got {describe(self.intrinsics)}"
            )
        h, w = self.intrinsics.shape
        raw = as_array(self.depth, "depth", f"an (H, W) = ({h}, {w}) array")
        if raw.dtype.kind not in "fiu":
            raise InvalidInputError(f"depth must be a float array in metres, got {describe(raw)}")
        if raw.shape != (h, w):
            raise InvalidInputError(
                f"depth must have shape (H, W) = ({h}, {w}) to match the intrinsics, "
                f"got {raw.shape}"
            )
        object.__setattr__(self, "depth", _depth_in_metres(raw, depth_scale))
        object.__setattr__(self, "cam2world", check_pose(self.cam2world, "cam2world"))
        object.__setattr__(self, "base2world", check_pose(self.base2world, "base2world"))
        object.__setattr__(
            self, "timestamp_s", check_finite_scalar(self.timestamp_s, "timestamp_s")
        )
        if self.rgb is not None:
            rgb = as_array(self.rgb, "rgb", "a rectangular array")
            if rgb.dtype != np.uint8 or rgb.shape != (h, w, 3):
                raise InvalidInputError(
                    f"rgb must be a uint8 array of shape (H, W, 3) = ({h}, {w}, 3), "
                    f"got {describe(rgb)}"
                )
            object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "extras", _frozen_arrays(self.extras, "extras"))

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(H, W)``."""
        return self.intrinsics.shape


@dataclass(frozen=True, eq=False)
class Detections:
    """Detections of one frame as parallel arrays (``N`` detections).

    Parameters
    ----------
    labels : sequence of str, length N
        Open-vocabulary labels (e.g. ``"chair"``, ``"stairs"``, ``"person"``).
    scores : array-like of shape (N,)
        Detector confidences in [0, 1].
    boxes_xyxy : array-like of shape (N, 4)
        Boxes ``(x_min, y_min, x_max, y_max)`` in pixels with ``x_min <= x_max`` and
        ``y_min <= y_max``.
    masks : array-like of shape (N, H, W), bool, optional
        Instance masks. ``None`` when the detector gives boxes only.
    extras : mapping of str to array of length N, optional
        Per-detection extra fields (e.g. a simulator's ``"instance_id"``), kept through
        filtering.

    Examples
    --------
    >>> d = Detections(["chair", "tv"], [0.9, 0.4], [[0, 0, 10, 10], [5, 5, 20, 20]])
    >>> len(d), d.with_labels(["tv"]).labels
    (2, ('tv',))
    """

    labels: tuple[str, ...]
    scores: FloatArray
    boxes_xyxy: FloatArray
    masks: BoolArray | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        raw_labels: Any = self.labels
        if isinstance(raw_labels, str) or not isinstance(raw_labels, Iterable):
            raise InvalidInputError(f"labels must be a sequence of str, got {describe(raw_labels)}")
        try:
            labels = tuple(raw_labels)
        except TypeError:
            raise InvalidInputError(
                f"labels must be a sequence of str, got {describe(raw_labels)}"
            ) from None
        for label in labels:
            if not isinstance(label, str):
                raise InvalidInputError(f"labels must all be str, got {describe(label)}")
        n = len(labels)
        object.__setattr__(self, "labels", labels)
        scores = check_array(
            self.scores,
            "scores",
            shape=(n,),
            shape_hint=f"(N,) = ({n},)",
            kinds="biuf",
            finite=True,
        )
        if np.any((scores < 0.0) | (scores > 1.0)):
            raise InvalidInputError(
                f"scores must be in [0, 1], got values from {scores.min()} to {scores.max()}"
            )
        boxes = check_array(
            np.reshape(self.boxes_xyxy, (-1, 4))
            if np.size(self.boxes_xyxy) == 0 and n == 0
            else self.boxes_xyxy,
            "boxes_xyxy",
            shape=(n, 4),
            shape_hint=f"(N, 4) = ({n}, 4)",
            kinds="biuf",
            finite=True,
        )
        if np.any(boxes[:, 2] < boxes[:, 0]) or np.any(boxes[:, 3] < boxes[:, 1]):
            raise InvalidInputError("boxes_xyxy must have x_min <= x_max and y_min <= y_max")
        object.__setattr__(self, "scores", scores)
        object.__setattr__(self, "boxes_xyxy", boxes)
        if self.masks is not None:
            masks = as_array(self.masks, "masks", "a rectangular array")
            if masks.dtype != np.bool_ or masks.ndim != 3 or masks.shape[0] != n:
                raise InvalidInputError(
                    f"masks must be a bool array of shape (N, H, W) with N = {n}, "
                    f"got {describe(masks)}"
                )
            object.__setattr__(self, "masks", masks)
        extras = _frozen_arrays(self.extras, "extras")
        for key, value in extras.items():
            if len(value) != n:
                raise InvalidInputError(
                    f"extras[{key!r}] must have length N = {n}, got {len(value)}"
                )
        object.__setattr__(self, "extras", extras)

    @classmethod
    def empty(cls, image_shape: tuple[int, int] | None = None) -> Detections:
        """No detections; with ``image_shape`` the (0, H, W) mask array is included."""
        masks = None if image_shape is None else np.zeros((0, *image_shape), dtype=bool)
        return cls((), np.zeros(0), np.zeros((0, 4)), masks)

    def __len__(self) -> int:
        return len(self.labels)

    def select(self, index: Any) -> Detections:
        """The detections at ``index`` (a boolean mask of length N or integer indices)."""
        idx = np.arange(len(self))[np.asarray(index)] if len(self) else np.zeros(0, dtype=int)
        return Detections(
            tuple(self.labels[i] for i in idx),
            self.scores[idx],
            self.boxes_xyxy[idx],
            None if self.masks is None else self.masks[idx],
            {k: np.asarray(v)[idx] for k, v in self.extras.items()},
        )

    def with_labels(self, labels: Iterable[str]) -> Detections:
        """The detections whose label is in ``labels`` (case-sensitive)."""
        wanted = set(labels)
        return self.select(np.array([lab in wanted for lab in self.labels], dtype=bool))

    def without_labels(self, labels: Iterable[str]) -> Detections:
        """The detections whose label is not in ``labels``."""
        unwanted = set(labels)
        return self.select(np.array([lab not in unwanted for lab in self.labels], dtype=bool))


class DiscreteAction(enum.IntEnum):
    """Habitat-style discrete actions (the integer values match Habitat's ObjectNav ids).

    ``MOVE_FORWARD`` moves ``control.forward_m`` (0.25 m by default) along the heading;
    ``TURN_LEFT`` and ``TURN_RIGHT`` turn by ``control.turn_rad`` (30 degrees) in place, left being
    counter-clockwise seen from above; ``STOP`` ends the episode. An action prints as its name.

    Examples
    --------
    >>> print(DiscreteAction.MOVE_FORWARD)
    MOVE_FORWARD
    >>> int(DiscreteAction.MOVE_FORWARD)
    1
    """

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class VelocityCommand:
    """A unicycle velocity command: speed ``v_mps`` (m/s) and yaw rate ``w_radps`` (rad/s)."""

    v_mps: float
    w_radps: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "v_mps", check_finite_scalar(self.v_mps, "v_mps"))
        object.__setattr__(self, "w_radps", check_finite_scalar(self.w_radps, "w_radps"))


@dataclass(frozen=True)
class Verdict:
    """A verifier's answer: ``accepted``, a ``confidence`` in [0, 1] and a free-text ``reason``."""

    accepted: bool
    confidence: float
    reason: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.accepted, bool | np.bool_):
            raise InvalidInputError(f"accepted must be a bool, got {describe(self.accepted)}")
        object.__setattr__(self, "accepted", bool(self.accepted))
        conf = check_finite_scalar(self.confidence, "confidence")
        if not 0.0 <= conf <= 1.0:
            raise InvalidInputError(f"confidence must be in [0, 1], got {conf}")
        object.__setattr__(self, "confidence", conf)
        if not isinstance(self.reason, str):
            raise InvalidInputError(f"reason must be a str, got {describe(self.reason)}")


@dataclass(frozen=True, eq=False)
class View:
    """One observation of an object instance, as kept by a verification buffer.

    Parameters
    ----------
    image : array-like of shape (H, W, 3), uint8, or None
        The colour frame the view came from (``None`` for depth-only stacks).
    box_xyxy : array-like of shape (4,)
        The detection's box in pixels.
    area_ratio : float
        The mask's (or box's) share of the image, in [0, 1].
    score : float
        The detector's raw confidence, in [0, 1].
    distance_m : float
        Distance from the camera to the object (median mask depth), >= 0.
    cam2world : array-like of shape (4, 4)
        Camera pose of the frame.
    timestamp_s : float
        Time stamp of the frame.
    quality : float
        View quality ``Q = S_raw * f_area * f_edge`` in [0, 1] (see `verify`).
    touches_edge : bool
        Whether the box lies within the edge margin of the image border.
    label : str
        The detector's label for this view.
    sequence : int
        Insertion order within its buffer (0 is the first view ever added).
    extras : mapping of str to any, optional
        Per-detection extras carried from [`Detections`][zonda.types.Detections] (a simulator's
        ground truth).
    """

    image: UInt8Array | None
    box_xyxy: FloatArray
    area_ratio: float
    score: float
    distance_m: float
    cam2world: FloatArray
    timestamp_s: float
    quality: float
    touches_edge: bool = False
    label: str = ""
    sequence: int = 0
    extras: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.image is not None:
            img = as_array(self.image, "image", "a rectangular array")
            if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
                raise InvalidInputError(
                    f"image must be a uint8 array of shape (H, W, 3) or None, got {describe(img)}"
                )
            object.__setattr__(self, "image", img)
        object.__setattr__(
            self, "box_xyxy", check_array(self.box_xyxy, "box_xyxy", shape=(4,), finite=True)
        )
        for name, low, high in (
            ("area_ratio", 0.0, 1.0),
            ("score", 0.0, 1.0),
            ("quality", 0.0, 1.0),
            ("distance_m", 0.0, math.inf),
        ):
            value = check_finite_scalar(getattr(self, name), name)
            if not low <= value <= high:
                raise InvalidInputError(f"{name} must be in [{low}, {high}], got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "cam2world", check_pose(self.cam2world, "cam2world"))
        object.__setattr__(
            self, "timestamp_s", check_finite_scalar(self.timestamp_s, "timestamp_s")
        )
        object.__setattr__(self, "touches_edge", bool(self.touches_edge))
        object.__setattr__(self, "extras", _frozen_arrays(self.extras, "extras"))
