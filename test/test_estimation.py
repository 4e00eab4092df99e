"""StateEstimator on JVRC-1 against configurations and sensor samples made from the model.

The truth is built with pinocchio's SE(3) algebra, independently of the estimator's steps:
a support sole fixed in the world, the base wherever the joint angles then put it.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.estimation import EstimatorParams, Sensors, StateEstimator
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_model import RobotModel, model_spec

IMU_BODY = "gyrometer"  # on the pelvis, JVRC-1's IMU frame
OMEGA = math.sqrt(GRAVITY_MPS2 / 0.86)


@pytest.fixture(scope="module")
def models():
    spec = model_spec("jvrc1")
    return RobotModel(spec), RobotModel(spec)  # the truth's, the estimator's


def estimator(model, imu_body=IMU_BODY, **params) -> StateEstimator:
    return StateEstimator(model, imu_body, OMEGA, model.mass_kg, EstimatorParams(**params))


def base_for(truth: RobotModel, joints, foot: Foot, sole_world: pin.SE3) -> np.ndarray:
    """q with these joints whose ``foot`` sole is at ``sole_world`` (pose): the base at
    oMb = oMs (bMs)⁻¹, bMs the sole in the base frame."""
    q = truth.half_sitting_q.copy()
    q[truth.joint_q_index] = joints
    q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
    truth.update(q, np.zeros(truth.nv))
    base = sole_world * truth.sole_placement(foot).inverse()
    q[:7] = pin.SE3ToXYZQUAT(base)
    return q


def sensors_at(truth: RobotModel, q, v, t_s, wrenches, imu_yaw_error=0.0, imu_body=IMU_BODY):
    truth.update(q, v)
    frame = truth.model.getFrameId(imu_body)
    world_imu = truth.placement(frame).rotation.copy()
    drifted = pin.rpy.rpyToMatrix(0.0, 0.0, imu_yaw_error) @ world_imu
    gyro = world_imu.T @ truth.velocity(frame)[3:]  # the IMU frame's own rate, its axes
    return Sensors(
        t_s=t_s,
        joint_positions_rad=truth.joint_positions(q).copy(),
        joint_velocities_radps=v[truth.joint_v_index].copy(),
        imu_rotation=drifted,
        imu_angular_velocity_radps=gyro,
        wrenches=wrenches,
    )


def perturbed_joints(truth: RobotModel, rng, scale=0.05):
    return truth.joint_positions(truth.half_sitting_q) + scale * rng.uniform(
        -1, 1, len(truth.joint_names)
    )


def loaded(fraction_left: float, cop_left=(0.0, 0.0), cop_right=(0.0, 0.0), weight=600.0):
    return {
        Foot.LEFT: SoleWrench.from_cop(fraction_left * weight, cop_left),
        Foot.RIGHT: SoleWrench.from_cop((1.0 - fraction_left) * weight, cop_right),
    }


def test_base_com_and_zmp_of_a_static_double_support(models):
    """Half-sitting, turned 0.7 rad and moved off the origin, both soles anchored where they
    are: the estimate is the truth; the ZMP is the force-weighted mean of the two CoPs."""
    truth, model = models
    est = estimator(model)
    placed = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.7), np.array([1.0, -2.0, 0.1]))
    q = base_for(truth, truth.joint_positions(truth.half_sitting_q), Foot.LEFT, placed)
    truth.update(q, np.zeros(truth.nv))
    soles = {f: pin.SE3(truth.sole_placement(f)) for f in Foot}
    est.reset(soles)
    wrenches = loaded(0.3, (0.02, -0.01), (-0.03, 0.015))
    estimate = est.update(sensors_at(truth, q, np.zeros(truth.nv), 0.0, wrenches))
    np.testing.assert_allclose(estimate.q, q, atol=1e-12)
    np.testing.assert_allclose(estimate.com_m, truth.com_m, atol=1e-12)
    cops = {f: soles[f].act(np.array([*c, 0.0]))[:2] for f, c in
            ((Foot.LEFT, (0.02, -0.01)), (Foot.RIGHT, (-0.03, 0.015)))}  # fmt: skip
    np.testing.assert_allclose(estimate.zmp_xy_m, 0.3 * cops[Foot.LEFT] + 0.7 * cops[Foot.RIGHT],
                               atol=1e-12)  # fmt: skip
    assert estimate.contacts == {Foot.LEFT: True, Foot.RIGHT: True}
    np.testing.assert_allclose(estimate.dcm_xy_m, truth.com_m[:2], atol=1e-12)  # at rest


def test_single_support_pose_with_a_drifted_imu_yaw(models):
    """On the left sole only (right sole lifted), any joints and base tilt: the base pose
    is the truth's even when the IMU's yaw is 0.2 rad off (the heading comes from the sole)."""
    truth, model = models
    rng = np.random.default_rng(1)
    est = estimator(model)
    for trial in range(5):
        joints = perturbed_joints(truth, rng, scale=0.1)
        # a sole on a slope of a few degrees, turned, off the origin
        anchor = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-0.05, 0.05, 2), rng.uniform(-1, 1)),
                         rng.uniform(-0.5, 0.5, 3))  # fmt: skip
        q = base_for(truth, joints, Foot.LEFT, anchor)
        rotation = pin.Quaternion(q[3:7]).matrix()
        est.reset({Foot.LEFT: anchor})
        wrenches = loaded(1.0)
        sample = sensors_at(truth, q, np.zeros(truth.nv), 0.0, wrenches, imu_yaw_error=0.2)
        estimate = est.update(sample)
        np.testing.assert_allclose(estimate.q[:3], q[:3], atol=1e-9, err_msg=f"trial {trial}")
        np.testing.assert_allclose(
            pin.Quaternion(estimate.q[3:7]).matrix(), rotation, atol=1e-9, err_msg=f"trial {trial}"
        )
        np.testing.assert_allclose(estimate.com_m, truth.com_m, atol=1e-9)
        assert estimate.contacts == {Foot.LEFT: True, Foot.RIGHT: False}


@pytest.mark.parametrize("imu_yaw_error", [0.0, 0.3])
def test_velocities_with_the_support_sole_still(models, imu_yaw_error):
    """v with the left sole's spatial velocity zero (projected on its Jacobian's null
    space): the estimated base twist is v's, the CoM velocity is J_com v, the DCM c + ċ/ω,
    also with the IMU's heading off."""
    truth, model = models
    rng = np.random.default_rng(2)
    est = estimator(model)
    joints = perturbed_joints(truth, rng)
    anchor = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.2), np.array([0.0, 0.1, 0.0]))
    q = base_for(truth, joints, Foot.LEFT, anchor)
    est.reset({Foot.LEFT: anchor})
    jacobian = truth.jacobian(truth.sole_frames[Foot.LEFT]).copy()
    v = rng.normal(size=truth.nv) * 0.3
    v -= np.linalg.pinv(jacobian) @ (jacobian @ v)
    truth.update(q, v)
    assert np.allclose(truth.velocity(truth.sole_frames[Foot.LEFT]), 0.0, atol=1e-12)
    estimate = est.update(sensors_at(truth, q, v, 0.0, loaded(1.0), imu_yaw_error))
    truth.update(q, v)
    np.testing.assert_allclose(estimate.v, v, atol=1e-9)
    np.testing.assert_allclose(estimate.com_velocity_mps, truth.com_jacobian @ v, atol=1e-9)
    np.testing.assert_allclose(
        estimate.dcm_xy_m, truth.com_m[:2] + (truth.com_jacobian @ v)[:2] / OMEGA, atol=1e-9
    )


