"""Configuration sections of decisions and actions: verification, tracking, MPPI, control,
the agent and size limits."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import (
    Field,
    model_validator,
)

from zonda._config_base import MAX_MAGNITUDE, _Section


class VerifyConfig(_Section):
    """Multi-view target verification."""

    mode: Literal["multi_view", "single_view", "none"] = Field(
        "multi_view", description="'single_view' and 'none' are the paper's ablations."
    )
    a_min: float = Field(0.001, gt=0.0, lt=1.0, description="Minimum mask area ratio of f_area.")
    k: float = Field(100.0, gt=1.0, description="Scaling coefficient K of f_area.")
    edge_penalty: float = Field(0.5, ge=0.0, le=1.0, description="f_edge for edge-touching boxes.")
    edge_margin_px: float = Field(2.0, ge=0.0, description="Box within this of the border (px).")
    near_far_split_m: float = Field(1.5, gt=0.0, description="near < split <= far (m).")
    views_per_band: int = Field(3, ge=1, description="Best views kept per distance band.")
    max_total_views: int = Field(
        256, ge=2, description="Cap over all buffers; least useful views are evicted first."
    )
    delta_target: float = Field(
        0.5, ge=0.0, le=1.0, description="Instance confidence that makes a candidate."
    )
    approach_distance_m: float = Field(
        0.6,
        gt=0.0,
        description="Distance to the mapped footprint from which the robot verifies (m): within "
        "the 1.0 m success radius, leaving room for the arrival tolerance (0.25 m) and the "
        "error of the mapped footprint.",
    )
    time_budget_s: float = Field(30.0, gt=0.0, description="Time budget of one VLM call (s).")
    fallback: Literal["reject", "accept_above"] = Field(
        "reject", description="Verdict when the verifier fails."
    )
    fallback_accept_score: float = Field(
        0.8, ge=0.0, le=1.0, description="With 'accept_above': accept at this detector score."
    )
    candidate_retry_steps: int | None = Field(
        10,
        ge=1,
        description="Not in the paper: a candidate with no reachable viewing cell is tried "
        "again this many steps later instead of being given up (steps). None: it is given up.",
    )
    approach_replan_steps: int = Field(
        10,
        ge=1,
        description="The viewing cell of a candidate is chosen again at least every this many "
        "steps of its path (steps).",
    )


class TrackingConfig(_Section):
    """Pedestrian tracking and prediction."""

    enable: bool = Field(True, description="False treats people as static depth points.")
    person_label: str = Field("person", min_length=1, description="Detector label of people.")
    gate_m: float = Field(1.0, gt=0.0, description="Association gate on Euclidean distance (m).")
    confirm_hits: int = Field(2, ge=1, description="Hits that confirm a tentative track.")
    max_unseen_s: float = Field(1.5, gt=0.0, description="Tracks unseen this long are dropped (s).")
    measurement_std_m: float = Field(0.1, gt=0.0, description="Position measurement noise (m).")
    accel_std_mps2: float = Field(
        0.5, gt=0.0, description="White-acceleration process noise (m/s^2)."
    )
    initial_velocity_std_mps: float = Field(
        1.0, gt=0.0, description="Initial velocity uncertainty of a new track (m/s)."
    )
    process_noise_model: Literal["piecewise", "continuous"] = Field(
        "piecewise",
        description=(
            "White acceleration held per step (accel_std_mps2 in m/s^2) or continuous "
            "(accel_std_mps2^2 is its spectral density, m^2/s^3)."
        ),
    )
    horizons_s: tuple[float, ...] = Field(
        (0.5, 1.0, 1.5, 2.0, 2.5, 3.0), min_length=1, description="Prediction times (s)."
    )
    inflation_m: float = Field(0.5, ge=0.0, description="Safety inflation of predictions (m).")
    person_radius_m: float = Field(0.25, ge=0.0, description="Radius of a person (m).")

    @model_validator(mode="after")
    def _check_horizons(self) -> TrackingConfig:
        hs = self.horizons_s
        if any(h < 0 or not math.isfinite(h) for h in hs) or list(hs) != sorted(hs):
            raise ValueError("horizons_s must be finite, >= 0 and increasing")
        return self


class MPPIConfig(_Section):
    """The MPPI local planner (the continuous controller)."""

    num_samples: int = Field(1000, ge=1, description="K sampled control sequences.")
    horizon_steps: int = Field(30, ge=1, description="T steps per rollout.")
    dt_s: float = Field(0.1, gt=0.0, description="Rollout step (s).")
    temperature: float = Field(0.1, gt=0.0, description="MPPI temperature lambda.")
    noise_std: tuple[float, float] = Field(
        (0.3, 0.8), description="Sampling noise std of (v m/s, w rad/s)."
    )
    v_limits_mps: tuple[float, float] = Field((0.0, 0.8), description="Forward speed limits.")
    w_limits_radps: tuple[float, float] = Field((-1.5, 1.5), description="Yaw rate limits.")
    w_path: float = Field(2.0, ge=0.0, description="Weight of distance to the path.")
    w_progress: float = Field(1.0, ge=0.0, description="Weight of progress along the path.")
    w_goal: float = Field(
        5.0, ge=0.0, description="Weight of the mean distance to the goal once it is in reach."
    )
    w_obstacle: float = Field(10.0, ge=0.0, description="Weight of static obstacle proximity.")
    w_collision: float = Field(
        1000.0,
        ge=0.0,
        description="Penalty of a rollout entering an obstacle or touching a person.",
    )
    w_pedestrian: float = Field(50.0, ge=0.0, description="Weight of pedestrian proximity.")
    w_effort: float = Field(0.05, ge=0.0, description="Weight of control effort.")
    w_smooth: float = Field(0.2, ge=0.0, description="Weight of control change between steps.")
    obstacle_margin_m: float = Field(
        0.3, ge=0.0, description="Obstacle cost starts this far beyond the robot radius (m)."
    )
    pedestrian_safety_m: float = Field(
        0.5, ge=0.0, description="Safety inflation around predicted people (m)."
    )
    pedestrian_radius_m: float = Field(
        0.25, ge=0.0, description="Person radius; closer than it plus the robot's is contact (m)."
    )
    gamma: float = Field(
        0.1, ge=0.0, description="Weight of MPPI's control cost gamma * lambda * u^T Sigma^-1 eps."
    )
    goal_tolerance_m: float = Field(
        0.2, gt=0.0, description="Within this distance of the path's end the command is a stop (m)."
    )
    lookahead_m: float = Field(
        1.0, ge=0.0, description="Path window beyond the horizon's reach; turn-in-place target (m)."
    )
    path_spacing_m: float = Field(
        0.1, gt=0.0, description="Resampling step of the path for distance and progress (m)."
    )
    w_heading: float = Field(
        2.0, ge=0.0, description="Weight of facing away from the look-ahead point (when active)."
    )
    heading_activation_rad: float = Field(
        math.pi / 4.0,
        ge=0.0,
        description="The heading cost is active while the robot faces farther than this away.",
    )

    backend: Literal["numpy", "numba", "auto"] = Field(
        "numpy",
        description="Rollout and cost backend: 'numpy', or 'numba' (optional extra 'fast'), one "
        "compiled pass per sample with the same cost terms, equal to the NumPy costs up to float32 "
        "rounding but not bit for bit, so commands can differ; 'auto' takes numba when installed.",
    )

    max_rollout_states: int = Field(
        4_000_000,
        ge=1,
        description="Size limit: largest num_samples * (horizon_steps + 1), the rollout states "
        "held per call (about 70 bytes each).",
    )
    max_path_field_values: int = Field(
        20_000_000,
        ge=1,
        description="Size limit: largest path-cost field, (cells per side of the robot-centred "
        "grid)^2 * (path points within reach), 4 bytes each; the side is "
        "2 * (v_max * dt_s * horizon_steps + 2 * path_spacing_m) / path_spacing_m.",
    )
    max_path_points: int = Field(
        1_000_000,
        ge=1,
        description="Size limit: largest number of points a path given to the controller "
        "resamples to (its length / path_spacing_m plus its vertices).",
    )

    @model_validator(mode="after")
    def _check_limits(self) -> MPPIConfig:
        for name in ("v_limits_mps", "w_limits_radps"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name} must be (low, high) with low <= high")
        if min(self.noise_std) < 0:
            raise ValueError("noise_std must be >= 0")
        for name, value in self:
            items = value if isinstance(value, tuple) else (value,)
            if isinstance(value, float | tuple) and max(abs(v) for v in items) > MAX_MAGNITUDE:
                raise ValueError(
                    f"{name} must have a magnitude of at most {MAX_MAGNITUDE:g}, got {value!r}"
                )
        states = self.num_samples * (self.horizon_steps + 1)
        if states > self.max_rollout_states:
            raise ValueError(
                f"num_samples * (horizon_steps + 1) = {states} exceeds the size limit "
                f"max_rollout_states = {self.max_rollout_states}: lower num_samples or "
                "horizon_steps, or raise max_rollout_states"
            )
        spacing = self.path_spacing_m
        v_max = max(abs(self.v_limits_mps[0]), abs(self.v_limits_mps[1]))
        horizon_m = v_max * self.dt_s * self.horizon_steps
        side = 2.0 * (horizon_m + 2.0 * spacing) / spacing + 1.0
        reach_points = (horizon_m + self.lookahead_m) / spacing + 2.0
        values = side * side * reach_points
        if not values <= self.max_path_field_values:
            raise ValueError(
                f"the path-cost field would hold about {values:.3g} values (a grid of "
                f"{side:.3g} cells per side times {reach_points:.3g} path points) and exceed "
                f"the size limit max_path_field_values = {self.max_path_field_values}: raise "
                "path_spacing_m, shorten the horizon, or raise max_path_field_values"
            )
        return self


class ControlConfig(_Section):
    """Paths and actions."""

    action_space: Literal["discrete", "continuous"] = Field(
        "discrete", description="Discrete Habitat actions or MPPI velocity commands."
    )
    forward_m: float = Field(0.25, gt=0.0, description="MOVE_FORWARD distance (m).")
    turn_rad: float = Field(math.pi / 6.0, gt=0.0, description="TURN_LEFT/RIGHT angle (rad).")
    heading_tolerance_rad: float = Field(
        math.radians(15.0), gt=0.0, description="Turn until the heading error is below this."
    )
    lookahead_m: float = Field(0.5, gt=0.0, description="Look-ahead distance on the path (m).")
    keep_course_m: float = Field(
        0.2,
        ge=0.0,
        description="Not in the paper: a discrete forward step replaces a small correcting turn "
        "when it ends within this distance of the path, further along it, with the footprint "
        "clear (0 disables; off on the stairs). Cuts the turn-step zig-zag of 30-degree turns.",
    )
    astar_backend: Literal["scipy", "numba", "numpy", "auto"] = Field(
        "scipy",
        description="A* backend of the agent and the cross-floor planner (zonda.control.astar). "
        "The backends find equally short paths but may break ties differently, so the default "
        "keeps episodes identical whether or not the optional numba (extra 'fast') is "
        "installed; 'auto' takes numba when present (faster on large grids); 'numpy' is the "
        "vectorised wavefront (no numba, about 12 bytes per cell, for large grids).",
    )
    stuck_threshold_m: float = Field(
        0.05, ge=0.0, description="A forward step that moved less is a stuck step (m)."
    )
    stuck_person_m: float = Field(
        1.0,
        ge=0.0,
        description="A stuck step does not mark the cell ahead as an obstacle when a confirmed "
        "person is this close to it (m).",
    )
    stuck_recover_streak: int = Field(
        2,
        ge=1,
        description="From this many stuck forward steps in a row, the robot turns once in place "
        "(random side) before the next plan (steps).",
    )
    goal_tolerance_m: float = Field(
        0.2, ge=0.0, description="Discrete actions: STOP when the path's end is this close (m)."
    )
    stuck_marks: bool = Field(
        True,
        description="Not in the paper: a stuck forward step marks the cell ahead as blocked "
        "for planning (and, while crossing floors, for the crossing's paths). False: no mark; "
        "stuck steps still count toward agent.max_stuck_replans and the recovery turns.",
    )
    keep_course_heading_rad: float = Field(
        math.radians(45.0),
        gt=0.0,
        description="keep_course_m applies only while the look-ahead point is within this "
        "angle of the heading (rad).",
    )
    keep_course_clearance_m: float = Field(
        0.05,
        ge=0.0,
        description="keep_course_m needs the footprint at the step's end, grown by this, free "
        "of obstacles, stuck marks and people (m).",
    )
    path_keep_steps: int = Field(
        15,
        ge=1,
        description="A kept path is re-planned once this old (steps).",
    )
    path_keep_m: float = Field(
        0.5,
        ge=0.0,
        description="A kept path is re-planned once the robot is farther than this from it (m).",
    )
    pose_jump_steps: float = Field(
        4.0,
        ge=0.0,
        description="A pose that moved more than this many forward_m plus pose_jump_m in one "
        "step jumped (relocalised): the plans are dropped (forward steps).",
    )
    pose_jump_m: float = Field(
        0.5, ge=0.0, description="See pose_jump_steps: the distance added (m)."
    )
    mppi: MPPIConfig = Field(default_factory=MPPIConfig)


class AgentConfig(_Section):
    """The agent's mode logic."""

    initial_spin_turns: int = Field(12, ge=0, description="Turns of the initial 360-degree spin.")
    max_steps: int = Field(500, ge=1, description="Step budget of an episode.")
    max_wait_steps: int = Field(10, ge=0, description="Steps to wait when people block every path.")
    yield_horizon_s: float = Field(
        8.0,
        ge=0.0,
        description="Not in the paper: a moving, confirmed track whose straight-line path "
        "passes closer than the clearance (robot radius + person radius + tracking inflation) "
        "within this time makes the robot step out of its way first, from any mode but VERIFY "
        "and the stairs; the threat is remembered until that time even when the person leaves "
        "the camera's view. 0 disables it. The 3 s prediction layer alone reacts too late for "
        "a person walking at a robot that turns in place.",
    )
    yield_min_speed_mps: float = Field(
        0.2,
        ge=0.0,
        description="Tracks slower than this are standing people and never make the robot "
        "yield (m/s).",
    )
    yield_heading_spread_rad: float = Field(
        0.2,
        ge=0.0,
        description="Heading uncertainty of a walking person's straight-line path: the swath "
        "the robot yields from widens by this times the distance walked (rad).",
    )
    yield_reach_m: float = Field(
        3.0,
        gt=0.0,
        description="The robot steps aside to the nearest reachable cell outside every swath "
        "within this distance (m).",
    )
    max_stuck_replans: int = Field(
        40, ge=0, description="Stuck recoveries before the agent gives up."
    )
    explore_replan_steps: int = Field(
        5,
        ge=1,
        description="Re-run the exploration planner at least every this many steps (sooner "
        "when the goal is reached or its path breaks).",
    )
    planning_margin_m: float = Field(
        0.1,
        ge=0.0,
        description="Added to the robot radius when eroding obstacles for planning: half a "
        "0.1 m cell plus clearance for 30-degree discrete turns (m).",
    )
    frontier_rechecks: int = Field(
        2,
        ge=0,
        description="Times per floor the exploration planner's memory (reached and unreachable "
        "goals) is cleared to re-check skipped frontiers before the floor counts as explored.",
    )
    tight_planning: bool = Field(
        True,
        description="Not in the paper: when no frontier or path exists with planning_margin_m, "
        "plan with the robot radius alone for tight_planning_steps steps. False: never.",
    )
    tight_planning_steps: int = Field(
        30,
        ge=1,
        description="Steps of planning with the robot radius alone (see tight_planning).",
    )
    stairwell_seen_m: float = Field(
        0.5,
        ge=0.0,
        description="Not in the paper: for exploration, unknown cells this close to "
        "stair-labelled cells (confidence >= floors.delta_stair_grow) count as seen. A flight "
        "rises out of the floor map's height band, so the unknown beyond its mapped part is a "
        "frontier no view from this floor resolves; chasing it walks the robot up and down the "
        "stairs and keeps the floor from ever counting as explored. Once a floor has no other "
        "frontier left, the margin is dropped for the rest of its search (a door beside the top "
        "of a flight lies within it, see drop_stairwell_margin). 0 turns this off.",
    )
    drop_stairwell_margin: bool = Field(
        True,
        description="Not in the paper: once a floor has no other frontier left, the "
        "stairwell_seen_m margin is dropped for the rest of its search. False: it is kept.",
    )
    explore_retries: int = Field(
        6,
        ge=1,
        description="Exploration plans tried in one step: a goal the navigator finds no path "
        "to is marked unreachable and the planner asked again; after this many the robot turns "
        "in place.",
    )
    arrive_m: float = Field(
        0.25,
        gt=0.0,
        description="A viewing cell (of a candidate or of stair evidence) is reached within "
        "the larger of this and arrive_cells map cells (m).",
    )
    arrive_cells: float = Field(
        2.5, ge=0.0, description="See arrive_m: the same radius in map cells (cells)."
    )
    yield_memory_s: float = Field(
        1.0,
        ge=0.0,
        description="A threat (see yield_horizon_s) is remembered this long past its time of "
        "closest approach (s).",
    )
    stair_look_inspect_m: float = Field(
        2.0,
        ge=0.0,
        description="After a look at stair evidence, the evidence within floors.stair_look_m "
        "plus this of the viewing cell counts as inspected (m).",
    )
    level_check: bool = Field(
        True,
        description="Not in the paper: outside a crossing, a robot whose height stays "
        "floors.floor_change_m + floors.floor_match_tolerance_m from its map's base, steady "
        "over level_places places, switches to the floor at that height (re-activated or "
        "new). False: floors change only by crossing.",
    )
    level_places: int = Field(
        4,
        ge=1,
        description="Places the height must be steady over for level_check; a place counts "
        "once the robot is half a control.forward_m from the last one (places).",
    )
    level_steady_m: float = Field(
        0.05,
        ge=0.0,
        description="For level_check: the largest spread of the heights over those places, "
        "and of the current height from the last of them, that counts as steady (m).",
    )


class LimitsConfig(_Section):
    """Size limits: requests past them are refused with an error that names the limit."""

    max_grid_cells: int = Field(
        4_000_000,
        ge=1,
        description="Largest floor-map grid, rows * columns (a floor map holds about 150 "
        "bytes per cell before any observation: 4,000,000 cells, e.g. 200 m x 200 m at 0.1 m, "
        "are about 600 MB).",
    )
