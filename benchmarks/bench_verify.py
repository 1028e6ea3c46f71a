"""Benchmark of zonda.verify: buffer insertion, memory under many instances, quality, views,
approach cells, the verifier's call overhead and import time.

Run: ``python benchmarks/bench_verify.py`` (add ``--quick`` for a smaller run). Every number is
the median of several repeats and is compared with a baseline measured in the same run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import ndimage

from zonda.config import VerifyConfig
from zonda.testing import FakeVerifier
from zonda.types import CameraIntrinsics, Detections, Observation, Verdict, View
from zonda.verify import (
    MultiViewVerifier,
    VerificationMemory,
    approach_cell,
    make_views,
    usefulness_key,
    view_quality,
)


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


class NaiveMemory:
    """Baseline: lists per (instance, band), sorted on every insert; the global cap scans all."""

    def __init__(self, k: int, cap: int, split: float) -> None:
        self.k, self.cap, self.split = k, cap, split
        self.bands: dict[tuple[int, bool], list[View]] = {}

    def add(self, instance_id: int, view: View) -> None:
        band = self.bands.setdefault((instance_id, view.distance_m >= self.split), [])
        band.append(view)
        band.sort(key=usefulness_key, reverse=True)
        del band[self.k :]
        while sum(len(b) for b in self.bands.values()) > self.cap:
            worst = min((b for b in self.bands.values() if b), key=lambda b: usefulness_key(b[-1]))
            worst.pop()


def make_random_views(n: int, rng: np.random.Generator, image: np.ndarray | None) -> list[View]:
    q, d, s = rng.random(n), rng.uniform(0.3, 4.5, n), rng.uniform(0.2, 1.0, n)
    return [
        View(image, [0, 0, 8, 8], 0.05, float(s[i]), float(d[i]), np.eye(4), float(i), float(q[i]))
        for i in range(n)
    ]


def bench_insertion(n_views: int, n_instances: int, repeats: int) -> None:
    rng = np.random.default_rng(0)
    views = make_random_views(n_views, rng, None)
    ids = rng.integers(0, n_instances, n_views).tolist()
    cfg = VerifyConfig()  # views_per_band 3, max_total_views 256

    def zonda_run() -> None:
        memory = VerificationMemory(cfg)
        for i, v in zip(ids, views, strict=True):
            memory.add(i, v)

    def naive_run() -> None:
        memory = NaiveMemory(cfg.views_per_band, cfg.max_total_views, cfg.near_far_split_m)
        for i, v in zip(ids, views, strict=True):
            memory.add(i, v)

    t_z = median_time(zonda_run, repeats)
    t_n = median_time(naive_run, max(1, repeats // 2))
    print(
        f"insertion ({n_views} views, {n_instances} instances, cap {cfg.max_total_views}): "
        f"VerificationMemory {n_views / t_z / 1e3:.0f} k views/s ({t_z / n_views * 1e6:.1f} us), "
        f"naive sort-and-scan baseline {n_views / t_n / 1e3:.1f} k views/s; "
        f"speed-up {t_n / t_z:.1f}x"
    )


def bench_memory(n_frames: int, n_instances: int) -> None:
    """Each frame has its own image; count the image bytes the memory keeps alive."""
    rng = np.random.default_rng(1)
    cfg = VerifyConfig()
    memory = VerificationMemory(cfg)
    frame_bytes = 480 * 640 * 3
    for f in range(n_frames):
        image = np.zeros((480, 640, 3), dtype=np.uint8)
        for inst in rng.choice(n_instances, size=3, replace=False):
            v = View(
                image,
                [0, 0, 8, 8],
                0.05,
                float(rng.uniform(0.2, 1.0)),
                float(rng.uniform(0.3, 4.5)),
                np.eye(4),
                float(f),
                float(rng.random()),
            )
            memory.add(int(inst), v)
    held: dict[int, int] = {}
    n_first = 0
    for inst in memory.instance_ids:
        buf = memory.buffer(inst)
        for v in (*buf.views(), buf.first):
            if v is not None and v.image is not None:
                held[id(v.image)] = v.image.nbytes
        n_first += buf.first is not None
    kept_mb = sum(held.values()) / 1e6
    all_mb = n_frames * frame_bytes / 1e6
    print(
        f"memory ({n_frames} frames of 640x480 RGB, 3 detections each, {n_instances} instances): "
        f"{len(memory)} band views (cap {cfg.max_total_views}) + {n_first} first views keep "
        f"{len(held)} images = {kept_mb:.0f} MB alive; keeping every view: {all_mb:.0f} MB "
        f"({all_mb / kept_mb:.1f}x more)"
    )


def bench_quality(n: int, repeats: int) -> None:
    rng = np.random.default_rng(2)
    s, a, e = rng.random(n), rng.random(n) * 0.2, rng.random(n) < 0.3
    t_vec = median_time(lambda: view_quality(s, a, e), repeats)
    sl, al, el = s.tolist(), a.tolist(), e.tolist()

    def loop() -> None:
        for si, ai, ei in zip(sl, al, el, strict=True):
            f_area = min(max(math.log(ai / 0.001) / math.log(100.0), 0.0), 1.0) if ai > 0 else 0.0
            _ = si * f_area * (0.5 if ei else 1.0)

    t_loop = median_time(loop, max(1, repeats // 2))
    print(
        f"view_quality ({n} views): vectorised {t_vec * 1e3:.2f} ms, plain Python loop "
        f"{t_loop * 1e3:.1f} ms; speed-up {t_loop / t_vec:.0f}x"
    )


def bench_make_views(n_det: int, repeats: int) -> None:
    rng = np.random.default_rng(3)
    k = CameraIntrinsics.from_hfov(640, 480, math.radians(79.0))
    depth = rng.uniform(0.3, 6.0, (480, 640)).astype(np.float32)
    rgb = np.zeros((480, 640, 3), dtype=np.uint8)
    obs = Observation(depth, k, np.eye(4), np.eye(4), 0.0, rgb=rgb)
    masks = np.zeros((n_det, 480, 640), dtype=bool)
    boxes = []
    for i in range(n_det):
        r, c = 40 + 60 * i, 50 + 80 * i
        masks[i, r : r + 100, c : c + 120] = True
        boxes.append([c, r, c + 120, r + 100])
    det = Detections(["tv"] * n_det, rng.random(n_det), boxes, masks=masks)
    t = median_time(lambda: make_views(obs, det), repeats)

    # Baseline: the straightforward full-frame way to get the same medians and areas
    # (a validity mask of the whole frame, AND-ed with each mask), without building views.
    def full_frame() -> None:
        valid = np.isfinite(depth) & (depth >= 0.5) & (depth <= 5.0)
        for m in masks:
            _ = m.sum()
            np.median(depth[m & valid])

    t_base = median_time(full_frame, repeats)
    print(
        f"make_views (640x480 frame, {n_det} masked detections): {t * 1e3:.2f} ms per frame "
        f"including the Views; full-frame masked medians alone {t_base * 1e3:.2f} ms "
        f"(ratio {t_base / t:.2f}x)"
    )


def bench_approach(side: int, repeats: int) -> None:
    rng = np.random.default_rng(4)
    reach = ndimage.binary_opening(rng.random((side, side)) < 0.8)
    fp = np.argwhere(np.zeros((side, side), bool) | _disk(side, side // 2, side // 2, 4))
    robot = np.array([5, 5])
    reach[robot[0], robot[1]] = True
    t = median_time(lambda: approach_cell(fp, reach, robot, resolution_m=0.1), repeats)

    def full_grid() -> None:  # baseline: the same search with the EDT over the whole grid
        mask = np.zeros((side, side), bool)
        mask[fp[:, 0], fp[:, 1]] = True
        d = ndimage.distance_transform_edt(~mask, sampling=0.1)
        cand = reach & ~mask & (d <= 1.0)
        rows, cols = np.nonzero(cand)
        cost = np.hypot(rows - robot[0], cols - robot[1])
        int(np.argmin(cost))

    t_full = median_time(full_grid, repeats)
    print(
        f"approach_cell ({side}x{side} grid, {len(fp)}-cell footprint): {t * 1e3:.2f} ms; "
        f"full-grid distance transform {t_full * 1e3:.1f} ms; speed-up {t_full / t:.0f}x"
    )


def _disk(side: int, r0: int, c0: int, radius: int) -> np.ndarray:
    rows, cols = np.mgrid[0:side, 0:side]
    out: np.ndarray = (rows - r0) ** 2 + (cols - c0) ** 2 <= radius**2
    return out


def bench_verify_call(repeats: int, n_calls: int) -> None:
    verdict = Verdict(True, 0.9, "a tv")
    view = View(None, [0, 0, 8, 8], 0.05, 0.9, 1.0, np.eye(4), 0.0, 0.5)

    def through_verifier() -> None:
        mv = MultiViewVerifier(FakeVerifier([verdict]))
        for i in range(n_calls):
            mv.add_view(i, view)
            mv.verify("tv", i)

    fake = FakeVerifier([verdict])

    def direct() -> None:
        for _ in range(n_calls):
            fake.verify("tv", (view,))

    t = median_time(through_verifier, repeats) / n_calls
    t_direct = median_time(direct, repeats) / n_calls
    print(
        f"MultiViewVerifier.verify (time-budgeted thread per call): {t * 1e6:.0f} us per call; "
        f"direct fake call {t_direct * 1e6:.1f} us (a real VLM call takes 0.5-5 s)"
    )


def bench_import(repeats: int) -> None:
    def run(stmt: str) -> float:
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", stmt], check=True)
            times.append(time.perf_counter() - start)
        return statistics.median(times)

    t_core = run("import zonda")
    t_verify = run("import zonda.verify")
    print(
        f"import: 'import zonda' {t_core * 1e3:.0f} ms, 'import zonda.verify' "
        f"{t_verify * 1e3:.0f} ms (+{(t_verify - t_core) * 1e3:.0f} ms)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    args = parser.parse_args()
    r = 3 if args.quick else 7
    bench_insertion(5_000 if args.quick else 20_000, 200, r)
    bench_memory(500 if args.quick else 3_000, 400)
    bench_quality(100_000, r)
    bench_make_views(5, r)
    bench_approach(640, r)
    bench_verify_call(r, 50 if args.quick else 200)
    bench_import(3 if args.quick else 5)


if __name__ == "__main__":
    main()
