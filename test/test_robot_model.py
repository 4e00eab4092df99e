"""The control robot's kinematic model against the model files and finite differences: masses
of the packaged humanoids, CoM and frame Jacobians and drifts J̇v, sole frames, limits."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from closedloop_walking.core.config import ConfigError, load_robot_config
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.robot_model import RobotModel, model_spec

H = 1e-6  # finite-difference step [s] along a constant velocity


@pytest.fixture(scope="module")
def jvrc1():
    return RobotModel(model_spec("jvrc1"))


def _moving_state(model, seed=0):
    """A configuration near half-sitting and a velocity, both random."""
    rng = np.random.default_rng(seed)
    q = model.integrate(model.half_sitting_q, 0.2 * rng.standard_normal(model.nv))
    return q, rng.standard_normal(model.nv)


def _central_difference(model, q, v, read):
    """d/dt read(q(t)) at t = 0 along q(t) = q ⊕ v t (constant v: zero acceleration)."""
    model.update(model.integrate(q, H * v), v)
    plus = read()
    model.update(model.integrate(q, -H * v), v)
    minus = read()
    model.update(q, v)
    return (plus - minus) / (2.0 * H)


@pytest.mark.parametrize(
    "robot, mass_kg, tolerance_kg",
    [("jvrc1", 62.4, 0.1), ("talos", 90.3, 0.1), ("g1", 33.3, 0.1), ("h1", 51.4, 0.1)],
)
def test_mass_matches_the_model_files(robot, mass_kg, tolerance_kg):
    model = RobotModel(model_spec(robot))
    assert model.mass_kg == pytest.approx(mass_kg, abs=tolerance_kg)
    assert model.model.joints[1].shortname() == "JointModelFreeFlyer"


def test_jvrc1_fingers_are_locked_and_the_rest_kept(jvrc1):
    assert len(jvrc1.joint_names) == 32
    assert not any("THUMB" in name or "INDEX" in name for name in jvrc1.joint_names)
    assert jvrc1.nq == 7 + 32 and jvrc1.nv == 6 + 32


def test_com_jacobian_matches_finite_differences(jvrc1):
    q, v = _moving_state(jvrc1)
    jvrc1.update(q, v)
    expected = _central_difference(jvrc1, q, v, lambda: jvrc1.com_m.copy())
    np.testing.assert_allclose(jvrc1.com_jacobian @ v, expected, atol=1e-7)
    np.testing.assert_allclose(jvrc1.com_velocity_mps, expected, atol=1e-7)


def test_com_drift_matches_finite_differences(jvrc1):
    q, v = _moving_state(jvrc1, seed=1)
    jvrc1.update(q, v)
    drift = jvrc1.com_drift_mps2.copy()
    expected = _central_difference(jvrc1, q, v, lambda: jvrc1.com_jacobian @ v)
    np.testing.assert_allclose(drift, expected, atol=1e-5)
    assert np.linalg.norm(drift) > 0.1  # the test would see a missing drift


@pytest.mark.parametrize("frame_name", ["left_sole", "right_sole", "WAIST_R_S"])
def test_frame_jacobian_matches_finite_differences(jvrc1, frame_name):
    frame = jvrc1.model.getFrameId(frame_name)
    q, v = _moving_state(jvrc1, seed=2)
    jvrc1.update(q, v)
    jacobian, start = jvrc1.jacobian(frame).copy(), jvrc1.placement(frame).copy()
    linear = _central_difference(jvrc1, q, v, lambda: jvrc1.placement(frame).translation.copy())
    jvrc1.update(jvrc1.integrate(q, H * v), v)
    after = jvrc1.placement(frame).rotation.copy()
    jvrc1.update(q, v)
    angular = pin.log3(after @ start.rotation.T) / H  # world-frame angular velocity
    np.testing.assert_allclose(jacobian[:3] @ v, linear, atol=1e-6)
    np.testing.assert_allclose(jacobian[3:] @ v, angular, atol=1e-4)
    np.testing.assert_allclose(jvrc1.velocity(frame), jacobian @ v, atol=1e-12)


@pytest.mark.parametrize("frame_name", ["left_sole", "R_ANKLE_P_S", "WAIST_R_S"])
def test_frame_drift_matches_finite_differences(jvrc1, frame_name):
    frame = jvrc1.model.getFrameId(frame_name)
    q, v = _moving_state(jvrc1, seed=3)
    jvrc1.update(q, v)
    drift = jvrc1.drift(frame).copy()
    expected = _central_difference(jvrc1, q, v, lambda: jvrc1.velocity(frame).copy())
    np.testing.assert_allclose(drift, expected, atol=1e-4)
    assert np.linalg.norm(drift) > 0.1


def test_sole_frames_sit_at_the_offset_below_the_ankles(jvrc1):
    """jvrc1.yaml: the sole centre is (0.031, 0, -0.1077) m in the ankle-pitch link frame."""
    q, v = _moving_state(jvrc1, seed=4)
    jvrc1.update(q, v)
    for foot, body in ((Foot.LEFT, "L_ANKLE_P_S"), (Foot.RIGHT, "R_ANKLE_P_S")):
        ankle = jvrc1.placement(jvrc1.model.getFrameId(body))
        sole = jvrc1.sole_placement(foot)
        offset = ankle.actInv(sole).translation
        np.testing.assert_allclose(offset, [0.031, 0.0, -0.1077], atol=1e-12)
        np.testing.assert_allclose(sole.rotation, ankle.rotation, atol=1e-12)


def test_half_sitting_stands_level_on_the_origin(jvrc1):
    jvrc1.update(jvrc1.half_sitting_q, np.zeros(jvrc1.nv))
    left, right = (jvrc1.sole_placement(foot) for foot in Foot)
    np.testing.assert_allclose(0.5 * (left.translation + right.translation), 0.0, atol=1e-12)
    for sole in (left, right):
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-9)
    assert left.translation[1] == pytest.approx(0.096, abs=1e-6)  # hip joints at ±0.096 m
    height = load_robot_config("jvrc1").body.com_height_m
    assert jvrc1.com_m[2] == pytest.approx(height, abs=5e-3)  # jvrc1.yaml: 0.86 m
    knee = jvrc1.joint_names.index("L_KNEE")
    assert jvrc1.joint_positions(jvrc1.half_sitting_q)[knee] == 0.72  # jvrc1.yaml


def test_joint_limits_come_from_the_urdf(jvrc1):
    knee = jvrc1.joint_names.index("L_KNEE")  # <limit lower="0.0" upper="2.618" velocity=...>
    assert jvrc1.lower_limits_rad[knee] == 0.0
    assert jvrc1.upper_limits_rad[knee] == pytest.approx(2.61799387799)
    assert jvrc1.velocity_limits_radps[knee] == pytest.approx(14.66075)
    g1 = RobotModel(model_spec("g1"))  # MJCF: ranges, no speed limits
    assert g1.lower_limits_rad[g1.joint_names.index("left_knee_joint")] == -0.087267
    assert np.all(np.isinf(g1.velocity_limits_radps))


def test_bad_arguments_name_what_is_wrong():
    spec = model_spec("jvrc1")
    with pytest.raises(ConfigError, match="half_sitting_rad.*NOT_A_JOINT"):
        RobotModel(replace(spec, half_sitting_rad={"NOT_A_JOINT": 0.1}))
    with pytest.raises(ConfigError, match="chest_body"):
        RobotModel(replace(spec, chest_body="no_such_body"))
    with pytest.raises(ConfigError, match="locked_joints"):
        RobotModel(replace(spec, locked_joints=("L_PINKY",)))
    with pytest.raises(ConfigError, match="model_path"):
        RobotModel(replace(spec, model_path="does/not/exist.urdf"))
