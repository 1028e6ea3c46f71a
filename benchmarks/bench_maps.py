"""Benchmark of zonda.maps: FloorMap.integrate per frame and the memory of a 1000-frame walk.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_maps.py`` (``--quick`` for a short run).

Prints (medians of repeats; other processes share the machine, so numbers are noisy):
- import time of ``zonda.maps``;
- one 640x480 frame with 5 detections into ``FloorMap.integrate`` at stride 1 and 2, with
  points per second, against a baseline measured in the same run: plain back-projection of the
  same frame with ``zonda.geometry.backproject_depth`` + ``transform_points`` (no mapping);
- the parts of a frame (traversable / semantic / object update);
- peak traced memory (tracemalloc) and the maps' own state size after a synthetic 1000-frame
  lawnmower walk over a 64 m x 64 m hall (floor, ceiling, walls, pillars, tables) at 0.1 m.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
import tracemalloc

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

from zonda.config import ZondaConfig
from zonda.geometry import (
    backproject_depth,
    cam2base_forward,
    compose,
    pose_from_xyz_yaw,
    transform_points,
)
from zonda.maps import FloorMap
from zonda.types import CameraIntrinsics, Detections, Observation

W, H = 640, 480
K = CameraIntrinsics.from_hfov(W, H, math.radians(79.0))
HALL = 32.0
# axis-aligned boxes (x0, y0, z0, x1, y1, z1): pillars and tables on a lattice
_PILLARS = [
    (x - 0.2, y - 0.2, 0.0, x + 0.2, y + 0.2, 2.5)
    for x in range(-28, 29, 8)
    for y in range(-28, 29, 8)
]
_TABLES = [
    (x + 2.0, y + 2.0, 0.7, x + 3.2, y + 2.8, 0.75)
    for x in range(-28, 29, 8)
    for y in range(-28, 29, 8)
]
BOXES = np.array(_PILLARS + _TABLES, dtype=np.float64)


_U, _V = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
_D_CAM = np.stack([(_U - K.cx) / K.fx, (_V - K.cy) / K.fy, np.ones_like(_U)], axis=-1)


def render(cam2world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) float32 and an instance image (box index, -1 none) of the hall."""
    d = _D_CAM @ cam2world[:3, :3].T.astype(np.float32)
    o = cam2world[:3, 3].astype(np.float32)
    t = np.full((H, W), np.inf, dtype=np.float32)
    inst = np.full((H, W), -1)
    fwd = cam2world[:2, 2] / max(np.hypot(*cam2world[:2, 2]), 1e-9)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, planes in ((2, (0.0, 2.5)), (0, (-HALL, HALL)), (1, (-HALL, HALL))):
            for p in planes:
                tp = (np.float32(p) - o[axis]) / d[..., axis]
                tp[~(tp > 1e-6)] = np.inf
                np.minimum(t, tp, out=t)
        rel = 0.5 * (BOXES[:, :2] + BOXES[:, 3:5]) - o[:2]
        near = np.flatnonzero((np.hypot(*rel.T) < 6.5) & (rel @ fwd > -1.0))
        for b in near.tolist():
            box = BOXES[b].astype(np.float32)
            t1 = (box[:3] - o) / d
            t2 = (box[3:] - o) / d
            tn = np.nanmax(np.minimum(t1, t2), axis=-1)
            tf = np.nanmin(np.maximum(t1, t2), axis=-1)
            hit = (tf >= tn) & (tn > 1e-6) & (tn < t)
            t[hit] = tn[hit]
            inst[hit] = b
    depth = t  # the optical z of a unit-z ray direction is 1: t is the depth
    depth[~np.isfinite(depth)] = 0.0
    return depth, inst


