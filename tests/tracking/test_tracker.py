"""Association, the tracker's behaviour on toy scenes, and constant-velocity prediction."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise, Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from hypothesis import given
from hypothesis import strategies as st

from zonda.config import TrackingConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.tracking import (
    PedestrianTracker,
    Track,
    associate,
    current_positions,
    predict_positions,
    rasterize_prediction_layers,
    rasterize_predictions,
)

# --- association -----------------------------------------------------------------------------


def _brute_force(t, d, gate):
    """(pairs, cost) of the best gated matching: most pairs, then least total distance."""
    n, m = len(t), len(d)
    dist = np.linalg.norm(t[:, None] - d[None], axis=2)
    best = (0, 0.0)
    for k in range(min(n, m), 0, -1):
        costs = [
            sum(dist[i, j] for i, j in zip(rows, cols, strict=True))
            for rows in itertools.combinations(range(n), k)
            for cols in itertools.permutations(range(m), k)
            if all(dist[i, j] <= gate for i, j in zip(rows, cols, strict=True))
        ]
        if costs:
            return (k, min(costs))
    return best


@given(
    n=st.integers(0, 4),
    m=st.integers(0, 4),
    seed=st.integers(0, 2**32 - 1),
    gate=st.floats(0.3, 3.0),
)
def test_associate_finds_the_most_pairs_then_the_least_distance(n, m, seed, gate):
    rng = np.random.default_rng(seed)
    spread = rng.uniform(1.0, 6.0)  # from crowded (ambiguous) to sparse (isolated pairs)
    t = rng.uniform(0, spread, (n, 2))
    d = rng.uniform(0, spread, (m, 2))
    a = associate(t, d, gate_m=gate)
    k, cost = _brute_force(t, d, gate)
    assert a.matches.shape == (k, 2)
    dist = np.linalg.norm(t[a.matches[:, 0]] - d[a.matches[:, 1]], axis=1)
    assert np.all(dist <= gate)
    assert dist.sum() == pytest.approx(cost, abs=1e-9)
    assert sorted([*a.matches[:, 0], *a.unmatched_tracks]) == list(range(n))
    assert sorted([*a.matches[:, 1], *a.unmatched_detections]) == list(range(m))


def test_associate_prefers_two_pairs_over_one_cheaper_pair():
    # A-1 0.9, A-2 0.1, B-2 0.9, B-1 1.35 (out of the gate): two pairs beat the cheap A-2.
    a = associate([[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.9], [0.1, 0.0]], gate_m=1.0)
    assert a.matches.tolist() == [[0, 0], [1, 1]]


def test_associate_errors():
    with pytest.raises(InvalidInputError, match=r"tracks_xy must have shape \(M, 2\) or \(M, 3\)"):
        associate([[0.0, 0.0, 0.0, 0.0]], [[0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="detections_xy must be finite"):
        associate([[0.0, 0.0]], [[np.nan, 0.0]])
    with pytest.raises(InvalidInputError, match=r"gate_m must be > 0, got 0\.0"):
        associate([[0.0, 0.0]], [[0.0, 0.0]], gate_m=0.0)


# --- tracker behaviour -----------------------------------------------------------------------


def _ids_by_walker(tracks, order):
    """{walker: track id} from the detection rows each track was matched to this frame."""
    return {int(order[t.detection_index]): t.track_id for t in tracks if t.detection_index >= 0}


def test_crossing_pedestrians_keep_their_ids():
    rng = np.random.default_rng(1)
    tracker = PedestrianTracker()
    seen: dict[int, set[int]] = {0: set(), 1: set()}
    for k in range(60):
        t = 0.1 * k
        a = [-3.0 + 1.0 * t, 0.0]  # walks +x through the origin at t = 3.0
        b = [0.0, -3.2 + 1.0 * t]  # walks +y through the origin at t = 3.2
        det = np.array([a, b]) + rng.normal(0.0, 0.02, (2, 2))
        order = rng.permutation(2)  # the detector's output order carries no identity
        tracks = tracker.update(det[order], t)
        for walker, tid in _ids_by_walker(tracks, order).items():
            seen[walker].add(tid)
    assert seen[0] == {1} or seen[0] == {2}
    assert len(seen[1]) == 1 and seen[0] != seen[1]
    assert len(tracker.tracks) == 2


def test_a_pedestrian_missing_for_three_frames_keeps_its_id():
    tracker = PedestrianTracker()
    ids = set()
    for k in range(25):
        t = 0.1 * k
        walker = [1.2 * t, 0.5]
        bystander = [4.0, 4.0]
        det = [bystander] if 10 <= k < 13 else [walker, bystander]
        tracks = tracker.update(det, t)
        ids |= {tr.track_id for tr in tracks if tr.detection_index == 0 and len(det) == 2}
        if 10 <= k < 13:
            coasting = [tr for tr in tracks if tr.detection_index == -1]
            assert len(coasting) == 1  # the walker is predicted, not deleted
    assert ids == {1}
    assert [tr.track_id for tr in tracker.tracks] == [1, 2]


@pytest.mark.parametrize("max_unseen_s", [1.5, 0.5])
def test_a_track_unseen_for_max_unseen_s_is_dropped(max_unseen_s):
    tracker = PedestrianTracker(TrackingConfig(max_unseen_s=max_unseen_s))
    for k in range(5):
        tracker.update([[0.0, 0.0]], 0.1 * k)
    last_seen = 0.1 * 4
    steps = round(max_unseen_s / 0.1)
    for k in range(5, 5 + steps - 1):  # unseen for up to max_unseen_s - 0.1
        assert len(tracker.update([], 0.1 * k)) == 1
    assert tracker.tracks[0].last_seen_s == pytest.approx(last_seen)
    assert tracker.update(np.zeros((0, 2)), 0.1 * (4 + steps)) == []


def test_detections_beyond_the_gate_start_new_tracks():
    tracker = PedestrianTracker(TrackingConfig(gate_m=1.0))
    for k in range(3):
        tracker.update([[0.0, 0.0]], 0.1 * k)
    far = tracker.update([[1.2, 0.0]], 0.3)
    assert sorted((t.track_id, t.detection_index) for t in far) == [(1, -1), (2, 0)]
    near = tracker.update([[0.9, 0.0], [1.2, 0.0]], 0.4)
    assert {t.track_id: t.detection_index for t in near} == {1: 0, 2: 1}


def test_velocity_converges_on_a_noisy_constant_velocity_walker():
    rng = np.random.default_rng(7)
    cfg = TrackingConfig()
    tracker = PedestrianTracker(cfg)
    v_true = np.array([0.8, -0.3])
    for k in range(100):
        t = 0.1 * k
        z = np.array([2.0, 1.0]) + v_true * t + rng.normal(0.0, cfg.measurement_std_m, 2)
        (track,) = tracker.update([z], t)
    sigma_v = np.sqrt(np.diag(track.covariance)[2:])
    assert np.all(np.abs(track.velocity - v_true) < 4.0 * sigma_v)
    assert np.all(sigma_v < 0.3)  # far below the initial 1 m/s
    assert track.confirmed and track.hits == 100


def test_tracks_are_tentative_until_confirm_hits():
    tracker = PedestrianTracker(TrackingConfig(confirm_hits=3))
    flags = [tracker.update([[0.0, 0.0]], 0.1 * k)[0].confirmed for k in range(4)]
    assert flags == [False, False, True, True]


def test_zero_detections_and_zero_tracks_are_ordinary():
    tracker = PedestrianTracker()
    assert tracker.update([], 0.0) == []
    assert tracker.update(np.zeros((0, 3)), 0.1) == []
    assert tracker.predict().shape == (0, 6, 2)
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    times, layers = tracker.obstacle_layers(grid)
    assert layers.shape == (7, 10, 10) and not layers.any()
    assert times[0] == 0.0


@pytest.mark.parametrize("model", ["piecewise", "continuous"])
def test_tracker_states_equal_filterpy_per_walker(model):
    rng = np.random.default_rng(11)
    cfg = TrackingConfig(process_noise_model=model)
    tracker = PedestrianTracker(cfg)
    starts = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    vel = np.array([[0.5, 0.2], [-0.4, 0.6], [0.0, -0.7]])
    filters: dict[int, KalmanFilter] = {}
    t, t_prev, misses = 0.0, None, np.zeros(3, dtype=int)
    for _ in range(40):
        seen = (rng.random(3) > 0.25) | (misses >= 3) | (t_prev is None)
        misses = np.where(seen, 0, misses + 1)
        pos = starts + vel * t + rng.normal(0.0, 0.05, (3, 2))
        tracks = tracker.update(pos[seen], t)
        for w, kf in filters.items():
            dt = t - t_prev
            kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
            if model == "continuous":
                kf.Q = Q_continuous_white_noise(
                    dim=2,
                    dt=dt,
                    spectral_density=cfg.accel_std_mps2**2,
                    block_size=2,
                    order_by_dim=False,
                )
            else:
                kf.Q = Q_discrete_white_noise(
                    dim=2, dt=dt, var=cfg.accel_std_mps2**2, block_size=2, order_by_dim=False
                )
            kf.predict()
            if seen[w]:
                kf.update(pos[w])
        for w in range(3):
            if w not in filters and seen[w]:
                kf = KalmanFilter(dim_x=4, dim_z=2)
                kf.x = np.array([pos[w, 0], pos[w, 1], 0.0, 0.0])
                s_z, s_v = cfg.measurement_std_m, cfg.initial_velocity_std_mps
                kf.P = np.diag([s_z**2, s_z**2, s_v**2, s_v**2])
                kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
                kf.R = np.eye(2) * s_z**2
                filters[w] = kf
        assert len(tracks) == 3
        for tr, w in zip(tracks, range(3), strict=True):  # ids 1, 2, 3 follow walkers 0, 1, 2
            np.testing.assert_allclose(tr.state, filters[w].x.ravel(), rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(tr.covariance, filters[w].P, rtol=1e-9, atol=1e-9)
        t_prev = t
        t += rng.uniform(0.05, 0.3)


def test_same_input_gives_the_same_output():
    def run():
        rng = np.random.default_rng(5)
        tracker = PedestrianTracker()
        out = []
        for k in range(30):
            det = rng.uniform(0, 5, (rng.integers(0, 6), 2))
            out.append([(t.track_id, t.state.tobytes()) for t in tracker.update(det, 0.2 * k)])
        return out

    assert run() == run()


def test_disabled_tracking_keeps_no_tracks():
    tracker = PedestrianTracker(TrackingConfig(enable=False))
    assert not tracker.enabled
    assert tracker.update([[0.0, 0.0]], 0.0) == []
    assert tracker.update([[0.1, 0.0]], 0.1) == []
    assert not tracker.obstacle_layer(GridSpec((0.0, 0.0), 0.1, (5, 5))).any()
    with pytest.raises(InvalidInputError, match="timestamp_s must be later"):
        tracker.update([], 0.1)


def test_reset_forgets_tracks_and_time():
    tracker = PedestrianTracker()
    tracker.update([[0.0, 0.0]], 5.0)
    tracker.reset()
    assert tracker.time_s is None and tracker.tracks == []
    assert tracker.update([[0.0, 0.0]], 0.0)[0].track_id == 1


@pytest.mark.parametrize(
    ("stamp", "match"),
    [
        (1.0, r"timestamp_s must be later than the previous update's 1.0, got 1.0 \(dt = 0.0"),
        (0.5, r"got 0.5 \(dt = -0.5 <= 0\)"),
        (float("nan"), "timestamp_s must be a finite real number, got nan"),
        (float("inf"), "timestamp_s must be a finite real number, got inf"),
        ("2.0", "timestamp_s must be a finite real number, got '2.0'"),
    ],
)
def test_bad_time_stamps_raise(stamp, match):
    tracker = PedestrianTracker()
    tracker.update([[0.0, 0.0]], 1.0)
    with pytest.raises(InvalidInputError, match=match):
        tracker.update([[0.0, 0.0]], stamp)


def test_bad_detections_and_config_raise():
    tracker = PedestrianTracker()
    with pytest.raises(InvalidInputError, match=r"detections_xy must have shape \(M, 2\) or"):
        tracker.update([[0.0, 0.0, 0.0, 0.0]], 0.0)
    with pytest.raises(InvalidInputError, match="detections_xy must be finite"):
        tracker.update([[np.nan, 0.0]], 0.0)
    with pytest.raises(InvalidInputError, match="detections_xy must be finite"):
        tracker.update(np.array([[0.0, 1.0, 0.0], [np.inf, 0.0, 0.0]]), 0.0)
    with pytest.raises(InvalidInputError, match=r"detections_xy must have shape \(M, 2\) or"):
        tracker.update(np.zeros((2, 4)), 0.0)
    with pytest.raises(InvalidInputError, match="config must be a TrackingConfig"):
        PedestrianTracker({"gate_m": 1.0})  # type: ignore[arg-type]


# --- tracks and prediction -------------------------------------------------------------------


def _track(pos, vel, tid=1):
    return Track(tid, pos, vel, np.eye(4), True, 2, 0.0)


def test_predict_positions_is_position_plus_velocity_times_horizon():
    tracks = [_track([1.0, 2.0], [0.5, -1.0]), _track([0.0, 0.0], [0.0, 0.0], 2)]
    pred = predict_positions(tracks)
    assert pred.shape == (2, 6, 2)
    h = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    np.testing.assert_allclose(pred[0], np.array([1.0, 2.0]) + np.outer(h, [0.5, -1.0]))
    np.testing.assert_array_equal(pred[1], 0.0)
    np.testing.assert_array_equal(predict_positions(tracks, [0.0])[:, 0], current_positions(tracks))
    assert predict_positions([], [1.0, 2.0]).shape == (0, 2, 2)
    assert current_positions([]).shape == (0, 2)


def test_track_is_immutable_and_validated():
    t = _track([1.0, 2.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="read-only"):
        t.position[0] = 5.0
    with pytest.raises(InvalidInputError, match=r"position must have shape \(2,\), got shape"):
        Track(1, [1.0, 2.0, 3.0], [0.0, 0.0], np.eye(4), True, 2, 0.0)
    with pytest.raises(InvalidInputError, match=r"covariance must have shape \(4, 4\)"):
        Track(1, [1.0, 2.0], [0.0, 0.0], np.eye(3), True, 2, 0.0)
    with pytest.raises(InvalidInputError, match=r"hits must be >= 1, got 0"):
        Track(1, [1.0, 2.0], [0.0, 0.0], np.eye(4), True, 0, 0.0)
    with pytest.raises(InvalidInputError, match=r"track_id must be an integer, got 1\.5"):
        Track(1.5, [1.0, 2.0], [0.0, 0.0], np.eye(4), True, 1, 0.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="last_seen_s must be a finite real number"):
        Track(1, [1.0, 2.0], [0.0, 0.0], np.eye(4), True, 1, float("nan"))


def test_prediction_errors():
    tracks = [_track([1.0, 2.0], [0.5, -1.0])]
    with pytest.raises(InvalidInputError, match=r"horizons_s must be >= 0, got -1\.0"):
        predict_positions(tracks, [-1.0, 1.0])
    with pytest.raises(InvalidInputError, match=r"horizons_s must have shape \(P,\)"):
        predict_positions(tracks, [[1.0]])
    with pytest.raises(InvalidInputError, match="tracks must be a sequence of Track"):
        predict_positions(tracks[0], [1.0])  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="tracks must all be Track"):
        current_positions([np.zeros(2)])  # type: ignore[list-item]


def test_obstacle_layers_start_with_current_positions_and_union_to_the_layer():
    cfg = TrackingConfig(horizons_s=(1.0, 2.0), inflation_m=0.2, person_radius_m=0.1)
    tracker = PedestrianTracker(cfg)
    for k in range(10):
        tracker.update([[2.0 + 0.1 * k, 2.0]], 0.1 * k)  # 1 m/s along +x
    grid = GridSpec((0.0, 0.0), 0.1, (50, 60))
    times, layers = tracker.obstacle_layers(grid)
    assert times.tolist() == [0.0, 1.0, 2.0] and layers.shape == (3, 50, 60)
    x_now = tracker.tracks[0].position[0]
    for layer, t in zip(layers, times, strict=True):
        cols = np.flatnonzero(layer.any(axis=0))
        centre = grid.origin_xy[0] + (cols.mean() + 0.5) * grid.resolution_m
        assert centre == pytest.approx(x_now + tracker.tracks[0].velocity[0] * t, abs=0.1)
    union = tracker.obstacle_layer(grid)
    np.testing.assert_array_equal(union, layers.any(axis=0))
    np.testing.assert_array_equal(tracker.obstacle_layer(grid, current_only=True), layers[0])
    preds = predict_positions(tracker.tracks, times)
    np.testing.assert_array_equal(
        layers, rasterize_prediction_layers(preds, grid, inflation_m=0.2, person_radius_m=0.1)
    )
    np.testing.assert_array_equal(
        union, rasterize_predictions(preds, grid, inflation_m=0.2, person_radius_m=0.1)
    )


def test_confirmed_only_leaves_out_tentative_tracks():
    tracker = PedestrianTracker()
    tracker.update([[1.0, 1.0]], 0.0)
    tracker.update([[1.0, 1.0], [4.0, 4.0]], 0.1)  # the second person is tentative
    grid = GridSpec((0.0, 0.0), 0.1, (50, 50))
    assert tracker.predict(confirmed_only=True).shape == (1, 6, 2)
    all_layer = tracker.obstacle_layer(grid)
    confirmed_layer = tracker.obstacle_layer(grid, confirmed_only=True)
    assert all_layer[40, 40] and not confirmed_layer[40, 40] and confirmed_layer[10, 10]


def test_layers_do_not_repeat_a_configured_zero_horizon():
    tracker = PedestrianTracker(TrackingConfig(horizons_s=(0.0, 1.0)))
    tracker.update([[1.0, 1.0]], 0.0)
    times, layers = tracker.obstacle_layers(GridSpec((0.0, 0.0), 0.1, (20, 20)))
    assert times.tolist() == [0.0, 1.0] and layers.shape == (2, 20, 20)
    np.testing.assert_array_equal(tracker.predict([0.0, 2.0])[0], [[1.0, 1.0], [1.0, 1.0]])
