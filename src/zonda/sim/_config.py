"""Configuration of the built-in simulator (not part of [`ZondaConfig`][zonda.config.ZondaConfig]).

Two frozen pydantic models: [`SimConfig`][zonda.sim.SimConfig] (sensor, robot, physics, pedestrians,
episode
budget) and [`PerceptionConfig`][zonda.sim.PerceptionConfig] (the error models of the simulated
detector, embedder,
verifier and floor reasoner). The defaults are documented in ``docs/guide/simulator.md``;
they are chosen so that the benchmark does not flatter the agent.

Examples
--------
>>> SimConfig().width, SimConfig().hfov_deg, PerceptionConfig().verifier_false_accept_far
(320, 79.0, 0.4)
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from zonda.config import _Section

__all__ = ["PerceptionConfig", "SimConfig"]


class SimConfig(_Section):
    """Sensor, robot, physics and episode settings of [`SimEnv`][zonda.sim.SimEnv]."""

    width: int = Field(320, ge=8, le=4096, description="Image width (px).")
    height: int = Field(240, ge=8, le=4096, description="Image height (px).")
    hfov_deg: float = Field(79.0, gt=1.0, lt=179.0, description="Horizontal field of view (deg).")
    camera_height_m: float = Field(0.88, gt=0.0, description="Camera height above the floor (m).")
    min_depth_m: float = Field(0.5, ge=0.0, description="Smaller depths are returned as 0 (m).")
    max_depth_m: float = Field(5.0, gt=0.0, description="Larger depths are returned as 0 (m).")
    robot_radius_m: float = Field(0.18, gt=0.0, description="Robot cylinder radius (m).")
    robot_height_m: float = Field(
        0.98, gt=0.0, description="Headroom the robot needs above the floor (m)."
    )
    max_step_m: float = Field(0.2, gt=0.0, description="Largest step height that is climbed (m).")
    forward_m: float = Field(0.25, gt=0.0, description="MOVE_FORWARD distance (m).")
    turn_deg: float = Field(30.0, gt=0.0, description="TURN_LEFT / TURN_RIGHT angle (deg).")
    action_duration_s: float = Field(
        0.5, gt=0.0, description="Simulated time of one discrete action (pedestrians move)."
    )
    velocity_dt_s: float = Field(0.1, gt=0.0, description="Integration step of VelocityCommand.")
    max_speed_mps: float = Field(1.0, gt=0.0, description="VelocityCommand speed clip (m/s).")
    max_yaw_rate_radps: float = Field(
        2.0, gt=0.0, description="VelocityCommand yaw-rate clip (rad/s)."
    )
    allow_sliding: bool = Field(
        True,
        description="A blocked sub-step slides along the free axis (as Habitat's allow_sliding).",
    )
    collision_substep_m: float = Field(
        0.05, gt=0.0, description="Motion is checked for collisions at this spacing (m)."
    )
    max_steps: int = Field(500, ge=1, description="Step budget of an episode.")
    success_distance_m: float = Field(
        1.0, gt=0.0, description="STOP within this of a target footprint succeeds (m)."
    )
    pedestrian_speed_mps: float = Field(0.5, gt=0.0, description="Walking speed of people.")
    pedestrian_radius_m: float = Field(0.25, gt=0.0, description="Radius of a person (m).")
    pedestrian_height_m: float = Field(1.7, gt=0.0, description="Height of a person (m).")
    pedestrian_spawn_m: tuple[float, float] = Field(
        (3.0, 5.0), description="People spawn this far from the robot (m, min and max)."
    )
    pedestrian_on_arrival: Literal["stand", "vanish"] = Field(
        "stand", description="What a pedestrian does at the end of its path."
    )
    crowd_spawn_min_m: float = Field(
        2.0, ge=0.0, description="Crowd episodes: nobody starts closer than this to the robot (m)."
    )
    crowd_stand_share: float = Field(
        0.25, ge=0.0, le=1.0, description="Crowd episodes: share of people who stand all along."
    )
    crowd_group_share: float = Field(
        0.4, ge=0.0, le=1.0, description="Crowd episodes: share of walkers who walk in a group."
    )
    crowd_stairs_share: float = Field(
        0.3,
        ge=0.0,
        le=1.0,
        description="Crowd episodes: share of walks that end on another floor (via the stairs).",
    )
    crowd_crossing_share: float = Field(
        0.25,
        ge=0.0,
        le=1.0,
        description="Crowd episodes: share of walks routed through the robot's start area.",
    )
    crowd_dwell_s: tuple[float, float] = Field(
        (1.0, 8.0), description="Crowd episodes: a walker pauses this long between walks (s)."
    )
    crowd_yield_m: float = Field(
        0.9,
        ge=0.0,
        description="Crowd episodes: a walker waits rather than come closer than this to the "
        "robot (m); 0: people never react to the robot.",
    )
    crowd_group_gap_m: float = Field(
        0.6, gt=0.0, description="Crowd episodes: spacing of group members (m)."
    )
    walk_speed_log_mean: float = Field(
        -0.2242,
        description="Log of a walker's preferred speed: mean (log m/s; ETH/UCY fit).",
    )
    walk_speed_log_std: float = Field(
        0.4034, ge=0.0, description="Log of a walker's preferred speed: std (ETH/UCY fit)."
    )
    walk_speed_ar: float = Field(
        0.9168,
        ge=0.0,
        lt=1.0,
        description="Per-step (0.4 s) AR(1) coefficient of the relative speed (ETH/UCY fit).",
    )
    walk_speed_noise: float = Field(
        0.1267,
        ge=0.0,
        description="Per-step (0.4 s) innovation std of the relative speed (ETH/UCY fit).",
    )
    walk_heading_noise_rad: float = Field(
        0.1209,
        ge=0.0,
        description="Per-step (0.4 s) std of the heading change while walking (rad; ETH/UCY fit).",
    )
    stuck_window_steps: int = Field(
        50, ge=1, description="Window of the 'stuck' failure test (steps)."
    )
    stuck_radius_m: float = Field(
        0.5, ge=0.0, description="Moving less than this within the window is 'stuck' (m)."
    )

    @model_validator(mode="after")
    def _check(self) -> SimConfig:
        if self.min_depth_m >= self.max_depth_m:
            raise ValueError("min_depth_m must be < max_depth_m")
        lo, hi = self.pedestrian_spawn_m
        if not 0.0 <= lo <= hi:
            raise ValueError("pedestrian_spawn_m must be (low, high) with 0 <= low <= high")
        lo, hi = self.crowd_dwell_s
        if not 0.0 <= lo <= hi:
            raise ValueError("crowd_dwell_s must be (low, high) with 0 <= low <= high")
        return self


def _rate(default: float, text: str) -> Any:
    return Field(default, ge=0.0, le=1.0, description=text)


class PerceptionConfig(_Section):
    """Error models of the simulated perception (every rate is a probability).

    Defaults: look-alike false positive on 30 % of the frames in which a
    distractor is visible with scores uniform in [0.4, 0.8]; miss rate 20 % up to 3 m rising
    linearly to 60 % at 5 m; verifier false accept 40 % for far views only, 15 % for near views
    only, 5 % for a near and a far view together, false reject 5 %; floor reasoner wrong 10 %.
    """

    miss_rate_near: float = _rate(0.2, "Miss probability up to miss_near_m.")
    miss_rate_far: float = _rate(0.6, "Miss probability at miss_far_m and beyond.")
    miss_near_m: float = Field(3.0, gt=0.0, description="Distance of miss_rate_near (m).")
    miss_far_m: float = Field(5.0, gt=0.0, description="Distance of miss_rate_far (m).")
    full_visibility: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="Visible share of an object above which occlusion does not hurt.",
    )
    min_area_ratio: float = Field(
        0.0005, ge=0.0, lt=1.0, description="Smaller masks (share of the image) are never seen."
    )
    score_max: float = Field(0.95, gt=0.0, le=1.0, description="Score of a close, visible object.")
    score_min: float = Field(0.3, ge=0.0, le=1.0, description="Score at max distance.")
    score_noise_std: float = Field(0.05, ge=0.0, description="Gaussian noise on scores.")
    lookalike_rate: float = _rate(0.3, "False positive per frame with a distractor visible.")
    lookalike_score: tuple[float, float] = Field(
        (0.4, 0.8), description="Uniform score range of look-alike false positives."
    )
    embed_dim: int = Field(64, ge=4, description="Dimension of the simulated embeddings.")
    embed_noise_std: float = Field(0.1, ge=0.0, description="Noise of image embeddings.")
    embed_object_weight: float = Field(
        1.0, ge=0.0, description="Weight of a fully visible object class in image vectors."
    )
    verifier_false_accept_far: float = _rate(0.4, "False accept with far views only.")
    verifier_false_accept_near: float = _rate(0.15, "False accept with near views only.")
    verifier_false_accept_near_far: float = _rate(0.05, "False accept with near and far views.")
    verifier_false_reject: float = _rate(0.05, "False reject of a true target.")
    near_far_split_m: float = Field(1.5, gt=0.0, description="near < split <= far (m).")
    mask_model: Literal["exact", "box"] = Field(
        "exact",
        description="'exact' instance masks, or 'box': the filled box, as a detector without a "
        "segmenter gives.",
    )
    score_model: Literal["linear", "open_vocab"] = Field(
        "linear",
        description="'linear': scores fall from score_max to score_min with distance; "
        "'open_vocab': low Beta-distributed scores of an open-vocabulary detector.",
    )
    open_vocab_score_near: float = Field(
        0.45, gt=0.0, lt=1.0, description="'open_vocab': mean score of a close, visible object."
    )
    open_vocab_score_far: float = Field(
        0.2, gt=0.0, lt=1.0, description="'open_vocab': mean score at miss_far_m."
    )
    open_vocab_lookalike_score: float = Field(
        0.3, gt=0.0, lt=1.0, description="'open_vocab': mean score of a look-alike false positive."
    )
    open_vocab_concentration: float = Field(
        20.0, gt=0.0, description="'open_vocab': Beta concentration (a + b) of every score."
    )
    wrong_class_rate: float = _rate(
        0.0,
        "Per frame and object with a look-alike class among the asked labels: the box is "
        "reported under the look-alike's label instead of its own.",
    )
    verifier_model: Literal["bands", "views"] = Field(
        "bands",
        description="'bands': error rates by the distance bands of the views; 'views': errors "
        "from each view's distance, visible share and image-edge contact (ViewVerifier).",
    )
    view_clear_m: float = Field(
        1.0, gt=0.0, description="'views': a view this close or closer is fully clear (m)."
    )
    view_far_clarity: float = _rate(0.3, "'views': clarity of a view at miss_far_m and beyond.")
    view_edge_clarity: float = _rate(0.6, "'views': clarity factor of a view touching the edge.")
    view_reveal_max: float = _rate(
        0.9, "'views': chance that a fully clear view shows a look-alike is not the target."
    )
    view_fool_max: float = _rate(
        0.6, "'views': chance a look-alike is accepted when no view shows the difference."
    )
    view_unrelated_accept: float = _rate(
        0.02, "'views': acceptance of an object that is not the target nor a look-alike."
    )
    view_reject_clear: float = _rate(0.03, "'views': false reject of a target in a clear view.")
    view_reject_unclear: float = _rate(
        0.4, "'views': false reject of a target in a view of clarity 0."
    )
    floor_error_rate: float = _rate(0.1, "Probability the floor reasoner answers wrongly.")
    room_prior_error_rate: float = _rate(0.0, "Probability the room prior names a wrong room.")

    @model_validator(mode="after")
    def _check(self) -> PerceptionConfig:
        if self.miss_near_m >= self.miss_far_m:
            raise ValueError("miss_near_m must be < miss_far_m")
        lo, hi = self.lookalike_score
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError("lookalike_score must be (low, high) with 0 <= low <= high <= 1")
        if self.score_min > self.score_max:
            raise ValueError("score_min must be <= score_max")
        if self.open_vocab_score_far > self.open_vocab_score_near:
            raise ValueError("open_vocab_score_far must be <= open_vocab_score_near")
        return self