def test_the_base_is_tracked_through_steps(models):
    """Step in place, kinematically: single supports with the joints moving (the support
    sole fixed), touchdowns wherever the swing sole is then, static double supports. The
    estimate follows the truth with no jump at the support switches (< 1e-9 m all along)."""
    truth, model = models
    rng = np.random.default_rng(3)
    est = estimator(model)
    truth.update(truth.half_sitting_q, np.zeros(truth.nv))
    soles = {f: pin.SE3(truth.sole_placement(f)) for f in Foot}
    est.reset(soles)
    joints = truth.joint_positions(truth.half_sitting_q).copy()
    t, dt, worst = 0.0, 0.005, 0.0
    for support in (Foot.LEFT, Foot.RIGHT, Foot.LEFT):
        swing = support.other
        target = joints + 0.04 * rng.uniform(-1, 1, len(joints))
        start = joints.copy()
        for k in range(1, 41):  # single support: joints move, support sole fixed
            joints = start + (target - start) * (1 - math.cos(math.pi * k / 40)) / 2
            q = base_for(truth, joints, support, soles[support])
            wrenches = {support: SoleWrench.from_cop(600.0, (0.01, 0.0)),
                        swing: SoleWrench.from_cop(0.0, (0.0, 0.0))}  # fmt: skip
            estimate = est.update(sensors_at(truth, q, np.zeros(truth.nv), t, wrenches))
            worst = max(worst, float(np.max(np.abs(estimate.q[:3] - q[:3]))))
            t += dt
        truth.update(q, np.zeros(truth.nv))
        soles[swing] = pin.SE3(truth.sole_placement(swing))  # touchdown where it is
        for _ in range(20):  # double support: static, both soles loaded
            estimate = est.update(sensors_at(truth, q, np.zeros(truth.nv), t, loaded(0.5)))
            worst = max(worst, float(np.max(np.abs(estimate.q[:3] - q[:3]))))
            t += dt
    assert worst < 1e-9


