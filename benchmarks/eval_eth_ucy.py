"""Prediction and tracking quality on the real ETH/UCY pedestrian trajectories (univ, zara1).

Per scene and averaged over scenes, ADE/FDE (m) at the paper's 3.0 s horizons (0.5 ... 3.0 s,
ground truth interpolated between the 0.4 s annotation steps) and at the protocol's 4.8 s
(12 steps), observing 8 steps (3.2 s):

(a) CV baseline: the last observed displacement held constant, from exact positions.
(b) Kalman, fitted: zonda's filter run over the 8 exact positions, then p + v t, with noise
    parameters fitted on the *other* scene (leave one scene out): for both process-noise models
    (piecewise / continuous white acceleration) the measurement std and acceleration std that
    maximise the innovation likelihood of the other scene's trajectories, cut into disjoint
    20-step windows; the model with the higher likelihood is kept. Nothing of the evaluated
    scene enters its filter.
    Context row: the same filter with the TrackingConfig defaults (tuned for 0.1 m detections).
(c) Tracker: the full PedestrianTracker fed every frame of the scene as noisy detections
    (0.1 m Gaussian noise per axis, 10 % missed, shuffled order, seeded); each window is predicted
    from the track that last took that pedestrian's detection, at the window's last observed
    frame. Windows whose pedestrian has no live track there are counted as not covered. Run
    twice: with the TrackingConfig defaults, and with the filter fitted (as in (b)) on the other
    scene's windows observed through the same 0.1 m noise.
Context rows: CV and Kalman fed the same noisy 8 observations (0.1 m noise, no misses).

Tracking quality of (c): ID switches counted on the tracker's own assignment (a pedestrian's
detection taken by another track than last time), and py-motmetrics' MOTA, IDF1 and switches
with confirmed tracks as hypotheses, matched within 0.5 m. The motmetrics wiring is first
checked against py-motmetrics' own expectation on MOTChallenge TUD-Campus (IoU matching,
distance threshold 0.5: IDF1 0.5577, MOTA 0.5265).

Run: ``python benchmarks/eval_eth_ucy.py`` (needs the ``bench`` extra for motmetrics; without
it the MOT columns are skipped); ``python benchmarks/eval_eth_ucy.py --loso`` prints only the
last table, both fits leave one scene out. Set ``ZONDA_SHARED_DATA`` if ../shared/data is elsewhere.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from zonda.config import TrackingConfig
from zonda.tracking import (
    NoiseFit,
    PedestrianTracker,
    constant_velocity_forecast,
    displacement_errors,
    filter_sequences,
    fit_noise_parameters,
    fit_prediction_noise,
    future_at,
    load_eth_ucy,
    trajectory_windows,
)

OBS, PRED, DT = 8, 12, 0.4
HORIZONS = {"3.0s": np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0]), "4.8s": DT * np.arange(1, 13)}
NOISE_M, MISS_RATE, SEED = 0.1, 0.1, 0
MOT_MATCH_M = 0.5
SCENES = ("univ", "zara1")
MODELS = ("piecewise", "continuous")


def shared_data() -> Path:
    env = os.environ.get("ZONDA_SHARED_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        for cand in (parent / "shared" / "data", parent.parent / "shared" / "data"):
            if (cand / "README.md").exists():
                return cand
    sys.exit("../shared/data not found; set ZONDA_SHARED_DATA")


def mot_summary(frames: Iterable[tuple[list[int], list[int], np.ndarray]]) -> dict[str, float]:
    """MOTA, IDF1 and ID switches from per-frame (gt ids, hypothesis ids, distance matrix)."""
    import motmetrics as mm

    acc = mm.MOTAccumulator(auto_id=True)
    for gt_ids, hyp_ids, dist in frames:
        acc.update(gt_ids, hyp_ids, dist)
    summary = mm.metrics.create().compute(acc, metrics=["mota", "idf1", "num_switches"], name="all")
    return {k: float(summary[k].iloc[0]) for k in ("mota", "idf1", "num_switches")}


def iou_distance(a_xywh: np.ndarray, b_xywh: np.ndarray, *, max_d: float = 0.5) -> np.ndarray:
    """1 - IoU of (N, 4) and (M, 4) boxes (left, top, width, height); NaN beyond ``max_d``.

    The same as ``motmetrics.distances.iou_matrix``, which calls ``np.asfarray`` (removed in
    NumPy 2) in motmetrics 1.4.0.
    """
    a0, a1 = a_xywh[:, None, :2], a_xywh[:, None, :2] + a_xywh[:, None, 2:]
    b0, b1 = b_xywh[None, :, :2], b_xywh[None, :, :2] + b_xywh[None, :, 2:]
    inter = np.prod(np.clip(np.minimum(a1, b1) - np.maximum(a0, b0), 0.0, None), axis=2)
    union = np.prod(a_xywh[:, None, 2:], axis=2) + np.prod(b_xywh[None, :, 2:], axis=2) - inter
    dist = 1.0 - inter / union
    return np.where(dist > max_d, np.nan, dist)


def check_motmetrics_wiring(root: Path) -> tuple[float, float]:
    folder = root / "mot_tracking_gt" / "TUD-Campus"
    gt = np.loadtxt(folder / "gt.txt", delimiter=",")
    hyp = np.loadtxt(folder / "test.txt", delimiter=",")
    gt = gt[gt[:, 6] != 0]  # MOT15 ground truth: conf 0 rows are ignored (none here)

    def frames() -> Iterable[tuple[list[int], list[int], np.ndarray]]:
        for f in np.union1d(gt[:, 0], hyp[:, 0]):
            g, h = gt[gt[:, 0] == f], hyp[hyp[:, 0] == f]
            dist = iou_distance(g[:, 2:6], h[:, 2:6], max_d=0.5)
            yield g[:, 1].astype(int).tolist(), h[:, 1].astype(int).tolist(), dist

    s = mot_summary(frames())
    return s["idf1"], s["mota"]


def run_tracker(data, cfg: TrackingConfig, rng: np.random.Generator):
    """Feed every frame as noisy detections; per (sequence, ped, frame) the track state used."""
    states: dict[tuple[int, int, int], np.ndarray] = {}
    own_switches = 0
    mot_frames: list[tuple[list[int], list[int], np.ndarray]] = []
    n_updates, t_update = 0, 0.0
    for seq in np.unique(data.sequence):
        rows = data.sequence == seq
        frames, peds, xy = data.frames[rows], data.ped_ids[rows], data.xy[rows]
        tracker = PedestrianTracker(cfg)
        last_track: dict[int, int] = {}
        for f in np.unique(frames):
            at = frames == f
            ped_f, xy_f = peds[at], xy[at]
            seen = rng.random(ped_f.size) >= MISS_RATE
            order = rng.permutation(np.flatnonzero(seen))
            det = xy_f[order] + rng.normal(0.0, NOISE_M, (order.size, 2))
            t0 = time.perf_counter()
            tracks = tracker.update(det, float(f) / data.frame_step * DT)
            t_update += time.perf_counter() - t0
            n_updates += 1
            for tr in tracks:
                if tr.detection_index >= 0:
                    ped = int(ped_f[order[tr.detection_index]])
                    if ped in last_track and last_track[ped] != tr.track_id:
                        own_switches += 1
                    last_track[ped] = tr.track_id
            by_id = {tr.track_id: tr for tr in tracks}
            for ped in ped_f:
                tr = by_id.get(last_track.get(int(ped), -1))
                if tr is not None:
                    states[(int(seq), int(ped), int(f))] = tr.state
            conf = [tr for tr in tracks if tr.confirmed]
            hyp_xy = np.array([tr.position for tr in conf]).reshape(-1, 2)
            d2 = np.sum((xy_f[:, None] - hyp_xy[None]) ** 2, axis=2)
            dist = np.where(d2 <= MOT_MATCH_M**2, d2, np.nan)
            mot_frames.append(
                (
                    [int(seq) * 100000 + int(p) for p in ped_f],
                    [int(seq) * 100000 + tr.track_id for tr in conf],
                    dist,
                )
            )
    return states, own_switches, mot_frames, t_update / max(n_updates, 1)


def fit_on(train: np.ndarray) -> tuple[NoiseFit, dict[str, NoiseFit]]:
    """Both models fitted on ``train`` (W, L, 2); the one with the higher likelihood first."""
    fits = {m: fit_noise_parameters(train, DT, process_noise_model=m) for m in MODELS}
    return max(fits.values(), key=lambda f: f.log_likelihood), fits


def _filter_kw(cfg: TrackingConfig) -> dict:
    return {
        "measurement_std_m": cfg.measurement_std_m,
        "accel_std_mps2": cfg.accel_std_mps2,
        "initial_velocity_std_mps": cfg.initial_velocity_std_mps,
        "process_noise_model": cfg.process_noise_model,
    }


def _track_states(data, keys, states) -> tuple[np.ndarray, np.ndarray]:
    last_frame = keys[:, 2] + (OBS - 1) * data.frame_step
    covered = np.array(
        [(int(s), int(p), int(f)) in states for (s, p, _), f in zip(keys, last_frame, strict=True)]
    )
    x_track = np.array(
        [
            states[(int(s), int(p), int(f))]
            for (s, p, _), f, c in zip(keys, last_frame, covered, strict=True)
            if c
        ]
    ).reshape(-1, 4)
    return covered, x_track


def evaluate_scene(
    root: Path,
    name: str,
    cfg: TrackingConfig,
    have_mm: bool,
    exact_cfg: TrackingConfig,
    noisy_cfg: TrackingConfig,
) -> dict:
    data = load_eth_ucy(root / "pedestrians_eth_ucy" / name)
    windows, keys = trajectory_windows(data, length=OBS + PRED)
    obs, fut = windows[:, :OBS], windows[:, OBS:]
    rng = np.random.default_rng(SEED)
    noisy = obs + rng.normal(0.0, NOISE_M, obs.shape)
    x_exact, _ = filter_sequences(obs, DT, **_filter_kw(exact_cfg))
    x_exact_default, _ = filter_sequences(obs, DT, **_filter_kw(cfg))
    x_noisy, _ = filter_sequences(noisy, DT, **_filter_kw(cfg))
    x_noisy_fit, _ = filter_sequences(noisy, DT, **_filter_kw(noisy_cfg))
    out: dict = {"windows": len(windows)}
    tracked = {}
    for tag, tcfg in (("c", cfg), ("c_fit", noisy_cfg)):
        states, own_sw, mot_frames, t_update = run_tracker(data, tcfg, np.random.default_rng(SEED))
        covered, x_track = _track_states(data, keys, states)
        tracked[tag] = (covered, x_track)
        out[tag] = {"coverage": covered.mean(), "own_switches": own_sw, "update_ms": 1e3 * t_update}
        if have_mm:
            out[tag].update(mot_summary(mot_frames))
    for hname, h in HORIZONS.items():
        truth = future_at(fut, h, dt_s=DT)
        cv = constant_velocity_forecast(obs, h)
        out[("a", hname)] = displacement_errors(cv, truth)
        out[("b", hname)] = displacement_errors(_cv_from(x_exact, h), truth)
        out[("b_default", hname)] = displacement_errors(_cv_from(x_exact_default, h), truth)
        for tag, (covered, x_track) in tracked.items():
            out[(tag, hname)] = displacement_errors(_cv_from(x_track, h), truth[covered])
            out[(tag + "_cv_cov", hname)] = displacement_errors(cv[covered], truth[covered])
        out[("cv_noisy", hname)] = displacement_errors(constant_velocity_forecast(noisy, h), truth)
        out[("kf_noisy", hname)] = displacement_errors(_cv_from(x_noisy, h), truth)
        out[("kf_noisy_fit", hname)] = displacement_errors(_cv_from(x_noisy_fit, h), truth)
    return out


def exact_position_sweep(root: Path, cfg: TrackingConfig) -> None:
    """(b) against (a) over the filter's settings, exact positions, 4.8 s.

    A diagnostic on the evaluation data itself: nothing is chosen from it. It shows how close
    any setting of the filter comes to the baseline.
    """
    data = {
        name: trajectory_windows(
            load_eth_ucy(root / "pedestrians_eth_ucy" / name), length=OBS + PRED
        )[0]
        for name in SCENES
    }
    h = HORIZONS["4.8s"]
    truth = {n: future_at(w[:, OBS:], h, dt_s=DT) for n, w in data.items()}
    cv = {
        n: displacement_errors(constant_velocity_forecast(w[:, :OBS], h), truth[n])
        for n, w in data.items()
    }

    def errors(name: str, **kw: float | str) -> tuple[float, float]:
        x, _ = filter_sequences(data[name][:, :OBS], DT, **kw)
        return displacement_errors(_cv_from(x, h), truth[name])

    print("\n(b) on exact positions vs measurement std (accel std kept), ADE/FDE 4.8 s:")
    print("| measurement std (m) | univ | zara1 |")
    print("|---|---|---|")
    print(f"| CV baseline | {' | '.join('{:.4f} / {:.4f}'.format(*cv[n]) for n in SCENES)} |")
    for s_z in (0.1, 0.05, 0.03, 0.02, 0.01, 0.001):
        cells = [
            "{:.4f} / {:.4f}".format(
                *errors(
                    n,
                    measurement_std_m=s_z,
                    accel_std_mps2=cfg.accel_std_mps2,
                    initial_velocity_std_mps=cfg.initial_velocity_std_mps,
                )
            )
            for n in SCENES
        ]
        print(f"| {s_z} | {' | '.join(cells)} |")

    # Grid: both models, sigma_a in {0.1, 1}, sigma_z / sigma_a log-spaced 1e-3 ... 1,
    # initial velocity std in {0.2, 0.5, 1, 2}. Lowest ADE and lowest FDE per scene.
    print("\nLowest 4.8 s errors of the filter over a grid of its settings (diagnostic only):")
    print("| scene | CV ADE / FDE | lowest ADE (setting) | lowest FDE (setting) |")
    print("|---|---|---|---|")
    for n in SCENES:
        grid = []
        for model in MODELS:
            for s_v in (0.2, 0.5, 1.0, 2.0):
                for s_a in (0.1, 1.0):
                    for ratio in np.geomspace(1e-3, 1.0, 25):
                        kw = {
                            "measurement_std_m": float(ratio * s_a),
                            "accel_std_mps2": s_a,
                            "initial_velocity_std_mps": s_v,
                            "process_noise_model": model,
                        }
                        grid.append((errors(n, **kw), kw))
        best_ade = min(grid, key=lambda g: g[0][0])
        best_fde = min(grid, key=lambda g: g[0][1])

        def setting(kw: dict) -> str:
            return (
                f"{kw['process_noise_model']}, s_z {kw['measurement_std_m']:.3g}, "
                f"s_a {kw['accel_std_mps2']:.3g}, s_v {kw['initial_velocity_std_mps']:.3g}"
            )

        print(
            f"| {n} | {cv[n][0]:.4f} / {cv[n][1]:.4f} | {best_ade[0][0]:.4f} "
            f"({setting(best_ade[1])}) | {best_fde[0][1]:.4f} ({setting(best_fde[1])}) |"
        )


def _cv_from(states: np.ndarray, h: np.ndarray) -> np.ndarray:
    return states[:, None, :2] + states[:, None, 2:] * h[None, :, None]


def main() -> None:
    root = shared_data()
    cfg = TrackingConfig()
    try:
        import motmetrics  # noqa: F401

        have_mm = True
    except ImportError:
        have_mm = False
        print("motmetrics not installed (pip install motmetrics): MOTA/IDF1 skipped")
    if have_mm:
        idf1, mota = check_motmetrics_wiring(root)
        ok = abs(idf1 - 0.5577) < 5e-4 and abs(mota - 0.5265) < 5e-4
        print(
            f"motmetrics wiring on TUD-Campus: IDF1 {idf1:.4f} (expected 0.5577), "
            f"MOTA {mota:.4f} (expected 0.5265): {'OK' if ok else 'MISMATCH'}"
        )
    print(
        f"config: gate {cfg.gate_m} m, measurement std {cfg.measurement_std_m} m, "
        f"accel std {cfg.accel_std_mps2} m/s^2, confirm {cfg.confirm_hits} hits, "
        f"drop after {cfg.max_unseen_s} s; detections: {NOISE_M} m noise, "
        f"{MISS_RATE:.0%} missed, seed {SEED}\n"
    )
    all_data = {n: load_eth_ucy(root / "pedestrians_eth_ucy" / n) for n in SCENES}
    train = {
        n: trajectory_windows(d, length=OBS + PRED, stride=OBS + PRED)[0]
        for n, d in all_data.items()
    }
    noise_rng = np.random.default_rng(SEED + 1)
    train_noisy = {n: w + noise_rng.normal(0.0, NOISE_M, w.shape) for n, w in train.items()}
    exact_cfg, noisy_cfg = {}, {}
    print(
        "Noise fits (maximum innovation likelihood on the other scene's disjoint 20-step windows):"
    )
    print(
        "| evaluated scene | fitted on | observations | model kept | measurement std (m) | "
        "accel std | log-lik per innovation, piecewise / continuous | fit time |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in SCENES:
        other = next(o for o in SCENES if o != name)
        for label, windows_by_scene, target in (
            ("exact", train, exact_cfg),
            (f"{NOISE_M} m noise", train_noisy, noisy_cfg),
        ):
            t0 = time.perf_counter()
            best, fits = fit_on(windows_by_scene[other])
            target[name] = best.to_config(cfg)
            lls = " / ".join(f"{fits[m].mean_log_likelihood:.4f}" for m in MODELS)
            print(
                f"| {name} | {other} ({len(windows_by_scene[other])} windows) | {label} | "
                f"{best.process_noise_model} | {best.measurement_std_m:.4g} | "
                f"{best.accel_std_mps2:.4g} | {lls} | {time.perf_counter() - t0:.1f} s |"
            )
    print()
    results = {
        name: evaluate_scene(root, name, cfg, have_mm, exact_cfg[name], noisy_cfg[name])
        for name in SCENES
    }
    rows = [
        ("(a) CV baseline, exact positions", "a"),
        ("(b) Kalman, exact positions, fitted on the other scene", "b"),
        ("    Kalman, exact positions, TrackingConfig defaults", "b_default"),
        ("(c) tracker, noisy detections, TrackingConfig defaults", "c"),
        ("    CV on (c)'s covered windows", "c_cv_cov"),
        ("(c) tracker, noisy detections, fitted on the other scene", "c_fit"),
        ("    CV on its covered windows", "c_fit_cv_cov"),
        ("    CV, noisy observations", "cv_noisy"),
        ("    Kalman, noisy observations, defaults", "kf_noisy"),
        ("    Kalman, noisy observations, fitted", "kf_noisy_fit"),
    ]
    header = "| method | " + " | ".join(
        f"{s} ADE/FDE {h}" for s in (*results, "mean") for h in HORIZONS
    )
    print(header + " |")
    print("|" + "---|" * (1 + 3 * len(HORIZONS)))
    for label, key in rows:
        cells = []
        for s in (*results, "mean"):
            for h in HORIZONS:
                if s == "mean":
                    ade = np.mean([results[r][(key, h)][0] for r in results])
                    fde = np.mean([results[r][(key, h)][1] for r in results])
                else:
                    ade, fde = results[s][(key, h)]
                cells.append(f"{ade:.4f} / {fde:.4f}")
        print(f"| {label.strip()} | " + " | ".join(cells) + " |")
    print()
    mot_head = "| tracker | scene | windows | coverage | ID switches (own) | update ms |"
    if have_mm:
        mot_head += " MOTA | IDF1 | ID switches (motmetrics) |"
    print(mot_head)
    print("|" + "---|" * (mot_head.count("|") - 1))
    for tag, label in (("c", "defaults"), ("c_fit", "fitted on the other scene")):
        for s, r in results.items():
            m = r[tag]
            line = (
                f"| {label} | {s} | {r['windows']} | {m['coverage']:.3f} | {m['own_switches']} | "
                f"{m['update_ms']:.3f} |"
            )
            if have_mm:
                line += f" {m['mota']:.3f} | {m['idf1']:.3f} | {int(m['num_switches'])} |"
            print(line)
    exact_position_sweep(root, cfg)
    leave_one_scene_out(root, cfg)


def leave_one_scene_out(root: Path, cfg: TrackingConfig) -> None:
    """Both fits on exact positions, each scene predicted with parameters fitted without it.

    Likelihood fit: :func:`fit_noise_parameters` of both models on the other scenes' disjoint
    20-step windows, the likelier model kept. Prediction fit: :func:`fit_prediction_noise` of
    both models on the same windows at the planner's horizons (``TrackingConfig.horizons_s``),
    the model with the lower error kept. Errors against the constant-velocity baseline (last
    displacement held) on every window of the held-out scene.
    """
    data = {n: load_eth_ucy(root / "pedestrians_eth_ucy" / n) for n in SCENES}
    windows = {n: trajectory_windows(d, length=OBS + PRED)[0] for n, d in data.items()}
    train = {
        n: trajectory_windows(d, length=OBS + PRED, stride=OBS + PRED)[0] for n, d in data.items()
    }
    plan_h = np.asarray(cfg.horizons_s, dtype=np.float64)
    print("\nLeave one scene out, exact positions: ADE / FDE (m) and change against CV")
    print("| held-out scene | horizons | CV | likelihood fit | vs CV | prediction fit | vs CV |")
    print("|---|---|---|---|---|---|---|")
    for held in SCENES:
        rest = np.concatenate([train[n] for n in SCENES if n != held])
        like = max(
            (fit_noise_parameters(rest, DT, process_noise_model=m) for m in MODELS),
            key=lambda f: f.log_likelihood,
        )
        pred = min(
            (
                fit_prediction_noise(
                    rest, DT, observed_steps=OBS, horizons_s=plan_h, process_noise_model=m
                )
                for m in MODELS
            ),
            key=lambda f: f.mean_error_m,
        )
        w = windows[held]
        for label, h in (("planner 3.0 s", plan_h), ("4.8 s", HORIZONS["4.8s"])):
            truth = future_at(w[:, OBS:], h, dt_s=DT)
            cv = displacement_errors(constant_velocity_forecast(w[:, :OBS], h), truth)
            cells = [f"{cv[0]:.4f} / {cv[1]:.4f}"]
            for fit in (like, pred):
                x, _ = filter_sequences(
                    w[:, :OBS],
                    DT,
                    measurement_std_m=fit.measurement_std_m,
                    accel_std_mps2=fit.accel_std_mps2,
                    initial_velocity_std_mps=cfg.initial_velocity_std_mps,
                    process_noise_model=fit.process_noise_model,
                )
                e = displacement_errors(_cv_from(x, h), truth)
                cells += [
                    f"{e[0]:.4f} / {e[1]:.4f}",
                    f"{100 * (e[0] / cv[0] - 1):+.1f} % / {100 * (e[1] / cv[1] - 1):+.1f} %",
                ]
            print(f"| {held} | {label} | " + " | ".join(cells) + " |")
        print(
            f"|  | fitted | | {like.process_noise_model} s_z {like.measurement_std_m:.3g}, "
            f"s_a {like.accel_std_mps2:.3g} | | {pred.process_noise_model} s_z "
            f"{pred.measurement_std_m:.3g}, s_a {pred.accel_std_mps2:.3g} | |"
        )


if __name__ == "__main__":
    if "--loso" in sys.argv[1:]:
        leave_one_scene_out(shared_data(), TrackingConfig())
    else:
        main()
