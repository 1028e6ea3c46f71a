"""Speed of the batched Kalman filter and the tracker against a loop of filterpy filters.

For N = 1, 10, 100 tracks, one filter step (predict + update of every track):
  batched : zonda.tracking.kf_predict + kf_update over (N, 4) states (inputs validated)
  filterpy: N filterpy.kalman.KalmanFilter objects, predict() + update() each; "fixed dt" sets F
            and Q once (the loop's most favourable case), "varying dt" builds F and Q once per
            step and passes them to every filter (time stamps jitter in a real stack)
and one full tracker frame (predict, gated Hungarian association, update, Track objects):
  tracker : PedestrianTracker.update with N walking people
  loop    : the same frame with N filterpy filters and zonda.tracking.associate
Also the import time of zonda.tracking (fresh interpreter) against numpy + scipy.optimize.

Run: ``python benchmarks/bench_tracking.py``. Each pair is timed alternately in 9 repeats, so
both sides see the same load on a shared machine; times are medians and the speed-up is the
median of the per-repeat ratios.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from zonda.config import TrackingConfig
from zonda.tracking import PedestrianTracker, associate, kf_init, kf_predict, kf_update

DT = 0.1
CFG = TrackingConfig()


def _calls_for(fn: Callable[[], object], min_time_s: float) -> int:
    fn()
    calls = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        if time.perf_counter() - t0 >= min_time_s:
            return calls
        calls *= 2


def _per_call(fn: Callable[[], object], calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def compare(
    ours: Callable[[], object],
    baseline: Callable[[], object],
    *,
    repeats: int = 9,
    min_time_s: float = 0.03,
) -> tuple[float, float, float]:
    """Median time per call of ``ours`` and ``baseline`` (s) and the median of their ratios.

    The two are timed alternately within each repeat, so both see the same load on a shared
    machine; the speed-up is the median over repeats of ``baseline / ours``.
    """
    c_ours, c_base = _calls_for(ours, min_time_s), _calls_for(baseline, min_time_s)
    t_ours, t_base = [], []
    for _ in range(repeats):
        t_ours.append(_per_call(ours, c_ours))
        t_base.append(_per_call(baseline, c_base))
    ratios = [b / o for o, b in zip(t_ours, t_base, strict=True)]
    return statistics.median(t_ours), statistics.median(t_base), statistics.median(ratios)


def make_filterpy(z0: np.ndarray) -> list[KalmanFilter]:
    x, p = kf_init(z0, measurement_std_m=CFG.measurement_std_m)
    out = []
    for i in range(len(z0)):
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = x[i].copy()
        kf.P = p[i].copy()
        kf.F = np.array([[1, 0, DT, 0], [0, 1, 0, DT], [0, 0, 1, 0], [0, 0, 0, 1]], float)
        kf.Q = Q_discrete_white_noise(
            dim=2, dt=DT, var=CFG.accel_std_mps2**2, block_size=2, order_by_dim=False
        )
        kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
        kf.R = np.eye(2) * CFG.measurement_std_m**2
        out.append(kf)
    return out


def bench_filter(n: int, rng: np.random.Generator) -> dict[str, tuple[float, float, float]]:
    z0 = rng.uniform(-10, 10, (n, 2))
    z = z0 + rng.normal(0, 0.1, (n, 2))
    x, p = kf_init(z0)
    steps = rng.uniform(0.05, 0.15, 64).tolist()  # time stamps of a real camera jitter
    tick = [0]

    def batched() -> None:
        xp, pp = kf_predict(x, p, DT, accel_std_mps2=CFG.accel_std_mps2)
        kf_update(xp, pp, z, measurement_std_m=CFG.measurement_std_m)

    def batched_varying() -> None:
        dt = steps[tick[0] % 64]
        tick[0] += 1
        xp, pp = kf_predict(x, p, dt, accel_std_mps2=CFG.accel_std_mps2)
        kf_update(xp, pp, z, measurement_std_m=CFG.measurement_std_m)

    filters = make_filterpy(z0)

    def loop() -> None:
        for i, kf in enumerate(filters):
            kf.predict()
            kf.update(z[i])

    def loop_varying() -> None:
        # F and Q built once per step and shared by every filter (the cheapest honest way).
        dt = steps[tick[0] % 64]
        tick[0] += 1
        f = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
        q = Q_discrete_white_noise(
            dim=2, dt=dt, var=CFG.accel_std_mps2**2, block_size=2, order_by_dim=False
        )
        for i, kf in enumerate(filters):
            kf.predict(F=f, Q=q)
            kf.update(z[i])

    f_mat = np.array([[1, 0, DT, 0], [0, 1, 0, DT], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    q_mat = Q_discrete_white_noise(
        dim=2, dt=DT, var=CFG.accel_std_mps2**2, block_size=2, order_by_dim=False
    )
    r_mat = np.eye(2) * CFG.measurement_std_m**2

    def plain() -> None:
        # The textbook batched step by hand, F, Q and R prepared once, no validation.
        xp = x @ f_mat.T
        pp = f_mat @ p @ f_mat.T + q_mat
        k = pp[:, :, :2] @ np.linalg.inv(pp[:, :2, :2] + r_mat)
        xp + (k @ (z - xp[:, :2])[:, :, None])[:, :, 0]
        pp - k @ pp[:, :2, :]

    return {
        "fixed": compare(batched, loop),
        "varying": compare(batched_varying, loop_varying),
        "plain": compare(batched, plain),
    }


def walkers(n: int, rng: np.random.Generator) -> Callable[[int], np.ndarray]:
    start = rng.uniform(0, 3.0 * np.sqrt(n) + 3.0, (n, 2))  # about one person per 9 m^2
    vel = rng.normal(0, 0.8, (n, 2))
    return lambda k: start + vel * k * DT + rng.normal(0, 0.05, (n, 2))


def bench_tracker(n: int, rng: np.random.Generator) -> tuple[float, float]:
    pos = walkers(n, rng)
    tracker = PedestrianTracker(CFG)
    frame = [0]
    for _ in range(5):
        tracker.update(pos(frame[0]), frame[0] * DT)
        frame[0] += 1

    def zonda_frame() -> None:
        tracker.update(pos(frame[0]), frame[0] * DT)
        frame[0] += 1

    filters = make_filterpy(pos(0))
    step = [1]

    def loop_frame() -> None:
        z = pos(step[0])
        for kf in filters:
            kf.predict()
        a = associate(np.array([kf.x[:2] for kf in filters]), z, gate_m=CFG.gate_m)
        for ti, di in a.matches:
            filters[ti].update(z[di])
        step[0] += 1

    return compare(zonda_frame, loop_frame)


def import_time(stmt: str, repeats: int = 5) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", stmt], check=True)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


#: The plain NumPy step at 100 tracks took 50 us on an idle core when the targets were set; the
#: absolute targets are scaled by it, so a loaded machine compares like with like.
PLAIN_100_US = 50.0
TARGET_UPDATE_US = 150.0  # tracker.update, up to 10 tracks
TARGET_STEP_100_US = 80.0  # kf_predict + kf_update at 100 tracks


def main() -> None:
    rng = np.random.default_rng(0)
    print(
        "| N tracks | batched step (us) | filterpy loop, fixed dt (us) | speed-up |"
        " batched, varying dt (us) | filterpy loop, varying dt (us) | speed-up |"
        " tracker.update (us) | filterpy loop + associate (us) | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    plain_rows = []
    results = {}
    for n in (1, 10, 100):
        f = bench_filter(n, rng)
        t = bench_tracker(n, rng)
        results[n] = (f, t)
        cells = [f"{n}"]
        for ours, base, ratio in (f["fixed"], f["varying"], t):
            cells += [f"{ours * 1e6:.1f}", f"{base * 1e6:.1f}", f"{ratio:.1f}x"]
        print("| " + " | ".join(cells) + " |")
        plain_rows.append((n, *f["plain"]))
    print()
    print("| N tracks | kf_predict + kf_update (us) | plain NumPy step, unchecked (us) | ratio |")
    print("|---|---|---|---|")
    for n, ours, base, speed in plain_rows:
        print(f"| {n} | {ours * 1e6:.1f} | {base * 1e6:.1f} | {1.0 / speed:.2f}x the time |")
    plain_100 = results[100][0]["plain"][1]
    scale = plain_100 * 1e6 / PLAIN_100_US
    print()
    print(
        "Targets, scaled by the plain step at 100 tracks measured in this run"
        f" ({plain_100 * 1e6:.1f} us; {PLAIN_100_US:g} us on an idle core when the targets were"
        " set, so times here are"
        f" {scale:.2f}x an idle core's):"
    )
    print("| target | measured (us) | limit here (us) | measured / limit | met |")
    print("|---|---|---|---|---|")
    rows = [
        (
            f"tracker.update, {n} track(s) <= {TARGET_UPDATE_US:g} us",
            results[n][1][0],
            TARGET_UPDATE_US * scale * 1e-6,
        )
        for n in (1, 10)
    ]
    rows.append(
        (
            f"batched step, 100 tracks <= {TARGET_STEP_100_US:g} us",
            results[100][0]["fixed"][0],
            TARGET_STEP_100_US * scale * 1e-6,
        )
    )
    ours_1, filterpy_1, _ = results[1][0]["fixed"]
    rows.append(("batched step, 1 track <= filterpy's", ours_1, filterpy_1))
    for label, measured, limit in rows:
        ratio = measured / limit
        print(
            f"| {label} | {measured * 1e6:.1f} | {limit * 1e6:.1f} | {ratio:.2f} |"
            f" {'yes' if ratio <= 1.0 else 'no'} |"
        )
    base = import_time("import numpy, scipy.optimize")
    ours = import_time("import zonda.tracking")
    print(
        f"\nimport zonda.tracking: {ours * 1e3:.0f} ms "
        f"(interpreter + numpy + scipy.optimize: {base * 1e3:.0f} ms)"
    )


if __name__ == "__main__":
    main()
