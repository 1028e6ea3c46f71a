"""Habitat adapter: frames, GPS/compass, depth forms and action mapping.

Habitat's sensors are re-implemented here from habitat-lab's definitions (EpisodicGPSSensor,
EpisodicCompassSensor, HabitatSimDepthSensor) with SciPy rotations, as an independent reference
for the conversions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from zonda.adapters.habitat import (
    HABITAT_ACTION_NAMES,
    HABITAT_TO_ZONDA,
    HabitatSensorSpec,
    action_from_habitat,
    action_to_habitat,
    agent_state_to_poses,
    depth_to_metric,
    gps_compass_to_base2world,
    habitat_pose_to_zonda,
    objectgoal_label,
    observation_from_habitat,
    quaternion_to_matrix,
)
from zonda.errors import InvalidInputError
from zonda.geometry import (
    backproject_depth,
    cam2base_forward,
    invert_pose,
    transform_points,
    yaw_of,
)
from zonda.types import DiscreteAction, VelocityCommand

# ---------------------------------------------------------------------------------------------
# Habitat's own sensor definitions, re-implemented (y up, agent looks along -z)
# ---------------------------------------------------------------------------------------------


def habitat_yaw_quat(yaw_rad: float) -> np.ndarray:
    """xyzw quaternion of a rotation about Habitat's +y (up) axis (positive turns left)."""
    return Rotation.from_rotvec([0.0, yaw_rad, 0.0]).as_quat()


def habitat_gps(position, start_position, start_quat, dims=2):
    p = Rotation.from_quat(start_quat).inv().apply(np.asarray(position) - start_position)
    return np.array([-p[2], p[0]]) if dims == 2 else p


def habitat_compass(agent_quat, start_quat):
    q = Rotation.from_quat(agent_quat).inv() * Rotation.from_quat(start_quat)
    heading = q.apply([0.0, 0.0, -1.0])
    return np.array([math.atan2(heading[0], -heading[2])])


def habitat_depth(metric, min_d, max_d, normalize):
    out = np.clip(metric, min_d, max_d)[:, :, None]
    return (out - min_d) / (max_d - min_d) if normalize else out


# ---------------------------------------------------------------------------------------------
# Frames
# ---------------------------------------------------------------------------------------------


def test_axis_map_is_a_rotation_taking_habitat_axes_to_zonda_axes():
    rot = HABITAT_TO_ZONDA[:3, :3]
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.linalg.det(rot) == pytest.approx(1.0)
    assert rot @ np.array([0.0, 0.0, -1.0]) == pytest.approx([1.0, 0.0, 0.0])  # forward
    assert rot @ np.array([-1.0, 0.0, 0.0]) == pytest.approx([0.0, 1.0, 0.0])  # left
    assert rot @ np.array([0.0, 1.0, 0.0]) == pytest.approx([0.0, 0.0, 1.0])  # up


def test_default_camera_matches_the_forward_camera_of_geometry():
    assert np.allclose(HabitatSensorSpec().cam2base(), cam2base_forward(0.88))


@pytest.mark.parametrize("pitch", [-0.5, -0.1, 0.2, 0.6])
def test_habitat_pitch_up_is_zonda_pitch_down_negated(pitch):
    spec = HabitatSensorSpec(pitch_rad=pitch, position_m=(0.0, 1.25, 0.0))
    assert np.allclose(spec.cam2base(), cam2base_forward(1.25, -pitch))


def test_sensor_offset_in_agent_frame_becomes_forward_left_up():
    spec = HabitatSensorSpec(position_m=(0.1, 0.9, -0.2))  # 0.1 right, 0.2 forward
    assert spec.cam2base()[:3, 3] == pytest.approx([0.2, -0.1, 0.9])


