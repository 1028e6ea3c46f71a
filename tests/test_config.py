"""Configuration: DESIGN.md defaults, file round trips, unknown keys and invalid values."""

from __future__ import annotations

import json
import math

import pytest

from zonda import InvalidInputError, ZondaConfig
from zonda.config import MPPIConfig, TrackingConfig, dumps_toml


def test_defaults_equal_design_numbers():
    c = ZondaConfig()
    # 2. conventions and 4.1-4.3 maps
    assert c.maps.resolution_m == 0.1 and c.maps.voxel_size_m == 0.1 and c.maps.extent_m == 64.0
    assert c.maps.fov_full_rho == 0.5 and c.maps.fov_edge_factor == 0.3
    assert c.maps.dist_full_m == (0.5, 3.5) and c.maps.dist_zero_m == (0.2, 5.0)
    assert c.maps.instance_min_confidence == 0.1 and c.maps.instance_match_radius_m == 0.5
    assert c.maps.semantic_alpha == 0.9 and c.maps.height_band_m == (-1.5, 2.6)
    assert c.robot.radius_m == 0.18 and c.robot.max_step_m == 0.2
    assert c.robot.overhead_gap_m == pytest.approx(0.98)
    # 4.4 exploration
    e = c.exploration
    assert e.strategy == "blocks" and e.frontier_max_extent_m == 1.0
    assert e.block_eps_m == 2.0 and e.block_min_samples == 1 and e.frontier_value_radius_m == 0.5
    assert (e.w1, e.w2_per_m, e.r_sem, e.tau_sem) == (1.0, 0.05, 0.5, 0.6)
    # 4.5 control
    assert c.control.forward_m == 0.25 and c.control.turn_rad == pytest.approx(math.pi / 6)
    assert c.control.heading_tolerance_rad == pytest.approx(math.radians(15))
    assert c.control.stuck_threshold_m == 0.05
    m = c.control.mppi
    assert (m.num_samples, m.horizon_steps, m.dt_s) == (1000, 30, 0.1)
    # 4.6 floors
    assert c.floors.enable_cross_floor and c.floors.delta_stair == 0.5
    assert c.floors.stair_label == "stairs" and c.floors.panorama_turns == 12
    # 4.7 verify
    v = c.verify
    assert (v.a_min, v.k, v.edge_penalty, v.edge_margin_px) == (0.001, 100.0, 0.5, 2.0)
    assert v.near_far_split_m == 1.5 and v.delta_target == 0.5 and v.approach_distance_m == 0.6
    assert v.mode == "multi_view" and v.fallback == "reject"
    # 4.8 tracking
    t = c.tracking
    assert t.gate_m == 1.0 and t.confirm_hits == 2 and t.max_unseen_s == 1.5
    assert t.horizons_s == (0.5, 1.0, 1.5, 2.0, 2.5, 3.0) and t.inflation_m == 0.5
    # 6 episodes
    assert c.agent.max_steps == 500


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_file_round_trip_is_lossless(tmp_path, suffix):
    cfg = ZondaConfig().with_updates(
        {
            "tracking": {"gate_m": 1.25, "horizons_s": [0.5, 1.0]},
            "exploration": {"strategy": "nearest"},
            "control": {"mppi": {"num_samples": 64}, "action_space": "continuous"},
            "verify": {"mode": "single_view"},
        }
    )
    path = cfg.to_file(tmp_path / f"cfg{suffix}")
    back = ZondaConfig.from_file(path)
    assert back == cfg
    assert back.control.mppi.num_samples == 64 and back.tracking.horizons_s == (0.5, 1.0)
    assert ZondaConfig.from_file(ZondaConfig().to_file(tmp_path / f"d{suffix}")) == ZondaConfig()


