"""The object map: a sparse voxel store of per-class detection evidence (see
``docs/method/maps.md``).

Each detection's mask pixels with valid depth become world points, voxelised at
``voxel_size_m`` (0.1 m) with packed ``int64`` keys ``(iy * CV + ix) * ZV + iz`` (no dense 3D
array, no per-voxel Python objects). A detection adds its confidence

``delta = clip(S_det * f_fov * f_dist, 0, 1)``

once per frame to every voxel it covers (several detections of one label in a frame: the
largest delta). Every voxel that received any valid depth point in a frame counts one
observation ``n_obs``, detected or not, so ``V(v, c) = sum_delta(v, c) / n_obs(v)`` lies in
[0, 1] and falls when the voxel is seen again without the detection.

Bird's-eye view: ``C(x, y) = argmax_c sum_z V(x, y, z, c)`` (ties go to the label seen first),
confidence ``max_z V(x, y, z, C(x, y))``. Instances are 8-connected components of same-label
cells with confidence >= 0.1; ids persist across refreshes (largest cell overlap first, then the
nearest unmatched centroid within 0.5 m), and a refresh happens on access and at least every 64
integrated frames.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import check_array, check_in_range, check_positive, describe
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.maps._common import (
    SortedStore,
    Workspace,
    check_band,
    check_height,
    unique_inverse,
    unique_sorted,
)
from zonda.maps._object_instances import (
    ObjectInstance,
    build_instances,
    component_centroids,
    frames_seen_hits,
    label_components,
    match_components,
)

__all__ = ["ObjectInstance", "ObjectMap"]

_CLASS_BITS = 20
_CLASS_MOD = 1 << _CLASS_BITS
_MAX_LOCAL_BINS = 8_000_000
_LOG_FRAMES = 64


class ObjectMap:
    """Sparse voxel map of per-class detection evidence with a BEV and instances.

    Parameters
    ----------
    grid : GridSpec
        The floor's 2D grid; voxel columns are aligned with its origin.
    base_height_m : float
        The floor's base height (world z); voxels span ``height_band_m`` around it.
    voxel_size_m : float, keyword-only
        Voxel side (m).
    height_band_m : tuple of float, keyword-only
        ``(low, high)`` relative to the base height; points outside are dropped.
    instance_min_confidence : float, keyword-only
        BEV cells below this confidence belong to no instance.
    instance_match_radius_m : float, keyword-only
        Centroid distance that keeps an unmatched instance's id (m).

    Attributes
    ----------
    class_names : list of str
        Labels in the order first seen; ``bev_labels`` indexes into it.

    Raises
    ------
    InvalidInputError
        Bad grid or parameters, or a grid too large for 64-bit voxel keys.

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 0.1, (10, 10))
    >>> omap = ObjectMap(g, 0.0)
    >>> pts = np.array([[0.55, 0.55, 0.45], [0.55, 0.55, 0.05]])
    >>> omap.integrate(pts, labels=["chair"], delta=[0.8], membership=[[True, False]])
    2
    >>> omap.class_names, int(omap.bev_labels()[5, 5]), round(float(omap.bev_confidence()[5, 5]), 2)
    (['chair'], 0, 0.8)
    >>> [(i.id, i.label, i.frames_seen) for i in omap.instances()]
    [(0, 'chair', 1)]
    """

    def __init__(
        self,
        grid: GridSpec,
        base_height_m: float,
        *,
        voxel_size_m: float = 0.1,
        height_band_m: tuple[float, float] = (-1.5, 2.6),
        instance_min_confidence: float = 0.1,
        instance_match_radius_m: float = 0.5,
    ) -> None:
        if not isinstance(grid, GridSpec):
            raise InvalidInputError(f"grid must be a GridSpec, got {type(grid).__name__}")
        self.grid = grid
        self.base_height_m = check_height(base_height_m, "base_height_m")
        self.voxel_size_m = check_positive(voxel_size_m, "voxel_size_m")
        self.height_band_m = check_band(height_band_m)
        self.instance_min_confidence = check_in_range(
            instance_min_confidence, "instance_min_confidence", 0.0, 1.0
        )
        self.instance_match_radius_m = check_positive(
            instance_match_radius_m, "instance_match_radius_m", allow_zero=True
        )
        rows, cols = grid.shape
        vs = self.voxel_size_m
        self._aligned = abs(vs - grid.resolution_m) <= 1e-12 * max(vs, 1.0)
        self._cv = cols if self._aligned else math.ceil(cols * grid.resolution_m / vs - 1e-9)
        self._rv = rows if self._aligned else math.ceil(rows * grid.resolution_m / vs - 1e-9)
        low, high = self.height_band_m
        self._zv = max(1, math.ceil((high - low) / vs - 1e-9))
        if self._rv * self._cv * self._zv * _CLASS_MOD >= 2**62:
            raise InvalidInputError(
                f"grid {grid.shape} with voxel_size_m {vs} has too many voxels for 64-bit keys"
            )
        self.class_names: list[str] = []
        self._class_index: dict[str, int] = {}
        self._obs = SortedStore({"n": np.int32})
        self._ev = SortedStore({"sum": np.float64, "ndet": np.int32}, pending_min=4096)
        self._frame = 0
        self._bev: tuple[IntArray, FloatArray] | None = None
        # instance tracking
        self._inst_grid = np.full(grid.shape, -1, dtype=np.int32)
        self._instances: dict[int, ObjectInstance] = {}
        self._next_id = 0
        self._log: list[tuple[int, int, IntArray]] = []
        self._inst_dirty = False
        self._ws = Workspace()

    # ------------------------------------------------------------------ integration
    def integrate(
        self,
        points_world: ArrayLike,
        *,
        labels: Sequence[str],
        delta: ArrayLike,
        membership: ArrayLike,
    ) -> int:
        """Add one frame: every valid point counts an observation, detections add evidence.

        Parameters
        ----------
        points_world : array-like of shape (N, 3)
            All valid depth points of the frame (world frame); points outside the grid or the
            height band are dropped.
        labels : sequence of str, length D, keyword-only
            Label of each detection.
        delta : array-like of shape (D,), keyword-only
            Confidence of each detection (see
            [`detection_confidence`][zonda.maps.detection_confidence]), in [0, 1].
        membership : array-like of shape (D, N), bool, keyword-only
            ``membership[d, i]``: point ``i`` belongs to detection ``d``'s mask.

        Returns
        -------
        int
            Points used (inside the grid and band).

        Raises
        ------
        InvalidInputError
            Mismatched lengths, deltas outside [0, 1] or non-string labels.
        """
        pts = check_array(points_world, "points_world", shape=(None, 3), shape_hint="(N, 3)")
        n = pts.shape[0]
        if isinstance(labels, str) or not all(isinstance(lab, str) for lab in labels):
            raise InvalidInputError(f"labels must be a sequence of str, got {describe(labels)}")
        d = len(labels)
        deltas = check_array(
            delta, "delta", shape=(d,), finite=True, kinds="biuf", shape_hint=f"(D,) = ({d},)"
        )
        if np.any((deltas < 0.0) | (deltas > 1.0)):
            raise InvalidInputError(f"delta must be in [0, 1], got {deltas.tolist()}")
        member = check_array(
            np.zeros((d, n), dtype=bool) if np.size(membership) == 0 else membership,
            "membership",
            shape=(d, n),
            dtype=bool,
            kinds="b",
            shape_hint=f"(D, N) = ({d}, {n})",
        )
        finite = np.all(np.isfinite(pts), axis=1)
        x0, y0 = self.grid.origin_xy
        xl = pts[:, 0] - x0
        yl = pts[:, 1] - y0
        zr = pts[:, 2] - self.base_height_m
        rows, cols = self.grid.shape
        res = self.grid.resolution_m
        low, high = self.height_band_m
        with np.errstate(invalid="ignore"):
            keep = (
                finite
                & (xl >= 0)
                & (xl < cols * res)
                & (yl >= 0)
                & (yl < rows * res)
                & (zr >= low)
                & (zr <= high)
            )
        rank = np.cumsum(keep) - 1
        det_points = [rank[np.flatnonzero(member[i] & keep)] for i in range(d)]
        gr = np.minimum((yl[keep] / res).astype(np.int64), rows - 1)
        gc = np.minimum((xl[keep] / res).astype(np.int64), cols - 1)
        self.integrate_local(xl[keep], yl[keep], zr[keep], gr, gc, det_points, list(labels), deltas)
        return int(keep.sum())

    def integrate_local(
        self,
        x_local: Any,
        y_local: Any,
        z_rel: Any,
        rows: Any,
        cols: Any,
        det_points: Sequence[IntArray],
        labels: Sequence[str],
        deltas: FloatArray,
        window: tuple[int, int, int, int] | None = None,
        local_cell: IntArray | None = None,
    ) -> None:
        """Fast path for points already filtered to the grid and band (used by FloorMap).

        Parameters
        ----------
        x_local, y_local : numpy.ndarray of shape (N,)
            ``x - x0`` and ``y - y0`` of the grid origin (m); only read when the voxel size
            differs from the grid resolution.
        z_rel : numpy.ndarray of shape (N,)
            Height above the base height, inside the band.
        rows, cols : numpy.ndarray of shape (N,), int
            Grid cells of the points.
        det_points : sequence of D int arrays
            Indices (into the N points) of each detection's points.
        labels : sequence of D str
        deltas : numpy.ndarray of shape (D,)
        window : tuple of int, optional
            ``(r0, r1, c0, c1)`` inclusive cell bounds of the points.
        local_cell : numpy.ndarray of shape (N,), int64, optional
            ``(row - r0) * (c1 - c0 + 1) + (col - c0)``, reused when voxels align with cells.
        """
        self._frame += 1
        self._bev = None
        if z_rel.size == 0:
            return
        vs = self.voxel_size_m
        n = z_rel.size
        ws = self._ws
        iz = ws.get("iz", n, np.float64)
        np.subtract(z_rel, self.height_band_m[0], out=iz)
        iz *= 1.0 / vs
        izi = ws.get("izi", n, np.int64)
        np.copyto(izi, iz, casting="unsafe")
        np.minimum(izi, self._zv - 1, out=izi)
        if self._aligned:
            if window is None:
                window = (int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max()))
            r0, r1, c0, c1 = window
            wc = c1 - c0 + 1
            if local_cell is None:
                local_cell = (rows - r0) * wc + (cols - c0)
        else:
            iy = np.minimum((y_local / vs).astype(np.int64), self._rv - 1)
            ix = np.minimum((x_local / vs).astype(np.int64), self._cv - 1)
            r0, r1, c0, c1 = int(iy.min()), int(iy.max()), int(ix.min()), int(ix.max())
            wc = c1 - c0 + 1
            local_cell = (iy - r0) * wc + (ix - c0)
        zv = self._zv
        size = (r1 - r0 + 1) * wc * zv
        local: IntArray | None = None
        inverse: IntArray | None = None
        if size <= _MAX_LOCAL_BINS:
            local = ws.get("local", n, np.int64)
            np.multiply(local_cell, zv, out=local)
            local += izi
            occupied = ws.get("occupied", size, bool)
            occupied[:] = False
            occupied[local] = True
            u = np.flatnonzero(occupied)
            lz = u % zv
            col_local = u // zv
            keys = ((col_local // wc + r0) * self._cv + (col_local % wc + c0)) * zv + lz
        else:
            col_local = local_cell
            gkeys = ((col_local // wc + r0) * self._cv + (col_local % wc + c0)) * zv + izi
            keys, inverse = unique_inverse(gkeys)
        active = {i for i, p in enumerate(det_points) if p.size and deltas[i] > 0.0}
        lut: IntArray | None = None
        if local is not None and active:
            lut = ws.get("lut", size, np.int64)
            lut[u] = np.arange(u.size)
        det_vids: list[IntArray] = []
        for i, pts in enumerate(det_points):
            if i not in active:
                det_vids.append(np.zeros(0, dtype=np.int64))
            elif lut is not None and local is not None:
                det_vids.append(lut[local[pts]])
            else:
                assert inverse is not None
                det_vids.append(inverse[pts])
        self._add_frame(keys, det_vids, labels, deltas)

    def integrate_voxels(
        self,
        voxels: Any,
        *,
        window: tuple[int, int, int, int],
        layers: int,
        det_voxels: Sequence[Any],
        labels: Sequence[str],
        deltas: FloatArray,
    ) -> None:
        """Add one frame given as window-local voxel indices (FloorMap's path; aligned voxels).

        Parameters
        ----------
        voxels : numpy.ndarray of shape (N,), int
            ``local_cell * layers + iz`` of every point of the frame, with
            ``local_cell = (row - r0) * (c1 - c0 + 1) + (col - c0)`` and the voxel layer
            ``iz`` in ``[0, ZV)`` (``layers >= ZV`` may pad the layout).
        window : tuple of int, keyword-only
            ``(r0, r1, c0, c1)`` inclusive cell bounds of the layout.
        layers : int, keyword-only
            Layers per cell in the layout.
        det_voxels : sequence of D int arrays, keyword-only
            The same indices for each detection's points (each a subset of ``voxels``' values).
        labels : sequence of D str, keyword-only
        deltas : numpy.ndarray of shape (D,), keyword-only
        """
        self._frame += 1
        self._bev = None
        if voxels.size == 0:
            return
        r0, r1, c0, c1 = window
        wc = c1 - c0 + 1
        size = (r1 - r0 + 1) * wc * layers
        occupied = self._ws.get("occupied", size, bool)
        occupied[:] = False
        occupied[voxels] = True
        u = np.flatnonzero(occupied)
        col_local = u // layers
        lz = u - col_local * layers
        keys = ((col_local // wc + r0) * self._cv + (col_local % wc + c0)) * self._zv + lz
        active = [i for i, p in enumerate(det_voxels) if p.size and deltas[i] > 0.0]
        det_vids: list[IntArray] = [np.zeros(0, dtype=np.int64)] * len(det_voxels)
        if active:
            lut = self._ws.get("lut", size, np.int64)
            lut[u] = np.arange(u.size)
            for i in active:
                det_vids[i] = lut[det_voxels[i]]
        self._add_frame(keys, det_vids, labels, deltas)

    def _add_frame(
        self,
        keys: IntArray,
        det_vids: Sequence[IntArray],
        labels: Sequence[str],
        deltas: FloatArray,
    ) -> None:
        """Count one observation of the frame's voxels ``keys`` (sorted, unique) and add the
        detections' evidence; ``det_vids[i]`` indexes ``keys`` with detection i's points."""
        self._obs.add(keys, {"n": np.ones(keys.size, dtype=np.int32)})
        per_class: dict[int, FloatArray] = {}
        for i, vox in enumerate(det_vids):
            if vox.size == 0 or not deltas[i] > 0.0:
                continue
            c = self._class_of(labels[i])
            best = per_class.get(c)
            if best is None:
                best = per_class[c] = np.zeros(keys.size)
            np.maximum.at(best, vox, deltas[i])
        if not per_class:
            return
        for c in sorted(per_class):
            nz = np.flatnonzero(per_class[c])
            vkeys = keys[nz]
            self._ev.add(
                vkeys * _CLASS_MOD + c,
                {"sum": per_class[c][nz], "ndet": np.ones(nz.size, dtype=np.int32)},
            )
            self._log.append((self._frame, c, self._cells_of_voxels(vkeys)))
        self._inst_dirty = True
        if len({f for f, _, _ in self._log}) > _LOG_FRAMES:
            self._refresh_instances()

    def _class_of(self, label: str) -> int:
        idx = self._class_index.get(label)
        if idx is None:
            if len(self.class_names) >= _CLASS_MOD:
                raise InvalidInputError(f"too many labels (at most {_CLASS_MOD})")
            idx = len(self.class_names)
            self._class_index[label] = idx
            self.class_names.append(label)
        return idx

    def _voxel_cells(self, vkeys: IntArray) -> tuple[IntArray, IntArray]:
        """Grid cells covered by voxels: (index into vkeys, flat cell) pairs.

        Aligned voxels cover exactly their cell; larger voxels cover every cell their footprint
        overlaps; smaller ones the cell of their centre.
        """
        column = vkeys // self._zv
        iy, ix = column // self._cv, column % self._cv
        idx = np.arange(vkeys.size)
        rows, cols = self.grid.shape
        if self._aligned:
            return idx, iy * cols + ix
        scale = self.voxel_size_m / self.grid.resolution_m
        if scale <= 1.0:
            r = np.minimum(((iy + 0.5) * scale).astype(np.int64), rows - 1)
            c = np.minimum(((ix + 0.5) * scale).astype(np.int64), cols - 1)
            return idx, r * cols + c
        span = math.ceil(scale) + 1
        off = np.arange(span)
        r_lo = np.floor(iy * scale + 1e-9).astype(np.int64)
        r_hi = np.minimum(np.ceil((iy + 1) * scale - 1e-9).astype(np.int64), rows)
        c_lo = np.floor(ix * scale + 1e-9).astype(np.int64)
        c_hi = np.minimum(np.ceil((ix + 1) * scale - 1e-9).astype(np.int64), cols)
        rr = r_lo[:, None, None] + off[None, :, None]
        cc = c_lo[:, None, None] + off[None, None, :]
        ok = (rr < r_hi[:, None, None]) & (cc < c_hi[:, None, None])
        shape = (vkeys.size, span, span)
        return np.broadcast_to(idx[:, None, None], shape)[ok], (rr * cols + cc)[ok]

    def _cells_of_voxels(self, vkeys: IntArray) -> IntArray:
        """Unique sorted flat grid cells covered by voxel keys."""
        out: IntArray = unique_sorted(self._voxel_cells(vkeys)[1])
        return out

    # ------------------------------------------------------------------ queries
    def _entries(self) -> tuple[IntArray, IntArray, FloatArray, IntArray]:
        """Evidence entries: voxel keys, class, V = sum_delta / n_obs, flat grid cell."""
        ekeys = self._ev.all_keys()
        vkeys = ekeys // _CLASS_MOD
        cls = (ekeys % _CLASS_MOD).astype(np.int64)
        n_obs = self._obs.lookup(vkeys, "n").astype(np.float64)
        conf = self._ev.all_values("sum") / np.maximum(n_obs, 1.0)
        idx, flat = self._voxel_cells(vkeys)
        if not self._aligned:
            vkeys, cls, conf = vkeys[idx], cls[idx], conf[idx]
        return vkeys, cls, conf, flat

    def _compute_bev(self) -> tuple[IntArray, FloatArray]:
        if self._bev is not None:
            return self._bev
        rows, cols = self.grid.shape
        labels = np.full(rows * cols, -1, dtype=np.int64)
        conf_grid = np.zeros(rows * cols)
        _, cls, conf, flat = self._entries()
        if cls.size:
            nc = max(len(self.class_names), 1)
            pair = flat * nc + cls
            order = np.argsort(pair, kind="stable")
            sp = pair[order]
            starts = np.flatnonzero(np.r_[True, sp[1:] != sp[:-1]])
            sums = np.add.reduceat(conf[order], starts)
            pu = sp[starts]
            pcell, pcls = pu // nc, pu % nc
            best = np.lexsort((pcls, -sums, pcell))
            first = np.r_[True, pcell[best][1:] != pcell[best][:-1]]
            chosen = best[first]
            labels[pcell[chosen]] = pcls[chosen]
            sel = cls == labels[flat]
            np.maximum.at(conf_grid, flat[sel], conf[sel])
        self._bev = (labels.reshape(rows, cols), conf_grid.reshape(rows, cols))
        return self._bev

    def bev_labels(self) -> IntArray:
        """(R, C) int64 label index into `class_names` per cell, -1 where none.

        ``C(x, y) = argmax_c sum_z V(x, y, z, c)``; ties go to the label seen first.
        """
        return self._compute_bev()[0].copy()

    def bev_confidence(self) -> FloatArray:
        """(R, C) float64 ``max_z V(x, y, z, C(x, y))``, 0 where no label."""
        return self._compute_bev()[1].copy()

    def bev_label_names(self) -> Any:
        """(R, C) array of label strings, ``""`` where a cell has no label.

        Returns
        -------
        numpy.ndarray of shape (R, C), dtype str
        """
        labels = self._compute_bev()[0]
        table = np.array([*self.class_names, ""], dtype=str)
        return table[np.where(labels >= 0, labels, len(self.class_names))]

    def label_mask(self, label: str, *, min_confidence: float = 0.0) -> BoolArray:
        """(R, C) bool: cells whose BEV label is ``label`` with confidence >= ``min_confidence``.

        An unknown label gives an all-false mask.

        Raises
        ------
        InvalidInputError
            When ``label`` is not a str or the confidence is outside [0, 1].
        """
        if not isinstance(label, str):
            raise InvalidInputError(f"label must be a str, got {describe(label)}")
        threshold = check_in_range(min_confidence, "min_confidence", 0.0, 1.0)
        labels, conf = self._compute_bev()
        idx = self._class_index.get(label)
        if idx is None:
            return np.zeros(self.grid.shape, dtype=bool)
        out: BoolArray = (labels == idx) & (conf >= threshold)
        return out

    def voxel_confidence(self) -> tuple[FloatArray, list[str], FloatArray]:
        """Every evidence entry: voxel centres (E, 3) world, labels (E), ``V`` (E,)."""
        vkeys, cls, conf, _ = self._entries()
        centres = self._voxel_centres(vkeys)
        return centres, [self.class_names[c] for c in cls.tolist()], conf

    def _voxel_centres(self, vkeys: IntArray) -> FloatArray:
        iz = vkeys % self._zv
        column = vkeys // self._zv
        iy, ix = column // self._cv, column % self._cv
        vs = self.voxel_size_m
        x0, y0 = self.grid.origin_xy
        z0 = self.base_height_m + self.height_band_m[0]
        return np.stack([x0 + (ix + 0.5) * vs, y0 + (iy + 0.5) * vs, z0 + (iz + 0.5) * vs], axis=1)

    @property
    def voxels_aligned(self) -> bool:
        """Whether voxel columns coincide with grid cells (voxel size == resolution)."""
        return bool(self._aligned)

    @property
    def n_layers(self) -> int:
        """Voxel layers in the height band (``ceil(band width / voxel_size_m)``)."""
        return int(self._zv)

    @property
    def n_observed_voxels(self) -> int:
        """Voxels that received at least one valid depth point."""
        return len(self._obs)

    @property
    def nbytes(self) -> int:
        """Bytes of the sparse stores and the instance grid."""
        return int(self._obs.nbytes + self._ev.nbytes + self._inst_grid.nbytes)

    # ------------------------------------------------------------------ instances
    def instances(self) -> list[ObjectInstance]:
        """Current instances, sorted by id."""
        if self._inst_dirty:
            self._refresh_instances()
        return self.last_instances()

    def last_instances(self) -> list[ObjectInstance]:
        """The instances as last computed, sorted by id, without recomputing them from newer
        evidence: for a viewer, as when instances are recomputed decides how new components
        are matched to old ids."""
        return [self._instances[k] for k in sorted(self._instances)]

    def instance(self, instance_id: int) -> ObjectInstance:
        """The instance with this id.

        Raises
        ------
        InvalidInputError
            When no current instance has this id.
        """
        if self._inst_dirty:
            self._refresh_instances()
        found = self._instances.get(int(instance_id)) if isinstance(instance_id, int) else None
        if found is None:
            raise InvalidInputError(
                f"instance_id must be one of the current ids {sorted(self._instances)}, "
                f"got {instance_id!r}"
            )
        return found

    def instance_grid(self) -> Any:
        """(R, C) int32 instance id per cell, -1 where none."""
        if self._inst_dirty:
            self._refresh_instances()
        return self._inst_grid.copy()

    def _refresh_instances(self) -> None:
        labels, conf = self._compute_bev()
        comp, comp_label = label_components(labels, conf, self.instance_min_confidence)
        n_comp = len(comp_label)
        comp_flat = comp.reshape(-1)
        comp_cls = np.array(comp_label, dtype=np.int64)
        # centroids and confidences of components
        vkeys, cls, vconf, flat = self._entries()
        cid = comp_flat[flat] if flat.size else np.zeros(0, dtype=np.int64)
        ok = cid >= 0
        ok[ok] = cls[ok] == comp_cls[cid[ok]]
        cent = component_centroids(cid[ok], vconf[ok], self._voxel_centres(vkeys[ok]), n_comp)
        cconf = np.zeros(n_comp)
        in_comp = comp_flat >= 0
        np.maximum.at(cconf, comp_flat[in_comp], conf.reshape(-1)[in_comp])
        previous_cls = {k: self._class_index[v.label] for k, v in self._instances.items()}
        ids, self._next_id = match_components(
            comp_flat,
            comp_cls,
            cent,
            self._inst_grid.reshape(-1),
            self._instances,
            previous_cls,
            self._next_id,
            self.instance_match_radius_m,
        )
        hits = frames_seen_hits(self._log, comp_flat, comp_cls)
        self._log = []
        seen_before = [self._instances.get(int(i)) for i in ids.tolist()]
        frames_seen = hits + np.array(
            [0 if prev is None else prev.frames_seen for prev in seen_before], dtype=np.int64
        )
        self._instances, self._inst_grid = build_instances(
            comp_flat,
            ids,
            [self.class_names[c] for c in comp_label],
            cent,
            cconf,
            frames_seen,
            self.grid.shape,
        )
        self._inst_dirty = False

    # ------------------------------------------------------------------ persistence
    def state(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """Arrays and JSON-ready metadata that define the map (for saving)."""
        self._obs.consolidate()
        self._ev.consolidate()
        ids = sorted(self._instances)
        insts = [self._instances[k] for k in ids]
        log_cells = [e[2] for e in self._log]
        arrays = {
            "obs_keys": self._obs.keys,
            "obs_n": self._obs.values["n"],
            "ev_keys": self._ev.keys,
            "ev_sum": self._ev.values["sum"],
            "ev_ndet": self._ev.values["ndet"],
            "inst_grid": self._inst_grid,
            "inst_centroids": np.array([i.centroid_world for i in insts]).reshape(-1, 3),
            "inst_confidence": np.array([i.confidence for i in insts], dtype=np.float64),
            "log_cells": np.concatenate(log_cells) if log_cells else np.zeros(0, np.int64),
        }
        meta = {
            "class_names": list(self.class_names),
            "frame": self._frame,
            "next_id": self._next_id,
            "inst_dirty": self._inst_dirty,
            "instances": [[i.id, i.label, i.frames_seen] for i in insts],
            "log": [[e[0], e[1], int(e[2].size)] for e in self._log],
        }
        return arrays, meta

    def set_state(self, arrays: dict[str, Any], meta: dict[str, Any]) -> None:
        """Restore `state` output.

        Raises
        ------
        InvalidInputError
            When arrays or metadata are missing or inconsistent.
        """
        try:
            self._obs.set_state(np.asarray(arrays["obs_keys"]), {"n": arrays["obs_n"]})
            self._ev.set_state(
                np.asarray(arrays["ev_keys"]),
                {"sum": arrays["ev_sum"], "ndet": arrays["ev_ndet"]},
            )
            inst_grid = np.asarray(arrays["inst_grid"])
            if inst_grid.shape != self.grid.shape:
                raise InvalidInputError(
                    f"inst_grid must have shape {self.grid.shape}, got {inst_grid.shape}"
                )
            self._inst_grid = inst_grid.astype(np.int32)
            self.class_names = [str(s) for s in meta["class_names"]]
            self._class_index = {s: i for i, s in enumerate(self.class_names)}
            self._frame = int(meta["frame"])
            self._next_id = int(meta["next_id"])
            self._inst_dirty = bool(meta["inst_dirty"])
            cols = self.grid.shape[1]
            flat_grid = self._inst_grid.reshape(-1)
            self._instances = {}
            for k, (iid, label, seen) in enumerate(meta["instances"]):
                cell_flat = np.flatnonzero(flat_grid == iid)
                self._instances[int(iid)] = ObjectInstance(
                    id=int(iid),
                    label=str(label),
                    cells=np.stack([cell_flat // cols, cell_flat % cols], axis=1),
                    centroid_world=np.asarray(arrays["inst_centroids"][k], dtype=np.float64),
                    confidence=float(arrays["inst_confidence"][k]),
                    frames_seen=int(seen),
                )
            cells = np.asarray(arrays["log_cells"], dtype=np.int64)
            self._log = []
            pos = 0
            for frame, c, size in meta["log"]:
                self._log.append((int(frame), int(c), cells[pos : pos + int(size)]))
                pos += int(size)
        except KeyError as exc:
            raise InvalidInputError(f"object map state is missing {exc.args[0]!r}") from None
        self._bev = None