def test_agent_state_with_known_pose_gives_expected_cam2world():
    # Habitat: 1 m right (x), 0.2 m up (y), 3 m ahead (-z) of the origin, turned 90 deg left.
    base2world, cam2world = agent_state_to_poses(
        [1.0, 0.2, -3.0], habitat_yaw_quat(math.pi / 2), spec=HabitatSensorSpec()
    )
    assert base2world[:3, 3] == pytest.approx([3.0, -1.0, 0.2])
    assert yaw_of(base2world) == pytest.approx(math.pi / 2)
    expected = np.eye(4)
    expected[:3, 0] = (1.0, 0.0, 0.0)  # optical x (right) when facing +y is +x
    expected[:3, 1] = (0.0, 0.0, -1.0)  # optical y (down)
    expected[:3, 2] = (0.0, 1.0, 0.0)  # optical z (forward) = +y, Habitat's -x
    expected[:3, 3] = (3.0, -1.0, 0.2 + 0.88)
    assert np.allclose(cam2world, expected, atol=1e-12)


def test_backprojected_centre_pixel_lands_ahead_of_the_camera():
    spec = HabitatSensorSpec(width=5, height=3, hfov_deg=90.0)
    _, cam2world = agent_state_to_poses([0.0, 0.0, 0.0], habitat_yaw_quat(0.0), spec=spec)
    depth = np.zeros((3, 5))
    depth[1, 2] = 2.0
    points_cam, _ = backproject_depth(depth, spec.intrinsics())
    point_world = transform_points(points_cam, cam2world)[0]
    assert point_world == pytest.approx([2.0, 0.0, 0.88])
    # The same point in Habitat's world: 2 m along -z at the camera's height.
    point_h = HABITAT_TO_ZONDA[:3, :3].T @ point_world
    assert point_h == pytest.approx([0.0, 0.88, -2.0])


def test_quaternion_forms_agree():
    rot = Rotation.from_euler("yxz", [0.7, -0.2, 0.1])
    xyzw = rot.as_quat()
    wxyz = np.roll(xyzw, 1)

    class Quat:  # duck type of numpy-quaternion
        w, x, y, z = wxyz

    expected = rot.as_matrix()
    assert np.allclose(quaternion_to_matrix(xyzw), expected)
    assert np.allclose(quaternion_to_matrix(wxyz, order="wxyz"), expected)
    assert np.allclose(quaternion_to_matrix(Quat()), expected)
    assert np.allclose(quaternion_to_matrix(2.0 * xyzw), expected)  # normalised


@given(
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),
    st.tuples(*[st.floats(-20, 20)] * 3),
    st.tuples(*[st.floats(-20, 20)] * 3),
)
def test_gps_compass_pose_equals_agent_state_pose_relative_to_start(yaw0, yaw1, p0, p1):
    start_q, agent_q = habitat_yaw_quat(yaw0), habitat_yaw_quat(yaw1)
    start_base, _ = agent_state_to_poses(p0, start_q)
    agent_base, _ = agent_state_to_poses(p1, agent_q)
    relative = invert_pose(start_base) @ agent_base
    gps3 = habitat_gps(p1, p0, start_q, dims=3)
    gps2 = habitat_gps(p1, p0, start_q, dims=2)
    compass = habitat_compass(agent_q, start_q)
    from_gps3 = gps_compass_to_base2world(gps3, compass)
    from_gps2 = gps_compass_to_base2world(gps2, compass, base_height_m=relative[2, 3])
    assert np.allclose(from_gps3, relative, atol=1e-9)
    assert np.allclose(from_gps2, relative, atol=1e-9)


def test_gps_forward_right_and_compass_left_turn():
    pose = gps_compass_to_base2world([2.0, 1.0], [0.3], base_height_m=4.0)
    assert pose[:3, 3] == pytest.approx([2.0, -1.0, 4.0])  # right of start is -y
    assert yaw_of(pose) == pytest.approx(0.3)
    assert gps_compass_to_base2world([1.0, 2.0, -3.0], 0.0)[:3, 3] == pytest.approx([3, -1, 2])