def test_partial_files_take_defaults(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[tracking]\ngate_m = 2.0\n")
    cfg = ZondaConfig.from_file(p)
    assert cfg.tracking.gate_m == 2.0 and cfg.maps == ZondaConfig().maps


def test_unknown_keys_are_rejected(tmp_path):
    with pytest.raises(InvalidInputError, match=r"tracking.gate: Extra inputs are not permitted"):
        ZondaConfig.from_dict({"tracking": {"gate": 1.0}})
    with pytest.raises(InvalidInputError, match=r"colour: Extra inputs"):
        ZondaConfig(colour="red")  # type: ignore[call-arg]
    p = tmp_path / "c.json"
    p.write_text(json.dumps({"mapz": {}}))
    with pytest.raises(InvalidInputError, match="mapz"):
        ZondaConfig.from_file(p)


@pytest.mark.parametrize(
    ("updates", "match"),
    [
        ({"tracking": {"gate_m": -1.0}}, r"tracking.gate_m: Input should be greater than 0"),
        (
            {"exploration": {"strategy": "random"}},
            r"exploration.strategy: Input should be 'blocks' or 'nearest'",
        ),
        ({"verify": {"mode": "two"}}, r"verify.mode"),
        ({"maps": {"min_depth_m": 6.0}}, r"max_depth_m must be greater than min_depth_m"),
        ({"maps": {"dist_full_m": [0.1, 3.0]}}, r"dist_zero_m\[0\] <= dist_full_m\[0\]"),
        ({"maps": {"height_band_m": [1.0, -1.0]}}, r"height_band_m must be"),
        ({"floors": {"delta_stair_grow": 0.6}}, r"delta_stair_grow must be at most delta_stair"),
        (
            {"tracking": {"horizons_s": [1.0, 0.5]}},
            r"horizons_s must be finite, >= 0 and increasing",
        ),
        ({"control": {"mppi": {"v_limits_mps": [1.0, 0.0]}}}, r"v_limits_mps must be"),
        ({"control": {"mppi": {"noise_std": [-1.0, 0.0]}}}, r"noise_std must be >= 0"),
        ({"control": {"mppi": {"num_samples": 0}}}, r"control.mppi.num_samples"),
    ],
)
def test_invalid_values_name_the_field(updates, match):
    with pytest.raises(InvalidInputError, match=match):
        ZondaConfig().with_updates(updates)


def test_sections_validate_on_direct_construction_and_are_frozen():
    with pytest.raises(InvalidInputError, match=r"gate_m: Input should be greater than 0"):
        TrackingConfig(gate_m=0.0)
    cfg = MPPIConfig()
    with pytest.raises(Exception, match="frozen"):
        cfg.num_samples = 3  # type: ignore[misc]


def test_file_errors(tmp_path):
    with pytest.raises(
        InvalidInputError, match=r"path must end in '.json' or '.toml', got 'c.yaml'"
    ):
        ZondaConfig().to_file(tmp_path / "c.yaml")
    bad = tmp_path / "c.yaml"
    bad.write_text("x: 1")
    with pytest.raises(InvalidInputError, match="path must end in"):
        ZondaConfig.from_file(bad)
    broken = tmp_path / "c.json"
    broken.write_text("{")
    with pytest.raises(InvalidInputError, match="could not parse"):
        ZondaConfig.from_file(broken)
    with pytest.raises(FileNotFoundError):
        ZondaConfig.from_file(tmp_path / "missing.toml")
    with pytest.raises(InvalidInputError, match="configuration must be a mapping, got list"):
        ZondaConfig.from_dict([1, 2])  # type: ignore[arg-type]


def test_toml_writer_handles_special_floats_and_nesting():
    text = dumps_toml({"a": 1, "b": {"c": float("inf"), "d": {"e": "x", "f": [True, 0.5]}}})
    assert "[b]\nc = inf" in text and "[b.d]" in text and 'e = "x"' in text
    with pytest.raises(InvalidInputError, match="cannot write a value of type"):
        dumps_toml({"a": object()})


def test_optional_values_round_trip_and_a_none_toml_cannot_hold_is_refused(tmp_path):
    cfg = ZondaConfig().with_updates({"floors": {"explore_budget_steps": 200}})
    assert ZondaConfig.from_file(cfg.to_file(tmp_path / "a.toml")) == cfg
    off = ZondaConfig().with_updates({"floors": {"explore_budget_steps": None}})
    # TOML has no null: the key would load as its default (150), so writing it is refused
    with pytest.raises(InvalidInputError, match=r"None value .* '\.json' file"):
        off.to_file(tmp_path / "b.toml")
    back = ZondaConfig.from_file(off.to_file(tmp_path / "b.json"))
    assert back == off and back.floors.explore_budget_steps is None
    assert "explore_budget_steps" not in dumps_toml(off.to_dict())  # None keys are left out