def frame_pose(x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    base = pose_from_xyz_yaw(x, y, 0.0, yaw)
    return compose(base, cam2base_forward(0.88, pitch_rad=0.35)), base


def detections_for(inst: np.ndarray, n: int, rng: np.random.Generator) -> Detections:
    # np.unique is very slow on large int arrays with numpy 2.4 here; bincount is not
    ids = np.flatnonzero(np.bincount(inst.ravel() + 1, minlength=len(BOXES) + 1)[1:]).tolist()[:n]
    masks, boxes, labels = [], [], []
    for i in ids:
        m = inst == i
        rr, cc = np.nonzero(m)
        masks.append(m)
        boxes.append([cc.min(), rr.min(), cc.max(), rr.max()])
        labels.append("pillar" if i < len(_PILLARS) else "table")
    while len(masks) < n:  # pad with random blobs so every frame has n detections
        m = np.zeros((H, W), bool)
        r, c = rng.integers(40, H - 40), rng.integers(40, W - 40)
        m[r - 30 : r + 30, c - 30 : c + 30] = True
        masks.append(m)
        boxes.append([c - 30, r - 30, c + 29, r + 29])
        labels.append("chair")
    return Detections(labels, rng.uniform(0.5, 0.95, n), np.array(boxes, float), np.array(masks))


_MIN_CPU: dict[str, float] = {}


def median_ms(fn, repeats: int, name: str = "") -> tuple[float, float]:
    """Median wall-clock and median CPU (process) time in ms (the CPU minimum kept by name)."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    if name:
        _MIN_CPU[name] = 1e3 * float(np.min(cpu))
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def bench_frame(repeats: int) -> None:
    rng = np.random.default_rng(0)
    cam2world, base = frame_pose(-20.5, -21.0, 0.6)
    depth, inst = render(cam2world)
    obs = Observation(depth, K, cam2world, base, 0.0)
    dets = detections_for(inst, 5, rng)
    n_valid = int(((depth >= 0.5) & (depth <= 5.0)).sum())

    def baseline() -> None:
        pts, _ = backproject_depth(depth, K, min_depth_m=0.5, max_depth_m=5.0)
        transform_points(pts, cam2world)

    base_ms, base_cpu = median_ms(baseline, repeats, "baseline")
    print(f"valid depth pixels in the frame: {n_valid}")
    print(
        f"baseline backproject_depth + transform_points: {base_ms:.2f} ms wall, "
        f"{base_cpu:.2f} ms CPU"
    )
    for stride in (1, 2):
        cfg = ZondaConfig().with_updates({"maps": {"depth_stride": stride}})
        fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
        fmap.integrate(obs, dets, 0.5)  # warm up (ray tables, scratch buffers)
        ms, cpu = median_ms(lambda fm=fmap: fm.integrate(obs, dets, 0.5), repeats, "frame")
        used = fmap.integrate(obs, dets, 0.5).points_used
        print(
            f"FloorMap.integrate stride {stride}, 5 detections: median {ms:.2f} ms wall, "
            f"{cpu:.2f} ms CPU ({used / (cpu / 1e3) / 1e6:.1f} M points/s of CPU, "
            f"{cpu / base_cpu:.2f}x the baseline's CPU time; fastest repeat "
            f"{_MIN_CPU['frame']:.2f} ms CPU = {_MIN_CPU['frame'] / _MIN_CPU['baseline']:.2f}x "
            "the baseline's fastest)"
        )
    fmap = FloorMap.create((0.0, 0.0), 0.0)
    fmap.integrate(obs, dets, 0.5)
    no_det, no_det_cpu = median_ms(lambda: fmap.integrate(obs, Detections.empty(), None), repeats)
    print(f"  same frame, no detections, no similarity: {no_det:.2f} ms wall, {no_det_cpu:.2f} CPU")
    _, one_cpu = median_ms(lambda: fmap.integrate(obs, dets, 0.5), repeats)
    _, two_cpu = median_ms(lambda: fmap.integrate(obs, dets, 0.5, stair_similarity=0.3), repeats)
    print(
        f"  same frame, 5 detections, target similarity only: {one_cpu:.2f} ms CPU; with the "
        f"stair similarity too (the agent's call): {two_cpu:.2f} ms CPU "
        f"(+{two_cpu - one_cpu:.2f} ms)"
    )
    t0 = time.perf_counter()
    fmap.objects.instances()  # first call also imports scipy.ndimage
    first = 1e3 * (time.perf_counter() - t0)

    def refresh() -> None:
        fmap.integrate(obs, dets, 0.5)
        fmap.objects.bev_labels()
        fmap.objects.instances()

    both, both_cpu = median_ms(refresh, max(5, repeats // 10))
    print(
        f"  first instances() (with the scipy.ndimage import): {first:.1f} ms; integrate + "
        f"bev_labels() + instances(): {both:.1f} ms wall, {both_cpu:.1f} ms CPU"
    )


def walk_poses(n: int) -> list[tuple[float, float, float]]:
    """A lawnmower walk over the hall, rows 2 m apart, turning at the ends."""
    rows = np.arange(-30.0, 30.1, 2.0)
    total = 60.0 * rows.size
    step = total / n
    poses = []
    for i in range(n):
        s = i * step
        r = int(s // 60.0)
        along = s - 60.0 * r
        forward = r % 2 == 0
        x = -30.0 + along if forward else 30.0 - along
        yaw = 0.0 if forward else math.pi
        yaw += 0.6 * math.sin(0.37 * i)  # look around
        poses.append((x, float(rows[r]), yaw))
    return poses


def bench_walk(n_frames: int) -> None:
    rng = np.random.default_rng(1)
    tracemalloc.start()
    fmap = FloorMap.create((0.0, 0.0), 0.0)
    render_s = integrate_s = 0.0
    for i, (x, y, yaw) in enumerate(walk_poses(n_frames)):
        if i and i % 200 == 0:
            print(f"  ... {i} frames", flush=True)
        t0 = time.perf_counter()
        cam2world, base = frame_pose(x, y, yaw)
        depth, inst = render(cam2world)
        dets = detections_for(inst, 5, rng)
        obs = Observation(depth, K, cam2world, base, float(i))
        t1 = time.perf_counter()
        fmap.integrate(obs, dets, float(rng.uniform(0.0, 1.0)))
        integrate_s += time.perf_counter() - t1
        render_s += t1 - t0
        del depth, inst, dets, obs
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n_inst = len(fmap.objects.instances())
    print(
        f"walk of {n_frames} frames over a 64 m x 64 m floor at 0.1 m: "
        f"mean integrate {1e3 * integrate_s / n_frames:.2f} ms/frame "
        f"(rendering {1e3 * render_s / n_frames:.0f} ms/frame, not counted)"
    )
    print(
        f"  maps' state {fmap.nbytes / 2**20:.1f} MiB (traversable "
        f"{fmap.traversable.nbytes / 2**20:.1f}, semantic {fmap.semantic.nbytes / 2**20:.1f}, "
        f"stair heat map {fmap.stair_semantic.nbytes / 2**20:.1f}, "
        f"objects {fmap.objects.nbytes / 2**20:.1f}; {fmap.objects.n_observed_voxels} observed "
        f"voxels, {n_inst} instances)"
    )
    print(
        f"  tracemalloc: current {current / 2**20:.1f} MiB, peak {peak / 2**20:.1f} MiB "
        "(includes one rendered frame and its detections)"
    )
    print(
        f"  traversable cells {int(fmap.traversable.traversable.sum())}, "
        f"observed {int(fmap.traversable.observed.sum())} of {int(np.prod(fmap.grid.shape))}"
    )


def bench_import() -> None:
    code = "import time; t=time.perf_counter(); import zonda.maps; print(time.perf_counter()-t)"
    times = [float(subprocess.check_output([sys.executable, "-c", code])) for _ in range(3)]
    print(
        f"import zonda.maps: {1e3 * float(np.median(times)):.0f} ms (median of 3 fresh processes)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="30 repeats, 100-frame walk")
    args = parser.parse_args()
    print(f"load average before the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    bench_import()
    bench_frame(30 if args.quick else 100)
    bench_walk(100 if args.quick else 1000)


if __name__ == "__main__":
    main()