# ---------------------------------------------------------------------------------------------
# Depth
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("squeeze", [True, False])
def test_depth_forms_recover_metres_and_invalidate_clipped_pixels(normalize, squeeze):
    metric = np.array([[0.0, 0.3, 0.5, 1.25], [2.0, 4.999, 5.0, 7.5]])  # 0 = no hit
    habitat = habitat_depth(metric, 0.5, 5.0, normalize).astype(np.float32)
    if squeeze:
        habitat = habitat[:, :, 0]
    out = depth_to_metric(habitat, min_depth_m=0.5, max_depth_m=5.0, normalize_depth=normalize)
    assert out.dtype == np.float32 and out.shape == (2, 4)
    expected = np.array([[0.0, 0.0, 0.0, 1.25], [2.0, 4.999, 0.0, 0.0]])
    assert np.allclose(out, expected, atol=1e-5)
    kept = depth_to_metric(
        habitat,
        min_depth_m=0.5,
        max_depth_m=5.0,
        normalize_depth=normalize,
        invalidate_clipped=False,
    )
    assert np.allclose(kept, np.clip(metric, 0.5, 5.0), atol=1e-5)


def test_depth_with_zero_min_keeps_holes_invalid():
    metric = np.array([[0.0, 3.0, 10.0]])
    out = depth_to_metric(
        habitat_depth(metric, 0.0, 10.0, True),
        min_depth_m=0.0,
        max_depth_m=10.0,
        normalize_depth=True,
    )
    assert np.allclose(out, [[0.0, 3.0, 0.0]], atol=1e-6)


def test_depth_errors():
    with pytest.raises(InvalidInputError, match=r"depth must have shape \(H, W, 1\) or \(H, W\)"):
        depth_to_metric(np.zeros((2, 2, 3)), min_depth_m=0, max_depth_m=1, normalize_depth=True)
    with pytest.raises(InvalidInputError, match="depth must have 2 or 3 dimensions"):
        depth_to_metric(np.zeros(4), min_depth_m=0, max_depth_m=1, normalize_depth=True)
    with pytest.raises(InvalidInputError, match="max_depth_m must be > min_depth_m"):
        depth_to_metric(np.zeros((2, 2)), min_depth_m=1, max_depth_m=1, normalize_depth=True)


# ---------------------------------------------------------------------------------------------
# Observations
# ---------------------------------------------------------------------------------------------


def make_habitat_obs(spec, metric, *, gps, compass, goal=2):
    rgb = np.random.default_rng(0).integers(0, 256, (spec.height, spec.width, 3), dtype=np.uint8)
    return {
        "rgb": rgb,
        "depth": habitat_depth(metric, spec.min_depth_m, spec.max_depth_m, spec.normalize_depth),
        "gps": np.asarray(gps, dtype=np.float32),
        "compass": np.asarray(compass, dtype=np.float32),
        "objectgoal": np.array([goal]),
    }


@pytest.mark.parametrize("normalize", [True, False])
def test_observation_from_gps_compass_has_expected_poses_and_depth(normalize):
    spec = HabitatSensorSpec(width=8, height=6, hfov_deg=90.0, normalize_depth=normalize)
    metric = np.full((6, 8), 2.0)
    obs = observation_from_habitat(
        make_habitat_obs(spec, metric, gps=[1.0, -0.5], compass=[math.pi]),
        spec,
        timestamp_s=1.5,
    )
    # 1 m forward, 0.5 m left of the start, facing back toward it.
    expected_base = np.eye(4)
    expected_base[:2, :2] = [[-1.0, 0.0], [0.0, -1.0]]
    expected_base[:3, 3] = (1.0, 0.5, 0.0)
    assert np.allclose(obs.base2world, expected_base, atol=1e-6)
    assert np.allclose(obs.cam2world, expected_base @ cam2base_forward(0.88), atol=1e-6)
    assert obs.cam2world[:3, 2] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-6)
    assert np.allclose(obs.depth, 2.0, atol=1e-5) and obs.depth.dtype == np.float32
    assert obs.intrinsics.fx == pytest.approx(4.0) and obs.timestamp_s == 1.5
    assert obs.rgb is not None and obs.rgb.shape == (6, 8, 3)
    assert obs.extras["objectgoal"].tolist() == [2]


