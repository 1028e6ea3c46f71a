"""One floor's Object-Semantic-Traversable map and its per-frame update (DESIGN.md 4.1-4.3).

:meth:`FloorMap.integrate` back-projects the depth image once (at the configured stride, person
pixels excluded), drops and counts points outside the grid and the floor's height band, and feeds
the same points to the traversable map (column segments), the semantic map (cells in view) and
the object map (voxel observations plus detection evidence).

The back-projection is separable: with ``r_x(u) = (u - cx) / fx`` and ``r_y(v) = (v - cy) / fy``
the world direction of pixel ``(v, u)`` is ``R[:, 0] r_x(u) + R[:, 1] r_y(v) + R[:, 2]``, an
outer sum of two vectors per axis; points are ``t + d * direction`` in float32, relative to the
grid origin and the base height so float32 keeps sub-millimetre precision.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, BoolArray, FloatArray
from zonda._validation import check_array, check_finite_scalar, describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.maps._common import IntegrationStats, Workspace, check_height
from zonda.maps._object_map import ObjectMap, detection_confidence, distance_factor, fov_factor
from zonda.maps._semantic_map import SemanticMap
from zonda.maps._traversable_map import TraversableMap
from zonda.types import CameraIntrinsics, Detections, Observation

__all__ = ["FloorMap"]

_FORMAT = "zonda.maps.FloorMap/1"


class FloorMap:
    """The object, semantic and traversable maps of one floor on one grid.

    Parameters
    ----------
    grid : GridSpec
        The floor's grid.
    base_height_m : float
        World z of the floor; maps keep points within ``config.maps.height_band_m`` of it.
    config : ZondaConfig, optional
        Uses ``config.maps`` (depth range, stride, factors, band, alpha, instances) and
        ``config.robot`` (overhead gap, ``max_step_m``, radius). Defaults to ``ZondaConfig()``.

    Attributes
    ----------
    grid : GridSpec
    base_height_m : float
    config : ZondaConfig
    objects : ObjectMap
    semantic : SemanticMap
    traversable : TraversableMap

    Examples
    --------
    >>> from zonda.geometry import cam2base_forward, compose, pose_from_xyz_yaw
    >>> k = CameraIntrinsics.from_hfov(64, 48, np.radians(79.0))
    >>> base2world = pose_from_xyz_yaw(0.0, 0.0, 0.0, 0.0)
    >>> cam2world = compose(base2world, cam2base_forward(0.88, pitch_rad=0.5))
    >>> obs = Observation(np.full((48, 64), 2.0, np.float32), k, cam2world, base2world, 0.0)
    >>> fmap = FloorMap.create((0.0, 0.0), 0.0)
    >>> stats = fmap.integrate(obs, Detections.empty(), 0.7)
    >>> stats.points_used == stats.points_valid, bool(fmap.semantic.observed.any())
    (True, True)
    """

    def __init__(
        self, grid: GridSpec, base_height_m: float, config: ZondaConfig | None = None
    ) -> None:
        if not isinstance(grid, GridSpec):
            raise InvalidInputError(f"grid must be a GridSpec, got {describe(grid)}")
        if config is None:
            config = ZondaConfig()
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig or None, got {describe(config)}")
        self.grid = grid
        self.base_height_m = check_height(base_height_m, "base_height_m")
        self.config = config
        maps, robot = config.maps, config.robot
        self.objects = ObjectMap(
            grid,
            self.base_height_m,
            voxel_size_m=maps.voxel_size_m,
            height_band_m=maps.height_band_m,
            instance_min_confidence=maps.instance_min_confidence,
            instance_match_radius_m=maps.instance_match_radius_m,
        )
        self.semantic = SemanticMap(grid, alpha=maps.semantic_alpha)
        self.traversable = TraversableMap(
            grid,
            self.base_height_m,
            height_band_m=maps.height_band_m,
            overhead_gap_m=robot.overhead_gap_m,
            max_step_m=robot.max_step_m,
        )
        self._min_depth = float(maps.min_depth_m)
        self._max_depth = float(maps.max_depth_m)
        self._stride = int(maps.depth_stride)
        self._rays: dict[tuple[CameraIntrinsics, int], tuple[Any, Any]] = {}
        self._ws = Workspace()

    @classmethod
    def create(
        cls,
        center_xy: ArrayLike,
        base_height_m: float,
        config: ZondaConfig | None = None,
    ) -> FloorMap:
        """A floor map on a square grid of ``config.maps.extent_m`` centred on ``center_xy``.

        Raises
        ------
        InvalidInputError
            When ``center_xy`` is not two finite numbers.
        """
        cfg = config if config is not None else ZondaConfig()
        if not isinstance(cfg, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig or None, got {describe(cfg)}")
        centre = check_array(center_xy, "center_xy", shape=(2,), finite=True, kinds="biuf")
        grid = GridSpec.centered_on(
            float(centre[0]), float(centre[1]), cfg.maps.extent_m, cfg.maps.resolution_m
        )
        return cls(grid, base_height_m, cfg)

    # ------------------------------------------------------------------ helpers
    def _ray_tables(self, k: CameraIntrinsics, stride: int) -> tuple[Any, Any]:
        key = (k, stride)
        if key not in self._rays:
            rx = (np.arange(0, k.width, stride) - k.cx) / k.fx
            ry = (np.arange(0, k.height, stride) - k.cy) / k.fy
            self._rays[key] = (rx, ry)
        return self._rays[key]

    def planning_mask(self, robot_radius_m: float | None = None) -> BoolArray:
        """The traversable map's planning mask; the radius defaults to ``config.robot``."""
        radius = self.config.robot.radius_m if robot_radius_m is None else robot_radius_m
        return self.traversable.planning_mask(radius)

    @property
    def nbytes(self) -> int:
        """Bytes of the three maps' state."""
        return self.objects.nbytes + self.semantic.nbytes + self.traversable.nbytes

    # ------------------------------------------------------------------ integration
    def integrate(
        self,
        observation: Observation,
        detections: Detections,
        image_similarity: float | None,
        *,
        exclude_mask: ArrayLike | None = None,
    ) -> IntegrationStats:
        """Update the three maps with one frame.

        Parameters
        ----------
        observation : Observation
            Depth, intrinsics and ``cam2world``.
        detections : Detections
            This frame's detections (may be empty). Masks, when present, must be (N, H, W);
            detections without masks use their boxes. Each adds
            ``delta = clip(S_det * f_fov * f_dist, 0, 1)`` to the voxels of its points.
        image_similarity : float or None
            The frame's ``sim`` for the semantic map; ``None`` leaves the semantic map as is.
        exclude_mask : array-like of shape (H, W), bool, optional, keyword-only
            Pixels to ignore in every map (people).

        Returns
        -------
        IntegrationStats

        Raises
        ------
        InvalidInputError
            Wrong types, masks or exclusion masks of another image size, or a non-finite
            similarity.
        """
        if not isinstance(observation, Observation):
            raise InvalidInputError(
                f"observation must be an Observation, got {describe(observation)}"
            )
        if not isinstance(detections, Detections):
            raise InvalidInputError(f"detections must be Detections, got {describe(detections)}")
        k = observation.intrinsics
        h, w = k.shape
        if detections.masks is not None and detections.masks.shape[1:] != (h, w):
            raise InvalidInputError(
                f"detections.masks must have shape (N, H, W) = ({len(detections)}, {h}, {w}) "
                f"to match the depth image, got {detections.masks.shape}"
            )
        exclude: BoolArray | None = None
        if exclude_mask is not None:
            exclude = check_array(
                exclude_mask,
                "exclude_mask",
                shape=(h, w),
                dtype=bool,
                kinds="b",
                shape_hint=f"(H, W) = ({h}, {w})",
            )
        sim = (
            None
            if image_similarity is None
            else check_finite_scalar(image_similarity, "image_similarity")
        )
        s = self._stride
        depth = observation.depth[::s, ::s]
        shape = depth.shape
        ws = self._ws
        low_d = self._min_depth if self._min_depth > 0.0 else float(np.finfo(np.float32).tiny)
        valid = ws.get("valid", shape, bool)
        tmp = ws.get("tmp_bool", shape, bool)
        with np.errstate(invalid="ignore"):
            np.greater_equal(depth, low_d, out=valid)
            np.less_equal(depth, self._max_depth, out=tmp)
        valid &= tmp
        if exclude is not None:
            np.logical_not(exclude[::s, ::s], out=tmp)
            valid &= tmp
        n_valid = int(np.count_nonzero(valid))
        if n_valid == 0:
            self.objects.integrate_local(*_EMPTY_POINTS, [], [], np.zeros(0))
            return IntegrationStats()
        rx, ry = self._ray_tables(k, s)
        rot = observation.cam2world[:3, :3]
        x0, y0 = self.grid.origin_xy
        shift = observation.cam2world[:3, 3] - np.array([x0, y0, self.base_height_m])
        coords = []
        with np.errstate(invalid="ignore", over="ignore"):
            for axis, name in enumerate(("px", "py", "pz")):
                p = ws.get(name, shape, np.float32)
                np.add.outer(
                    (rot[axis, 1] * ry + rot[axis, 2]).astype(np.float32),
                    (rot[axis, 0] * rx).astype(np.float32),
                    out=p,
                )
                p *= depth
                p += np.float32(shift[axis])
                coords.append(p)
            px, py, pz = coords
            rows_n, cols_n = self.grid.shape
            res = self.grid.resolution_m
            reach = self._max_depth * math.sqrt(1.0 + float(np.max(rx**2)) + float(np.max(ry**2)))
            x_min, x_max, y_min, y_max = self.grid.extent_xy
            cam_x, cam_y = observation.cam2world[0, 3], observation.cam2world[1, 3]
            inside_all = (
                cam_x - reach > x_min + res
                and cam_x + reach < x_max - res
                and cam_y - reach > y_min + res
                and cam_y + reach < y_max - res
            )
            keep = ws.get("keep", shape, bool)
            low, high = self.traversable.height_band_m
            np.greater_equal(pz, np.float32(low), out=keep)
            np.less_equal(pz, np.float32(high), out=tmp)
            keep &= tmp
            ok_xy = valid
            if inside_all:
                n_grid = n_valid
            else:
                in_grid = ws.get("in_grid", shape, bool)
                np.greater_equal(px, 0, out=in_grid)
                for arr, op, bound in (
                    (py, np.greater_equal, 0.0),
                    (px, np.less, cols_n * res),
                    (py, np.less, rows_n * res),
                ):
                    op(arr, np.float32(bound), out=tmp)
                    in_grid &= tmp
                in_grid &= valid
                n_grid = int(np.count_nonzero(in_grid))
                ok_xy = in_grid
            keep &= ok_xy
        n_used = int(np.count_nonzero(keep))
        inv = np.float32(1.0 / res)
        flat_keep = keep.reshape(-1)
        zk = np.compress(flat_keep, pz.reshape(-1), out=ws.get("zk", n_used, np.float32))
        yk = np.compress(flat_keep, py.reshape(-1), out=ws.get("yk", n_used, np.float32))
        xk = np.compress(flat_keep, px.reshape(-1), out=ws.get("xk", n_used, np.float32))
        scaled = ws.get("scaled", n_used, np.float32)
        rows = ws.get("rows", n_used, np.int64)
        cols = ws.get("cols", n_used, np.int64)
        np.multiply(yk, inv, out=scaled)
        np.copyto(rows, scaled, casting="unsafe")
        np.minimum(rows, rows_n - 1, out=rows)
        np.multiply(xk, inv, out=scaled)
        np.copyto(cols, scaled, casting="unsafe")
        np.minimum(cols, cols_n - 1, out=cols)
        window = None
        local_cell = None
        touched = np.zeros(0, dtype=np.int64)
        if n_used:
            window = (int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max()))
            local_cell = ws.get("local_cell", n_used, np.int64)
            np.subtract(rows, window[0], out=local_cell)
            local_cell *= window[3] - window[2] + 1
            local_cell += cols
            local_cell -= window[2]
            touched = self.traversable.integrate_window(local_cell, zk, window)
        cells_in_view = 0
        if sim is not None and touched.size:
            fwd = rot[:, 2]
            yaw = math.atan2(fwd[1], fwd[0]) if math.hypot(fwd[0], fwd[1]) > 1e-9 else 0.0
            cam_xy = (float(cam_x), float(cam_y))
            cells_in_view = self.semantic._integrate_flat(touched, cam_xy, yaw, k.hfov_rad, sim)
        det_points, labels, deltas = self._detection_points(detections, k, valid, depth, keep, h, w)
        self.objects.integrate_local(
            xk,
            yk,
            zk,
            rows,
            cols,
            det_points,
            labels,
            deltas,
            window=window,
            local_cell=local_cell,
        )
        used = sum(1 for p, d in zip(det_points, deltas, strict=True) if p.size and d > 0)
        return IntegrationStats(
            points_valid=n_valid,
            points_used=n_used,
            points_outside_grid=n_valid - n_grid,
            points_outside_band=n_grid - n_used,
            cells_in_view=cells_in_view,
            detections_used=used,
        )

    def _detection_points(
        self,
        detections: Detections,
        k: CameraIntrinsics,
        valid: BoolArray,
        depth: Any,
        keep: BoolArray,
        h: int,
        w: int,
    ) -> tuple[list[Any], list[str], FloatArray]:
        """Per detection: indices of its kept points, label, and delta."""
        n = len(detections)
        if n == 0:
            return [], [], np.zeros(0)
        maps = self.config.maps
        s = self._stride
        row_start: Any = None
        medians = np.full(n, np.nan)
        det_points: list[Any] = []
        for i in range(n):
            if detections.masks is not None:
                mask = detections.masks[i, ::s, ::s]
                rows_hit = np.flatnonzero(mask.any(axis=1))
                if rows_hit.size == 0:
                    det_points.append(np.zeros(0, dtype=np.int64))
                    continue
                r0, r1 = int(rows_hit[0]), int(rows_hit[-1]) + 1
                cols_hit = np.flatnonzero(mask[r0:r1].any(axis=0))
                c0, c1 = int(cols_hit[0]), int(cols_hit[-1]) + 1
                seen = mask[r0:r1, c0:c1] & valid[r0:r1, c0:c1]
            else:  # boxes only: the box interior
                x_min, y_min, x_max, y_max = detections.boxes_xyxy[i]
                r0 = max(0, math.ceil(max(y_min, 0.0) / s))
                r1 = min(valid.shape[0], math.floor(min(y_max, h - 1) / s) + 1)
                c0 = max(0, math.ceil(max(x_min, 0.0) / s))
                c1 = min(valid.shape[1], math.floor(min(x_max, w - 1) / s) + 1)
                seen = valid[r0:r1, c0:c1].copy()
            if not seen.any():
                det_points.append(np.zeros(0, dtype=np.int64))
                continue
            medians[i] = float(np.median(depth[r0:r1, c0:c1][seen]))
            if row_start is None:  # index of the first kept pixel of each row
                counts = np.count_nonzero(keep, axis=1)
                row_start = np.cumsum(counts) - counts
            # index among kept points = kept pixels before the row + before the crop + in it
            kept_crop = keep[r0:r1, c0:c1]
            before = np.count_nonzero(keep[r0:r1, :c0], axis=1) + row_start[r0:r1] - 1
            rank = np.cumsum(kept_crop, axis=1, dtype=np.int64)
            rank += before[:, None]
            seen &= kept_crop
            det_points.append(rank[seen])
        f_fov = fov_factor(
            detections.boxes_xyxy,
            k,
            full_rho=maps.fov_full_rho,
            edge_factor=maps.fov_edge_factor,
        )
        f_dist = distance_factor(medians, full_m=maps.dist_full_m, zero_m=maps.dist_zero_m)
        deltas = detection_confidence(detections.scores, f_fov, f_dist)
        return det_points, list(detections.labels), deltas

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> Path:
        """Write the floor map to one ``.npz`` file (arrays plus JSON metadata, no pickle).

        ``.npz`` is appended when ``path`` has another suffix. The round trip through
        :meth:`load` is lossless: every array and counter is restored exactly.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_name(p.name + ".npz")
        arrays: dict[str, Any] = {}
        for name, arr in self.traversable.state().items():
            arrays["traversable__" + name] = arr
        for name, arr in self.semantic.state().items():
            arrays["semantic__" + name] = arr
        obj_arrays, obj_meta = self.objects.state()
        for name, arr in obj_arrays.items():
            arrays["objects__" + name] = arr
        meta = {
            "format": _FORMAT,
            "grid": self.grid.to_dict(),
            "base_height_m": self.base_height_m,
            "config": self.config.to_dict(),
            "objects": obj_meta,
        }
        blob = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
        np.savez_compressed(p, meta=blob, **arrays)
        return p

    @classmethod
    def load(cls, path: str | Path) -> FloorMap:
        """Read a floor map written by :meth:`save`.

        Raises
        ------
        InvalidInputError
            When the file is not a zonda floor map or its arrays do not fit its metadata.
        FileNotFoundError
            When the file does not exist.
        """
        with np.load(Path(path), allow_pickle=False) as data:
            if "meta" not in data.files:
                raise InvalidInputError(f"{path} is not a zonda floor map (no 'meta' entry)")
            meta = json.loads(bytes(data["meta"]).decode("utf-8"))
            if meta.get("format") != _FORMAT:
                raise InvalidInputError(
                    f"{path} has format {meta.get('format')!r}, expected {_FORMAT!r}"
                )
            fmap = cls(
                GridSpec.from_dict(meta["grid"]),
                meta["base_height_m"],
                ZondaConfig.from_dict(meta["config"]),
            )
            groups: dict[str, dict[str, Any]] = {"traversable": {}, "semantic": {}, "objects": {}}
            for name in data.files:
                if "__" in name:
                    group, key = name.split("__", 1)
                    if group in groups:
                        groups[group][key] = data[name]
        fmap.traversable.set_state(groups["traversable"])
        fmap.semantic.set_state(groups["semantic"])
        fmap.objects.set_state(groups["objects"], meta["objects"])
        return fmap


_EMPTY_POINTS = (
    np.zeros(0, np.float32),
    np.zeros(0, np.float32),
    np.zeros(0, np.float32),
    np.zeros(0, np.int64),
    np.zeros(0, np.int64),
)
