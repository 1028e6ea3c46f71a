"""CandidateSelector: candidates, episode-wide keys, deferring and giving up, viewing cells,
approaching, verification; detection_cell."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.control import Navigator
from zonda.errors import InvalidInputError
from zonda.geometry import cam2base_forward, pose_from_xyz_yaw
from zonda.maps import FloorMap, FloorOverlays
from zonda.testing import FakeVerifier
from zonda.types import CameraIntrinsics, Detections, Observation, Verdict
from zonda.verify import KEY_STRIDE, CandidateSelector, detection_cell

CFG = ZondaConfig()


def selector(verifier: Any = None, config: ZondaConfig = CFG) -> CandidateSelector:
    overlays = FloorOverlays(config)
    nav = Navigator(config, overlays, np.random.default_rng(0))
    return CandidateSelector(
        config, "chair", navigator=nav, overlays=overlays, verifier=verifier or FakeVerifier()
    )


def floor_with_chair(confidence: float = 0.9) -> FloorMap:
    """A map whose floor is seen and free 4 m around the origin, with one chair (instance 0)
    of 4 x 4 cells at (1.0-1.3, 1.0-1.3) m."""
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    arrays = {k: np.array(v, copy=True) for k, v in fmap.traversable.state().items()}
    cells = fmap.grid.world_to_cell([[-4.0, -4.0], [4.0, 4.0]])
    (r0, c0), (r1, c1) = np.sort(cells, axis=0)
    for name in ("observed", "traversable"):
        arrays[name][r0:r1, c0:c1] = True
    arrays["ground"][r0:r1, c0:c1] = 0.0
    xs, ys = np.meshgrid(np.linspace(1.0, 1.3, 4), np.linspace(1.0, 1.3, 4))
    chair = fmap.grid.world_to_cell(np.column_stack([xs.ravel(), ys.ravel()]))
    arrays["traversable"][chair[:, 0], chair[:, 1]] = False
    arrays["obstacle"][chair[:, 0], chair[:, 1]] = True
    fmap.traversable.set_state(arrays)
    pts = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.5)])
    fmap.objects.integrate(
        pts,
        labels=["chair"],
        delta=np.array([confidence]),
        membership=np.ones((1, pts.shape[0]), dtype=bool),
    )
    return fmap


def test_bad_config_or_target() -> None:
    overlays = FloorOverlays(CFG)
    nav = Navigator(CFG, overlays, np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        CandidateSelector(None, "chair", navigator=nav, overlays=overlays)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="target must be a non-empty str"):
        CandidateSelector(CFG, " ", navigator=nav, overlays=overlays)


def test_keys_are_unique_over_the_maps_of_an_episode() -> None:
    sel = selector()
    a, b = floor_with_chair(), floor_with_chair()
    assert sel.instance_key(a, 0) != sel.instance_key(b, 0)
    assert abs(sel.instance_key(a, 0) - sel.instance_key(b, 0)) % KEY_STRIDE == 0
    assert sel.instance_key(a, 3) == sel.instance_key(a, 0) + 3


def test_the_most_confident_candidate_is_picked_and_a_given_up_one_never_again() -> None:
    sel = selector()
    fmap = floor_with_chair()
    assert sel.candidate is None and sel.candidate_key == -1
    assert sel.pick(fmap, np.eye(4), 0) == 0
    assert sel.candidate == 0 and sel.candidate_key == sel.instance_key(fmap, 0)
    assert sel.drop("a look-alike", step=0) == 0
    assert sel.candidate is None and sel.given_up == {sel.instance_key(fmap, 0)}
    assert sel.verifier is not None and sel.verifier.is_rejected(sel.instance_key(fmap, 0))
    assert sel.best(fmap, 10**6) is None and sel.pick(fmap, np.eye(4), 1) is None
    assert sel.drop("nothing to drop", step=1) is None


def test_without_a_verifier_the_candidate_test_is_delta_target() -> None:
    overlays = FloorOverlays(CFG)
    nav = Navigator(CFG, overlays, np.random.default_rng(0))
    sel = CandidateSelector(CFG, "chair", navigator=nav, overlays=overlays)
    low = floor_with_chair(confidence=CFG.verify.delta_target * 0.5)
    assert sel.verifier is None and sel.best(low, 0) is None
    assert sel.best(floor_with_chair(), 0) == 0
    with pytest.raises(InvalidInputError, match="verify needs a verifier and a candidate"):
        sel.verify()


def test_a_reachable_candidate_is_approached_then_verified() -> None:
    sel = selector(FakeVerifier(verdicts=(Verdict(False, 0.7, "a stool"),)))
    fmap = floor_with_chair()
    start = pose_from_xyz_yaw(-1.0, -1.0, 0.0, 0.0)
    with pytest.raises(InvalidInputError, match="approach needs a candidate"):
        sel.approach(start, fmap, 0)
    sel.pick(fmap, start, 0)
    decision = sel.approach(start, fmap, 1)
    assert decision.action is not None and not decision.arrived and decision.dropped is None
    goal = sel.goal
    assert goal is not None
    here = fmap.grid.cell_to_world([goal.cell_rc])[0]
    # standing at the viewing cell, facing the chair: arrived
    at = pose_from_xyz_yaw(here[0], here[1], 0.0, goal.yaw_rad)
    assert sel.approach(at, fmap, 2).arrived
    # facing away: turn toward it first
    away = pose_from_xyz_yaw(here[0], here[1], 0.0, goal.yaw_rad + math.pi)
    turn = sel.approach(away, fmap, 3)
    assert turn.action is not None and not turn.arrived
    result = sel.verify()
    assert not result.verdict.accepted and result.failures == ()


def test_a_vanished_candidate_is_given_up() -> None:
    sel = selector()
    fmap = floor_with_chair()
    sel.pick(fmap, np.eye(4), 0)
    empty = FloorMap.create((0.0, 0.0), 0.0, CFG)
    decision = sel.approach(np.eye(4), empty, 1)
    assert decision.dropped == "candidate #0 vanished from the map" and decision.for_good
    sel.forget()
    assert sel.candidate is None


def test_no_viewing_cell_on_an_unknown_map_defers_the_candidate() -> None:
    sel = selector()
    fmap = floor_with_chair()
    sel.pick(fmap, np.eye(4), 0)
    unknown = FloorMap.create((0.0, 0.0), 0.0, CFG)
    unknown.objects.integrate(
        np.array([[1.0, 1.0, 0.5]]),
        labels=["chair"],
        delta=np.array([0.9]),
        membership=np.ones((1, 1), dtype=bool),
    )
    far = pose_from_xyz_yaw(-3.0, -3.0, 0.0, 0.0)
    decision = sel.approach(far, unknown, 5)
    assert decision.dropped == "no reachable cell near candidate #0" and not decision.for_good
    assert sel.deferred == {sel.candidate_key: 5 + CFG.verify.candidate_retry_steps}
    assert sel.given_up == frozenset()


def _frame(depth_m: float) -> tuple[Observation, Detections]:
    h, w = 60, 80
    depth = np.full((h, w), depth_m, dtype=np.float32)
    pose = np.eye(4)
    obs = Observation(
        depth=depth,
        intrinsics=CameraIntrinsics.from_hfov(w, h, math.radians(79.0)),
        cam2world=pose @ cam2base_forward(0.5),
        base2world=pose,
        timestamp_s=0.0,
    )
    return obs, Detections(["chair"], [0.9], [[35, 25, 45, 35]])


def test_the_cell_under_a_detection() -> None:
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, dets = _frame(2.0)
    cell = detection_cell(obs, dets, 0, fmap.grid, min_depth_m=0.5, max_depth_m=5.0)
    assert cell is not None
    np.testing.assert_allclose(fmap.grid.cell_to_world([cell])[0], [2.0, 0.0], atol=0.1)
    obs, dets = _frame(9.0)  # beyond the valid depth
    assert detection_cell(obs, dets, 0, fmap.grid, min_depth_m=0.5, max_depth_m=5.0) is None


def test_views_go_to_the_instance_under_the_detection() -> None:
    sel = selector()
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    fmap.objects.integrate(
        np.array([[2.0, 0.0, 0.5]]),
        labels=["chair"],
        delta=np.array([0.9]),
        membership=np.ones((1, 1), dtype=bool),
    )
    obs, dets = _frame(2.0)
    assert sel.collect_views(obs, dets, fmap) == 1
    assert sel.verifier is not None
    assert sel.collect_views(obs, Detections.empty(obs.shape), fmap) == 0
    cell = detection_cell(obs, dets, 0, fmap.grid, min_depth_m=0.5, max_depth_m=5.0)
    assert cell is not None
    assert sel.instance_near(fmap.objects.instance_grid(), cell, fmap) == 0
    assert sel.instance_near(fmap.objects.instance_grid(), (0, 0), fmap) is None


def test_without_retries_a_candidate_with_no_viewing_cell_is_given_up() -> None:
    cfg = ZondaConfig().with_updates({"verify": {"candidate_retry_steps": None}})
    sel = selector(config=cfg)
    fmap = floor_with_chair()
    sel.pick(fmap, np.eye(4), 0)
    assert sel.drop("no reachable cell near candidate #0", step=3, for_good=False) == 0
    assert sel.deferred == {} and sel.given_up == {sel.instance_key(fmap, 0)}
