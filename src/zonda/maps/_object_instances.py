"""Object instances of the bird's-eye object map: components, centroids and stable ids.

Instances are 8-connected components of same-label BEV cells with confidence at or above a
threshold. Ids persist across refreshes: a component takes the id of the previous instance of
its label it overlaps most (ties to the lower component, then the lower id), and a component
left without one takes the nearest unmatched previous instance of its label whose centroid is
within the match radius (greedy, nearest pair first); the rest get new ids.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zonda._typing import FloatArray, IntArray
from zonda.maps._common import unique_counts, unique_sorted

__all__ = [
    "ObjectInstance",
    "build_instances",
    "component_centroids",
    "frames_seen_hits",
    "label_components",
    "match_components",
]


@dataclass(frozen=True, eq=False)
class ObjectInstance:
    """One object instance of the bird's-eye object map.

    Attributes
    ----------
    id : int
        Stable across frames.
    label : str
    cells : numpy.ndarray of shape (M, 2), int64
        Its cells ``(row, col)``, row-major order.
    centroid_world : numpy.ndarray of shape (3,), float64
        Confidence-weighted mean of its voxel centres (world frame).
    confidence : float
        Largest BEV confidence over its cells.
    frames_seen : int
        Frames whose detections of this label hit its cells.
    """

    id: int
    label: str
    cells: IntArray
    centroid_world: FloatArray
    confidence: float
    frames_seen: int


def label_components(
    labels: IntArray, confidence: FloatArray, min_confidence: float
) -> tuple[IntArray, list[int]]:
    """8-connected components of same-label cells with ``confidence >= min_confidence``.

    Parameters
    ----------
    labels : numpy.ndarray of shape (R, C), int
        BEV label per cell, -1 where none.
    confidence : numpy.ndarray of shape (R, C), float64
        BEV confidence per cell.
    min_confidence : float
        Cells below it belong to no component.

    Returns
    -------
    components : numpy.ndarray of shape (R, C), int64
        Component index per cell, -1 outside every component; components are numbered label by
        label (increasing), each label's in ``scipy.ndimage.label`` order.
    component_labels : list of int, length K
        The label of each component.

    Examples
    --------
    >>> labels = np.array([[0, 0, -1, 1], [-1, -1, -1, 1]])
    >>> comp, comp_labels = label_components(labels, np.ones((2, 4)), 0.1)
    >>> comp.tolist(), comp_labels
    ([[0, 0, -1, 1], [-1, -1, -1, 1]], [0, 1])
    """
    from scipy import ndimage

    rows, cols = labels.shape
    mask = (labels >= 0) & (confidence >= min_confidence)
    comp = np.full((rows, cols), -1, dtype=np.int64)
    comp_label: list[int] = []
    if mask.any():
        rr = np.flatnonzero(mask.any(axis=1))
        cc = np.flatnonzero(mask.any(axis=0))
        r0, r1, c0, c1 = rr[0], rr[-1] + 1, cc[0], cc[-1] + 1
        sub_labels = labels[r0:r1, c0:c1]
        sub_mask = mask[r0:r1, c0:c1]
        sub = comp[r0:r1, c0:c1]
        for c in unique_sorted(sub_labels[sub_mask]).tolist():
            lab, n = ndimage.label(sub_mask & (sub_labels == c), structure=np.ones((3, 3)))
            hit = lab > 0
            sub[hit] = lab[hit] - 1 + len(comp_label)
            comp_label.extend([c] * n)
    return comp, comp_label


def component_centroids(
    component: IntArray, weights: FloatArray, centres: FloatArray, n_components: int
) -> FloatArray:
    """Weighted mean centre per component, shape (K, 3) (zeros for a component of no voxel).

    ``component`` (V,) gives each voxel's component, ``weights`` (V,) its weight and
    ``centres`` (V, 3) its centre.
    """
    wsum = np.bincount(component, weights=weights, minlength=n_components)
    sums = np.stack(
        [
            np.bincount(component, weights=weights * centres[:, k], minlength=n_components)
            for k in range(3)
        ],
        axis=1,
    )
    out: FloatArray = sums / np.maximum(wsum, 1e-300)[:, None]
    return out


def match_components(
    comp_flat: IntArray,
    comp_cls: IntArray,
    centroids: FloatArray,
    previous_grid_flat: NDArray[np.integer[Any]],
    previous: Mapping[int, ObjectInstance],
    previous_cls: Mapping[int, int],
    next_id: int,
    match_radius_m: float,
) -> tuple[IntArray, int]:
    """The id of every component: overlap first, then the nearest centroid, then a new id.

    Parameters
    ----------
    comp_flat : numpy.ndarray of shape (R * C,), int64
        Component per cell (row-major), -1 outside.
    comp_cls : numpy.ndarray of shape (K,), int64
        Label of each component.
    centroids : numpy.ndarray of shape (K, 3), float64
        Centroid of each component.
    previous_grid_flat : numpy.ndarray of shape (R * C,), int
        Previous instance id per cell, -1 outside.
    previous : mapping of int to ObjectInstance
        The previous instances by id.
    previous_cls : mapping of int to int
        The label index of each previous instance.
    next_id : int
        The first unused id.
    match_radius_m : float
        Largest centroid distance of a match by distance (m).

    Returns
    -------
    ids : numpy.ndarray of shape (K,), int64
    next_id : int
        The first unused id after the new ones.
    """
    n_comp = comp_cls.shape[0]
    in_comp = comp_flat >= 0
    both = in_comp & (previous_grid_flat >= 0)
    assigned = np.full(n_comp, -1, dtype=np.int64)
    used: set[int] = set()
    cls_of = comp_cls.tolist()
    if both.any():
        pairs = comp_flat[both] * (next_id + 1) + previous_grid_flat[both]
        upairs, counts = unique_counts(pairs)
        pc, pp = upairs // (next_id + 1), upairs % (next_id + 1)
        for k in np.lexsort((pp, pc, -counts)).tolist():
            a, b = int(pc[k]), int(pp[k])
            if assigned[a] >= 0 or b in used or previous_cls.get(b) != cls_of[a]:
                continue
            assigned[a] = b
            used.add(b)
    # then nearest unmatched centroid of the same label (greedy on the distance matrix)
    free_prev = [k for k in sorted(previous) if k not in used]
    free_comp = np.flatnonzero(assigned < 0)
    if free_prev and free_comp.size:
        prev_cent = np.array([previous[k].centroid_world for k in free_prev])
        prev_cls = np.array([previous_cls[k] for k in free_prev])
        dist = np.linalg.norm(centroids[free_comp][:, None, :] - prev_cent[None, :, :], axis=2)
        ok_pair = (comp_cls[free_comp][:, None] == prev_cls[None, :]) & (dist <= match_radius_m)
        ia, ib = np.nonzero(ok_pair)
        taken_a: set[int] = set()
        for k in np.lexsort((ib, ia, dist[ia, ib])).tolist():
            a, b = int(free_comp[ia[k]]), free_prev[int(ib[k])]
            if a in taken_a or b in used:
                continue
            assigned[a] = b
            taken_a.add(a)
            used.add(b)
    for a in range(n_comp):
        if assigned[a] < 0:
            assigned[a] = next_id
            next_id += 1
    return assigned, next_id


def frames_seen_hits(
    log: Sequence[tuple[int, int, IntArray]], comp_flat: IntArray, comp_cls: IntArray
) -> IntArray:
    """Per component, the logged frames whose detections of its label hit its cells, (K,).

    ``log`` holds ``(frame, label index, flat cells)`` per integrated detection.
    """
    n_comp = comp_cls.shape[0]
    if not log or not n_comp:
        return np.zeros(n_comp, dtype=np.int64)
    frames = np.concatenate([np.full(e[2].size, e[0]) for e in log])
    lcls = np.concatenate([np.full(e[2].size, e[1]) for e in log])
    cells = np.concatenate([e[2] for e in log])
    lc = comp_flat[cells]
    good = lc >= 0
    good[good] = comp_cls[lc[good]] == lcls[good]
    fc = unique_sorted(frames[good] * n_comp + lc[good])
    hits: IntArray = np.bincount(fc % n_comp, minlength=n_comp)
    return hits


def build_instances(
    comp_flat: IntArray,
    ids: IntArray,
    labels: Sequence[str],
    centroids: FloatArray,
    confidences: FloatArray,
    frames_seen: IntArray,
    shape: tuple[int, int],
) -> tuple[dict[int, ObjectInstance], NDArray[np.int32]]:
    """The instances of the components and the (R, C) int32 instance-id grid (-1 outside).

    ``ids``, ``labels``, ``centroids``, ``confidences`` and ``frames_seen`` are per component.
    """
    rows, cols = shape
    n_comp = ids.shape[0]
    instances: dict[int, ObjectInstance] = {}
    inst_grid = np.full(rows * cols, -1, dtype=np.int32)
    members = np.flatnonzero(comp_flat >= 0)
    order = members[np.argsort(comp_flat[members], kind="stable")]
    sorted_comp = comp_flat[order]
    bounds = np.searchsorted(sorted_comp, np.arange(n_comp + 1))
    for a in range(n_comp):
        new_id = int(ids[a])
        cell_flat = np.sort(order[bounds[a] : bounds[a + 1]])
        inst_grid[cell_flat] = new_id
        instances[new_id] = ObjectInstance(
            id=new_id,
            label=labels[a],
            cells=np.stack([cell_flat // cols, cell_flat % cols], axis=1),
            centroid_world=centroids[a],
            confidence=float(confidences[a]),
            frames_seen=int(frames_seen[a]),
        )
    return instances, inst_grid.reshape(rows, cols)