def test_observation_with_agent_state_pose_ignores_gps():
    spec = HabitatSensorSpec(width=4, height=3)
    base, cam = agent_state_to_poses([0.5, 3.1, 2.0], habitat_yaw_quat(-0.4), spec=spec)
    raw = make_habitat_obs(spec, np.full((3, 4), 1.0), gps=[9.0, 9.0], compass=[1.0])
    del raw["gps"], raw["compass"]
    obs = observation_from_habitat(raw, spec, timestamp_s=0.0, base2world=base)
    assert np.allclose(obs.cam2world, cam) and np.allclose(obs.base2world, base)
    assert obs.base2world[2, 3] == pytest.approx(3.1)  # floor height survives


def test_observation_errors():
    spec = HabitatSensorSpec(width=4, height=3)
    good = make_habitat_obs(spec, np.ones((3, 4)), gps=[0, 0], compass=[0])
    with pytest.raises(InvalidInputError, match="observations must be a mapping"):
        observation_from_habitat([1, 2], spec, timestamp_s=0.0)  # type: ignore[arg-type]
    for key in ("depth", "gps", "compass"):
        broken = {k: v for k, v in good.items() if k != key}
        with pytest.raises(InvalidInputError, match=f"observations must have the key '{key}'"):
            observation_from_habitat(broken, spec, timestamp_s=0.0)
    wrong = dict(good, depth=np.ones((4, 4, 1)))
    with pytest.raises(InvalidInputError, match=r"depth must have shape \(H, W\) = \(3, 4\)"):
        observation_from_habitat(wrong, spec, timestamp_s=0.0)
    with pytest.raises(InvalidInputError, match=r"gps must have shape \(2,\) or \(3,\)"):
        observation_from_habitat(dict(good, gps=np.zeros(4)), spec, timestamp_s=0.0)
    with pytest.raises(InvalidInputError, match=r"compass must hold one angle"):
        observation_from_habitat(dict(good, compass=np.zeros(2)), spec, timestamp_s=0.0)


# ---------------------------------------------------------------------------------------------
# Sensor settings from a config
# ---------------------------------------------------------------------------------------------


class Node:
    """Attribute access over a dict, like an omegaconf DictConfig."""

    def __init__(self, **fields):
        self.__dict__.update(fields)


def depth_sensor_fields(**overrides):
    fields = {
        "width": 640,
        "height": 480,
        "hfov": 79,
        "min_depth": 0.5,
        "max_depth": 5.0,
        "normalize_depth": True,
        "position": [0.0, 0.88, 0.0],
        "orientation": [0.0, 0.0, 0.0],
    }
    fields.update(overrides)
    return fields


def test_spec_from_full_habitat_config():
    sensors = {"rgb_sensor": Node(), "depth_sensor": Node(**depth_sensor_fields(hfov=90))}
    config = Node(habitat=Node(simulator=Node(agents={"main_agent": Node(sim_sensors=sensors)})))
    spec = HabitatSensorSpec.from_habitat_config(config)
    assert spec == HabitatSensorSpec(hfov_deg=90.0)


def test_spec_from_one_sensor_mapping_and_pitch():
    spec = HabitatSensorSpec.from_habitat_config(depth_sensor_fields(orientation=[-0.3, 0, 0]))
    assert spec.pitch_rad == pytest.approx(-0.3)