def test_bad_samples_are_refused_and_change_nothing(models):
    truth, model = models
    est = estimator(model)
    truth.update(truth.half_sitting_q, np.zeros(truth.nv))
    est.reset({f: pin.SE3(truth.sole_placement(f)) for f in Foot})
    good = sensors_at(truth, truth.half_sitting_q, np.zeros(truth.nv), 0.0, loaded(0.5))
    reference = est.update(good)
    joints = good.joint_positions_rad.copy()
    joints[3] = np.nan
    bad_samples = [
        Sensors(0.01, joints, good.joint_velocities_radps, good.imu_rotation,
                good.imu_angular_velocity_radps, good.wrenches),
        Sensors(0.01, good.joint_positions_rad[:-1], good.joint_velocities_radps,
                good.imu_rotation, good.imu_angular_velocity_radps, good.wrenches),
        Sensors(0.01, good.joint_positions_rad, good.joint_velocities_radps, good.imu_rotation,
                good.imu_angular_velocity_radps, {Foot.LEFT: good.wrenches[Foot.LEFT]}),
        Sensors(0.01, good.joint_positions_rad, good.joint_velocities_radps, good.imu_rotation,
                good.imu_angular_velocity_radps,
                loaded(0.5) | {Foot.LEFT: SoleWrench(np.array([0, 0, np.inf]), np.zeros(3))}),
    ]  # fmt: skip
    for sample in bad_samples:
        with pytest.raises(InvalidInputError):
            est.update(sample)
    again = est.update(good)
    np.testing.assert_array_equal(again.q, reference.q)
    assert again.mass_kg == reference.mass_kg


def test_mass_filter_follows_the_summed_normal_forces(models):
    """Constant summed normal force F for one filter period τ = 10 s: the estimate moves
    from m₀ to F/g + (m₀ − F/g) e^{−1} (first order, exact discretization)."""
    truth, model = models
    est = estimator(model)
    truth.update(truth.half_sitting_q, np.zeros(truth.nv))
    est.reset({f: pin.SE3(truth.sole_placement(f)) for f in Foot})
    m0 = model.mass_kg
    force = (m0 + 5.0) * GRAVITY_MPS2
    wrenches = loaded(0.5, weight=force)
    dt = 0.05
    for k in range(round(10.0 / dt) + 1):
        estimate = est.update(sensors_at(truth, truth.half_sitting_q, np.zeros(truth.nv),
                                         k * dt, wrenches))  # fmt: skip
    expected = force / GRAVITY_MPS2 + (m0 - force / GRAVITY_MPS2) * math.exp(-1.0)
    assert estimate.mass_kg == pytest.approx(expected, rel=1e-9)


def test_an_imu_above_joints_on_talos():
    """Talos' IMU is on the torso, above two torso joints, and turned (rpy π, 0, π/2): the
    base pose and twist still come out exact, with the torso joints bent and moving."""
    spec = model_spec("talos")
    truth, model = RobotModel(spec), RobotModel(spec)
    est = estimator(model, imu_body="imu_link")
    rng = np.random.default_rng(4)
    joints = perturbed_joints(truth, rng, scale=0.1)
    anchor = pin.SE3(pin.rpy.rpyToMatrix(0.02, -0.03, 0.5), np.array([0.2, 0.3, 0.0]))
    q = base_for(truth, joints, Foot.RIGHT, anchor)
    est.reset({Foot.RIGHT: anchor})
    truth.update(q, np.zeros(truth.nv))
    jacobian = truth.jacobian(truth.sole_frames[Foot.RIGHT]).copy()
    v = rng.normal(size=truth.nv) * 0.3
    v -= np.linalg.pinv(jacobian) @ (jacobian @ v)
    wrenches = {Foot.RIGHT: SoleWrench.from_cop(880.0, (0.0, 0.0)),
                Foot.LEFT: SoleWrench.from_cop(0.0, (0.0, 0.0))}  # fmt: skip
    estimate = est.update(sensors_at(truth, q, v, 0.0, wrenches, 0.1, imu_body="imu_link"))
    np.testing.assert_allclose(estimate.q[:3], q[:3], atol=1e-9)
    np.testing.assert_allclose(estimate.q[3:7] * np.sign(estimate.q[6] * q[6]), q[3:7], atol=1e-9)
    np.testing.assert_allclose(estimate.v, v, atol=1e-9)
