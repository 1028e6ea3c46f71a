"""Preallocated buffers of the MPPI hot path, laid out step-major: ``(T, K)``.

Fresh large arrays on every call cost page faults that dominate the arithmetic, so the
controller keeps one workspace per batch shape and every hot-path operation writes into it.
Arrays are step-major (row ``t`` holds the ``K`` samples at step ``t``): a step of the rollout
is then one contiguous vector operation over the samples, and a sum over the steps adds whole
rows (SIMD across samples) instead of walking each sample's short row.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from zonda._typing import Float32Array

__all__ = ["F32", "Workspace"]

F32 = np.float32


class Workspace:
    """Float32 and index buffers of one batch shape: ``K`` samples of ``T`` steps.

    Parameters
    ----------
    k : int
        ``K``, the number of samples (columns).
    t : int
        ``T``, the number of steps (rows).

    Examples
    --------
    >>> ws = Workspace(4, 3)
    >>> ws.shape, ws.x.shape, ws.corners.shape
    ((3, 4), (4, 4), (3, 4, 4))
    """

    def __init__(self, k: int, t: int) -> None:
        self.shape = (t, k)
        self.noise = np.empty((2, t, k), dtype=F32)
        self.x = np.empty((t + 1, k), dtype=F32)
        self.y = np.empty((t + 1, k), dtype=F32)
        self.yaw = np.empty((t + 1, k), dtype=F32)
        self.f = [np.empty((t, k), dtype=F32) for _ in range(8)]
        self.index: NDArray[np.intp] = np.empty((t, k), dtype=np.intp)
        self.corners = np.empty((t, k, 4), dtype=F32)
        self._pa = np.empty(0, dtype=F32)
        self._pb = np.empty(0, dtype=F32)
        self._pq = np.empty(0, dtype=F32)

    def pair_buffers(self, j: int) -> tuple[Float32Array, Float32Array]:
        """Two contiguous (J, K) float32 buffers (one row per person-step pair)."""
        k = self.shape[1]
        if k * j > self._pa.size:
            self._pa = np.empty(k * j, dtype=F32)
            self._pb = np.empty(k * j, dtype=F32)
        return self._pa[: k * j].reshape(j, k), self._pb[: k * j].reshape(j, k)

    def grid_buffer(self, n: int, m: int) -> Float32Array:
        """A contiguous (n, n, m) float32 buffer (for the path field)."""
        if n * n * m > self._pq.size:
            self._pq = np.empty(n * n * m, dtype=F32)
        return self._pq[: n * n * m].reshape(n, n, m)