def test_spec_errors():
    with pytest.raises(InvalidInputError, match="has no depth sensor field 'max_depth'"):
        fields = depth_sensor_fields()
        del fields["max_depth"]
        HabitatSensorSpec.from_habitat_config(fields)
    with pytest.raises(InvalidInputError, match=r"orientation must be \[pitch, 0, 0\]"):
        HabitatSensorSpec.from_habitat_config(depth_sensor_fields(orientation=[0, 0.5, 0]))
    with pytest.raises(InvalidInputError, match="width must be a positive integer"):
        HabitatSensorSpec(width=0)
    with pytest.raises(InvalidInputError, match=r"hfov_deg must be in \(0, 180\)"):
        HabitatSensorSpec(hfov_deg=180.0)
    with pytest.raises(InvalidInputError, match="max_depth_m must be > min_depth_m"):
        HabitatSensorSpec(min_depth_m=2.0, max_depth_m=1.0)
    with pytest.raises(InvalidInputError, match=r"position_m must have shape \(3,\)"):
        HabitatSensorSpec(position_m=(0.0, 1.0))  # type: ignore[arg-type]


def test_pose_errors():
    with pytest.raises(InvalidInputError, match="rotation must be a quaternion of non-zero norm"):
        quaternion_to_matrix([0, 0, 0, 0])
    with pytest.raises(InvalidInputError, match=r"rotation must have shape \(4,\)"):
        quaternion_to_matrix([0, 0, 1])
    with pytest.raises(InvalidInputError, match="order must be one of 'xyzw', 'wxyz'"):
        quaternion_to_matrix([0, 0, 0, 1], order="zyxw")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"position must have shape \(3,\)"):
        agent_state_to_poses([0, 0], [0, 0, 0, 1])
    with pytest.raises(InvalidInputError, match="agent2world_h must have a rotation"):
        habitat_pose_to_zonda(np.diag([1.0, 1.0, -1.0, 1.0]))


# ---------------------------------------------------------------------------------------------
# Goals and actions
# ---------------------------------------------------------------------------------------------


def test_objectgoal_labels_and_errors():
    assert [objectgoal_label(np.array([i])) for i in range(6)] == [
        "chair",
        "bed",
        "plant",
        "toilet",
        "tv monitor",
        "sofa",
    ]
    assert objectgoal_label(1, categories=("a", "b_c")) == "b c"
    with pytest.raises(InvalidInputError, match=r"objectgoal must be in \[0, 6\)"):
        objectgoal_label(np.array([6]))
    with pytest.raises(InvalidInputError, match="objectgoal must be one integer id"):
        objectgoal_label(np.array([1.5]))


@pytest.mark.parametrize("action", list(DiscreteAction))
def test_action_round_trip(action):
    assert action_from_habitat(action_to_habitat(action)) is action
    assert action_from_habitat(action_to_habitat(action, as_name=True)) is action
    assert action_from_habitat({"action": action_to_habitat(action, as_name=True)}) is action
    assert action_from_habitat(str(action_to_habitat(action, as_name=True)).upper()) is action


def test_action_ids_and_names_match_habitat():
    assert [action_to_habitat(a) for a in DiscreteAction] == [0, 1, 2, 3]
    assert HABITAT_ACTION_NAMES == ("stop", "move_forward", "turn_left", "turn_right")


def test_action_errors():
    with pytest.raises(InvalidInputError, match="got a VelocityCommand"):
        action_to_habitat(VelocityCommand(0.2, 0.0))
    with pytest.raises(InvalidInputError, match=r"action must be one of STOP.*got 4"):
        action_to_habitat(4)
    with pytest.raises(InvalidInputError, match="action must be a DiscreteAction"):
        action_to_habitat("stop")  # type: ignore[arg-type]
    for bad in ("look_up", 5, True, {"action": "jump"}, None):
        with pytest.raises(InvalidInputError, match="action must be one of stop, move_forward"):
            action_from_habitat(bad)
