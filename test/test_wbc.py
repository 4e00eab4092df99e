"""Whole-body QP on JVRC-1's control robot (kinematic integration only, no physics):
tasks against their closed-form dynamics, admittance (11)-(13) and FFDC (14)-(16) against
their laws, contacts, swings and touchdowns, joint limits, bad input."""

import math

import numpy as np
import pinocchio as pin
import pytest

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_model import RobotModel, frame_yaw_rad, model_spec
from closedloop_walking.core.wbc import (
    SwingStep,
    TaskGains,
    WbcConfig,
    WbcInput,
    WholeBodyController,
)

DT_S = 0.005  # δ of jvrc1.yaml
K_A = 0.01  # jvrc1.yaml (Table I starting value)
K_Z = 1e-4
CONFIG = WbcConfig()
ZERO = np.zeros(3)
HALF_SOLE_M = np.array([0.125, 0.05])


@pytest.fixture(scope="module")
def model():
    return RobotModel(model_spec("jvrc1"))


@pytest.fixture
def wbc(model):
    return WholeBodyController(model, DT_S, K_A, K_Z)


def _weight_n(model):
    return model.mass_kg * GRAVITY_MPS2


def _balanced(model, feet=tuple(Foot)):
    """Measured = reference: the weight shared by ``feet``, CoPs at the sole origins."""
    return {f: SoleWrench.from_cop(_weight_n(model) / len(feet), (0.0, 0.0)) for f in feet}


def _inputs(t_s, com_m, measured, references=None, swing=None):
    references = measured if references is None else references
    return WbcInput(t_s, com_m, ZERO, ZERO, measured, references, swing)


def _state(wbc):
    """Kinematics of the control robot's current (commanded) configuration."""
    wbc.model.update(wbc.q, wbc.v)
    return wbc.model


def _sole_corners_moved_m(model, foot, start: pin.SE3) -> float:
    """Largest displacement [m] of the sole rectangle's corners from ``start``."""
    corners = [np.array([sx * HALF_SOLE_M[0], sy * HALF_SOLE_M[1], 0.0])
               for sx in (-1, 1) for sy in (-1, 1)]  # fmt: skip
    now = model.sole_placement(foot)
    return max(np.linalg.norm(now.act(c) - start.act(c)) for c in corners)


def _task_response(kp, kd, n, reference_rate=0.0, x0=0.0):
    """x_k, k = 1..n, of ẍ = −K_p (x − r t) − K_d (ẋ − ṙ) with r(t) = reference_rate t,
    from rest at x0, the acceleration held over each δ: exactly what integrating the QP's
    accelerations does to a task it achieves."""
    x, v = np.array(x0, dtype=float), np.zeros_like(np.asarray(x0, dtype=float))
    out = []
    for k in range(n):
        a = -kp * (x - reference_rate * k * DT_S) - kd * (v - reference_rate)
        x, v = x + DT_S * v + 0.5 * DT_S**2 * a, v + DT_S * a
        out.append(x)
    return np.array(out)


def _run_com_step(wbc, step_m, duration_s):
    model = _state(wbc)
    com0 = model.com_m.copy()
    measured = _balanced(model)
    trace = []
    for k in range(round(duration_s / DT_S)):
        out = wbc.step(_inputs(k * DT_S, com0 + step_m, measured))
        trace.append(((k + 1) * DT_S, _state(wbc).com_m - com0, out))
    return com0, trace


# ------------------------------------------------------------------------------ CoM task
def test_com_step_follows_the_task_dynamics(wbc):
    """ë = −K_p e − K_d ė with K_p = 100, K_d = 2√K_p (Table IV): critically damped,
    e(t) = e₀ (1 + ω t) e^{−ωt}, ω = 10 s⁻¹; and, exactly, its zero-order-hold sampling."""
    step = np.array([0.03, 0.02, -0.01])
    _com0, trace = _run_com_step(wbc, step, 1.5)
    omega = math.sqrt(CONFIG.com.stiffness_per_s2)
    times = np.array([t for t, _c, _o in trace])
    moved = np.array([c for _t, c, _o in trace])
    closed_form = step * (1.0 - (1.0 + omega * times) * np.exp(-omega * times))[:, None]
    assert np.max(np.abs(moved - closed_form)) < 1e-3  # δ ω = 0.05: sampling error ~2 %
    sampled = step + _task_response(omega**2, 2 * omega, len(times), x0=-step)
    # horizontally exact (K_p = 50 would be 5 mm off at 0.2 s); vertically the posture task
    # (weight 10 on joint accelerations) takes its share of the knee bending: 0.6 mm
    assert np.max(np.abs(moved[:, :2] - sampled[:, :2])) < 1e-4
    assert np.max(np.abs(moved[:, 2] - sampled[:, 2])) < 1e-3
    # what remains is the weighted compromise with the posture task (1e4 vs 10)
    assert np.max(np.abs(moved[-1] - step)) < 1e-4


def test_support_feet_stay_put_without_admittance_error(wbc):
    model = _state(wbc)
    start = {f: model.sole_placement(f).copy() for f in Foot}
    _com0, trace = _run_com_step(wbc, np.array([0.03, 0.03, -0.02]), 1.0)
    model = _state(wbc)
    for foot in Foot:
        assert _sole_corners_moved_m(model, foot, start[foot]) < 1e-6
    assert np.linalg.norm(trace[-1][1]) > 0.04  # the CoM did move


def test_chest_stays_upright_while_the_com_moves(wbc):
    _com0, trace = _run_com_step(wbc, np.array([0.04, -0.03, -0.03]), 1.0)
    tilts = [np.linalg.norm(out.errors.chest_rad[:2]) for _t, _c, out in trace]
    assert max(tilts) < 5e-3  # 0.3° while the CoM moves 6 cm (chest 200 vs CoM 1e4)
    chest = _state(wbc).placement(wbc.model.chest_frame).rotation
    assert np.linalg.norm(pin.log3(chest @ wbc._chest_rest.T)) < 1e-4


def test_posture_returns_to_half_sitting_when_no_other_task_acts(model):
    """Arms and neck pushed off half-sitting, the CoM, chest and pelvis tasks weighted to
    nothing: the joints come back as the posture task's critically damped
    e(t) = e₀ (1 + √K_p t) e^{−√K_p t}, sampled at δ (upper-body gains K_p = 10 s⁻²,
    K_d = 2√10 s⁻¹; the legs keep Table IV's K_p = 1, K_d = 2)."""
    idle = TaskGains(1e-9, 0.0)
    config = WbcConfig(com=idle, chest=idle, pelvis=idle)
    wbc = WholeBodyController(model, DT_S, K_A, K_Z, config)
    upper = [i for i, n in enumerate(model.joint_names) if n.split("_")[1] in
             ("SHOULDER", "ELBOW", "WRIST") or n.startswith("NECK")]  # fmt: skip
    q = model.half_sitting_q.copy()
    middle = 0.5 * (model.lower_limits_rad + model.upper_limits_rad)[upper]
    offsets = np.where(middle > model.joint_positions(q)[upper], 0.15, -0.15)
    q[model.joint_q_index[upper]] += offsets
    wbc.reset(q)
    measured = _balanced(model)
    com = _state(wbc).com_m.copy()
    errors = []
    for k in range(round(6.0 / DT_S)):
        wbc.step(_inputs(k * DT_S, com, measured))
        errors.append(model.joint_positions(wbc.q - model.half_sitting_q)[upper])
    gains = config.upper_body_posture
    expected = _task_response(gains.stiffness_per_s2, gains.damping_per_s, len(errors),
                              x0=offsets)  # fmt: skip
    np.testing.assert_allclose(np.array(errors), expected, atol=1e-4)
    assert np.max(np.abs(errors[-1])) < 1e-5


# ------------------------------------------------------------------------------ force control
def _roll_pitch_rad(model, foot, start):
    return pin.log3(start.rotation.T @ model.sole_placement(foot).rotation)[:2]


def test_admittance_tilts_the_sole_as_13_says(wbc):
    """Left sole, moment error Δτ = (+8, −5) N m: (13) gives ω_r = K_a Δτ, integrated into
    the sole's target; (11) with the CoP task's gains, θ̈ = −K_d (θ̇ − ω_r) − K_p (θ − ω_r t),
    is what the sole does, and it turns at ω_r."""
    model = _state(wbc)
    com = model.com_m.copy()
    references = _balanced(model)
    measured = dict(references)
    error_nm = np.array([8.0, -5.0])
    left = references[Foot.LEFT]
    measured[Foot.LEFT] = SoleWrench(left.force_n, left.torque_nm + np.r_[error_nm, 0.0])
    start = {f: model.sole_placement(f).copy() for f in Foot}
    angles, rates = [], []
    for k in range(round(0.3 / DT_S)):
        out = wbc.step(_inputs(k * DT_S, com, measured, references))
        model = _state(wbc)
        angles.append(_roll_pitch_rad(model, Foot.LEFT, start[Foot.LEFT]))
        rates.append(out.errors.admittance_velocity[Foot.LEFT][:2])
    omega_r = K_A * error_nm
    np.testing.assert_allclose(rates[0], omega_r, rtol=1e-12)
    kd, kp = CONFIG.cop.damping_per_s, CONFIG.cop.stiffness_per_s2
    expected = _task_response(kp, kd, len(angles), reference_rate=omega_r, x0=np.zeros(2))
    np.testing.assert_allclose(np.array(angles), expected, atol=2e-6)
    rate = (angles[-1] - angles[-11]) / (10 * DT_S)
    np.testing.assert_allclose(rate, omega_r, rtol=1e-3)  # the rate of (13)
    assert np.all(np.sign(angles[-1]) == np.sign(omega_r))  # left edge up, heel up
    assert np.linalg.norm(angles[-1]) > 0.02
    # the sole's origin, its yaw and the other sole do not move
    assert np.linalg.norm(model.sole_placement(Foot.LEFT).translation - start[Foot.LEFT]
                          .translation) < 1e-6  # fmt: skip
    assert _sole_corners_moved_m(model, Foot.RIGHT, start[Foot.RIGHT]) < 2e-6


def test_ffdc_moves_the_feet_apart_as_14_to_16_say(wbc):
    model = _state(wbc)
    com = model.com_m.copy()
    weight = _weight_n(model)
    references = {Foot.LEFT: SoleWrench.from_cop(0.65 * weight, (0, 0)),
                  Foot.RIGHT: SoleWrench.from_cop(0.35 * weight, (0, 0))}  # fmt: skip
    measured = {f: SoleWrench.from_cop(0.5 * weight, (0, 0)) for f in Foot}
    v_df = K_Z * ((0.65 - 0.35) * weight - 0.0)  # (16)
    start = {f: model.sole_placement(f).translation[2] for f in Foot}
    heights = []
    for k in range(round(0.2 / DT_S)):
        out = wbc.step(_inputs(k * DT_S, com, measured, references))
        heights.append([_state(wbc).sole_placement(f).translation[2] - start[f] for f in Foot])
    assert out.errors.ffdc_velocity_difference_mps == pytest.approx(v_df, rel=1e-12)
    np.testing.assert_allclose(out.errors.admittance_velocity[Foot.LEFT][2], -0.5 * v_df)
    np.testing.assert_allclose(out.errors.admittance_velocity[Foot.RIGHT][2], 0.5 * v_df)
    heights = np.array(heights)
    velocity = np.diff(heights, axis=0)[-10:].mean(axis=0) / DT_S
    np.testing.assert_allclose(velocity, [-0.5 * v_df, 0.5 * v_df], rtol=0.02)  # (14), (15)
    assert abs(heights[-1].sum()) < 1e-6  # the mean height is held
    assert heights[-1][0] < -0.5 * v_df * 0.15  # left down by about ½ v_δf t


# ------------------------------------------------------------------------------ swing
def _swing_run(wbc, target, lift_off_s, touchdown_s, contact_from_s, end_s, replan=None):
    """Step the left foot; the measured left force is the full weight from ``contact_from_s``
    on (before: zero once lifted); ``replan`` (t, target) moves the target from t on.
    Returns the outputs and the left sole's positions."""
    model = _state(wbc)
    com = model.com_m.copy()
    weight = _weight_n(model)
    outputs, positions = [], []
    for k in range(round(end_s / DT_S)):
        t = k * DT_S
        moved = replan is not None and t >= replan[0]
        step = SwingStep(Foot.LEFT, replan[1] if moved else target, lift_off_s, touchdown_s)
        left_force = weight if (t < lift_off_s or t >= contact_from_s) else 0.0
        measured = {Foot.LEFT: SoleWrench.from_cop(left_force, (0, 0)),
                    Foot.RIGHT: SoleWrench.from_cop(weight - left_force, (0, 0))}  # fmt: skip
        outputs.append(wbc.step(_inputs(t, com, measured, measured, step)))
        positions.append(_state(wbc).sole_placement(Foot.LEFT).translation.copy())
    return outputs, np.array(positions)


def test_swing_foot_follows_its_trajectory_and_lands_on_target(wbc):
    target = SolePose(0.15, 0.12, 0.2)
    outputs, positions = _swing_run(wbc, target, 0.1, 0.8, contact_from_s=0.8, end_s=1.2)
    swinging = [o for o in outputs if Foot.LEFT not in o.support]
    assert 0.69 <= len(swinging) * DT_S <= 0.71
    tracking = max(
        np.linalg.norm(o.errors.swing_m) for o in swinging if o.errors.swing_m is not None
    )
    assert tracking < 5e-3
    landing = next(i for i, o in enumerate(outputs) if o.touchdown is Foot.LEFT)
    assert landing * DT_S == pytest.approx(0.8, abs=1e-9)
    touched = positions[landing - 1]  # the sole where the touchdown was detected
    np.testing.assert_allclose(touched, [0.15, 0.12, 0.0], atol=1e-3)
    # it stays there (its small landing speed is damped by (11) along the normal)
    np.testing.assert_allclose(positions[-1], touched, atol=1e-4)
    sole = _state(wbc).sole_placement(Foot.LEFT)
    assert frame_yaw_rad(sole) == pytest.approx(0.2, abs=2e-3)
    assert max(p[2] for p in positions) == pytest.approx(CONFIG.swing_apex_height_m, abs=3e-3)
    assert outputs[-1].support == frozenset(Foot)


def test_early_touchdown_stops_the_foot_where_it_touched(wbc):
    outputs, positions = _swing_run(wbc, SolePose(0.15, 0.1), 0.1, 0.8, contact_from_s=0.7,
                                    end_s=1.0)  # fmt: skip
    landing = next(i for i, o in enumerate(outputs) if o.touchdown is Foot.LEFT)
    assert landing * DT_S == pytest.approx(0.7, abs=1e-9)
    touched = positions[landing - 1]
    assert touched[2] > 0.002  # still above the ground at 6/7 of the swing
    # held where it touched: horizontally by the contact, along the normal by the damping of
    # (11), which lets its landing speed (about 6 cm/s) carry it v / K_d = 0.4 mm further
    np.testing.assert_allclose(positions[-1][:2], touched[:2], atol=1e-4)
    assert positions[-1][2] == pytest.approx(touched[2], abs=1e-3)


def test_late_touchdown_keeps_descending_until_contact(wbc):
    outputs, positions = _swing_run(wbc, SolePose(0.15, 0.1), 0.1, 0.8, contact_from_s=0.9,
                                    end_s=1.1)  # fmt: skip
    assert all(Foot.LEFT not in o.support for o in outputs[round(0.1 / DT_S) : round(0.9 / DT_S)])
    landing = next(i for i, o in enumerate(outputs) if o.touchdown is Foot.LEFT)
    assert landing * DT_S == pytest.approx(0.9, abs=1e-9)
    # 0.1 s late at 5 cm/s: 5 mm planned; the sole lags its descent (3.1 mm) since the arms,
    # held by the upper-body posture, no longer help the legs keep the CoM centred
    descent = CONFIG.late_touchdown_descent_mps * 0.1
    assert -1.3 * descent < positions[landing - 1][2] < -0.5 * descent


def test_a_step_replanned_mid_swing_lands_on_its_new_target(wbc):
    outputs, positions = _swing_run(wbc, SolePose(0.1, 0.1), 0.1, 0.8, contact_from_s=0.8,
                                    end_s=0.9, replan=(0.4, SolePose(0.2, 0.15, -0.1)))  # fmt: skip
    landing = next(i for i, o in enumerate(outputs) if o.touchdown is Foot.LEFT)
    # the longer, later step is tracked with the CoM task (weight 1e4) holding the CoM
    # between the feet against the swing leg (5000), the pelvis held upright (50) and the
    # arms by the upper-body posture: the sole arrives 2 mm short and 6.5 mm high (1.3 mm
    # without those two tasks; this CoM, held between the feet, is not where walking puts
    # it), the late descent goes on
    np.testing.assert_allclose(positions[landing - 1][:2], [0.2, 0.15], atol=2.5e-3)
    assert 0.0 <= positions[landing - 1][2] < 8e-3
    assert frame_yaw_rad(_state(wbc).sole_placement(Foot.LEFT)) == pytest.approx(-0.1, abs=2e-3)


def test_a_landed_step_is_not_lifted_again(wbc):
    outputs, _positions = _swing_run(wbc, SolePose(0.1, 0.1), 0.1, 0.8, contact_from_s=0.6,
                                     end_s=1.0)  # fmt: skip
    landing = next(i for i, o in enumerate(outputs) if o.touchdown is Foot.LEFT)
    assert all(o.support == frozenset(Foot) for o in outputs[landing:])


# ------------------------------------------------------------------------------ limits, input
def test_joint_limits_are_never_crossed(wbc, model):
    """The CoM is asked 40 cm down: the knees bend onto their limit (2.618 rad), never past
    it, and joint speeds stay within the URDF's limits."""
    com = _state(wbc).com_m + np.array([0.0, 0.0, -0.4])
    measured = _balanced(model)
    lower, upper = model.lower_limits_rad, model.upper_limits_rad
    speeds = model.velocity_limits_radps
    knee = model.joint_names.index("L_KNEE")
    closest = math.inf
    for k in range(round(1.0 / DT_S)):
        out = wbc.step(_inputs(k * DT_S, com, measured))
        q = out.joint_positions_rad
        assert np.all(q >= lower) and np.all(q <= upper)
        assert np.all(np.abs(wbc.v[model.joint_v_index]) <= speeds + 1e-9)
        closest = min(closest, upper[knee] - q[knee])
    assert closest < 1e-4  # the limit was reached: the test can fail


def test_bad_input_is_refused_and_the_last_command_held(wbc, model):
    com = _state(wbc).com_m.copy()
    measured = _balanced(model)
    good = wbc.step(_inputs(0.0, com + [0.01, 0, 0], measured))
    q = wbc.q.copy()
    bad_inputs = [
        _inputs(DT_S, com + [math.nan, 0, 0], measured),
        _inputs(DT_S, com, {Foot.LEFT: measured[Foot.LEFT]}),  # no right wrench
        _inputs(DT_S, com, measured, {"left": measured[Foot.LEFT]}),  # unknown foot
        _inputs(DT_S, com, measured, {Foot.LEFT: SoleWrench(np.full(3, np.inf), ZERO)}),
        _inputs(DT_S, com, measured, None, SwingStep(Foot.LEFT, SolePose(0, math.nan), 0, 1)),
    ]
    messages = ["CoM reference", "both feet", "unknown foot", "left reference force",
                "swing target"]  # fmt: skip
    for inputs, message in zip(bad_inputs, messages, strict=True):
        with pytest.raises(InvalidInputError, match=message):
            wbc.step(inputs)
        assert wbc.last_output is good
        np.testing.assert_array_equal(wbc.q, q)
    assert wbc.step(_inputs(DT_S, com, measured)).t_s == DT_S  # and it goes on


# ------------------------------------------------------------------------------ other robots
@pytest.mark.parametrize(
    "robot, step",
    [("talos", [0.02, 0.02, -0.01]), ("g1", [0.02, 0.02, -0.01]),
     ("h1", [0.02, 0.0, -0.01])],  # H1 has no ankle roll: its soles would have to roll
)  # fmt: skip
def test_com_shift_on_other_robots(robot, step):
    model = RobotModel(model_spec(robot))
    wbc = WholeBodyController(model, DT_S, K_A, K_Z)
    start = {f: model.sole_placement(f).copy() for f in Foot}
    step = np.array(step)
    _com0, trace = _run_com_step(wbc, step, 1.0)
    np.testing.assert_allclose(trace[-1][1], step, atol=5e-4)
    model = _state(wbc)
    for foot in Foot:
        assert (
            np.linalg.norm(model.sole_placement(foot).translation - start[foot].translation) < 1e-5
        )


def _early_landing(model, config, contact_from_s, end_s=0.9, unloaded_n=None):
    """The left foot lands at ``contact_from_s`` (planned touchdown 0.8 s) on its toe, with
    300 N at x = 8 cm (``unloaded_n`` from 0.85 s); the references are the plan's single
    support on the right foot."""
    wbc = WholeBodyController(model, DT_S, K_A, K_Z, config)
    com = _state(wbc).com_m.copy()
    weight = _weight_n(model)
    outputs = []
    for k in range(round(end_s / DT_S)):
        t = k * DT_S
        step = SwingStep(Foot.LEFT, SolePose(0.15, 0.1), 0.1, 0.8)
        left = 300.0 if t >= contact_from_s else (weight if t < 0.1 else 0.0)
        if unloaded_n is not None and t >= 0.85:
            left = unloaded_n
        measured = {Foot.LEFT: SoleWrench.from_cop(left, (0.08, 0.0)),
                    Foot.RIGHT: SoleWrench.from_cop(weight - left, (0.0, 0.0))}  # fmt: skip
        references = measured if t < 0.1 else {Foot.RIGHT: measured[Foot.RIGHT]}
        outputs.append(wbc.step(_inputs(t, com, measured, references, step)))
    return outputs, weight


def test_an_early_touchdown_complies_and_is_unloaded_when_much_too_early(model):
    """``touchdown_compliance``: the sole landed before the plan's double support gets (13)
    towards a centred CoP at the rate of a sole carrying the plan's weight W (the right
    sole's reference here, W − 300 N): ω_y = K_a (W / f_z) τ_y = −K_a W x;
    ``early_touchdown_unload_s``: landed more than that early, it also gets a zero normal
    force reference, and FFDC (16) runs on the pair with the plan's weight on the right
    foot."""
    config = WbcConfig(touchdown_compliance=True, early_touchdown_unload_s=0.08)
    for contact_from_s, unloaded in ((0.7, True), (0.75, False)):
        outputs, weight = _early_landing(model, config, contact_from_s)
        out = outputs[-1]
        assert Foot.LEFT in out.support
        pitch_rate = out.errors.admittance_velocity[Foot.LEFT][1]
        assert pitch_rate == pytest.approx(-K_A * (weight - 300.0) * 0.08, rel=1e-9)
        v_df = K_Z * ((0.0 - (weight - 300.0)) - (300.0 - (weight - 300.0)))
        expected = v_df if unloaded else 0.0
        assert out.errors.ffdc_velocity_difference_mps == pytest.approx(expected, abs=1e-12)
    # 5 N, below 3 % of W: its CoP is not trusted, the sole is held
    outputs, _ = _early_landing(model, config, 0.75, unloaded_n=5.0)
    np.testing.assert_array_equal(outputs[-1].errors.admittance_velocity[Foot.LEFT], 0.0)
    outputs, _ = _early_landing(model, WbcConfig(), 0.7)  # default: held, no force control
    assert Foot.LEFT not in outputs[-1].errors.moment_error_nm
    np.testing.assert_array_equal(outputs[-1].errors.admittance_velocity[Foot.LEFT], 0.0)
    assert outputs[-1].errors.ffdc_velocity_difference_mps == 0.0


def test_a_tilted_swing_lands_tilted(wbc):
    """A step with a target tilt (the ground plane's, walking_controller) lands with the
    sole's normal on that plane: 5° nose up, uphill along x, on a target 15 mm higher."""
    model = _state(wbc)
    com = model.com_m.copy()
    weight = _weight_n(model)
    tilt = (0.0, -math.radians(5.0))
    step = SwingStep(Foot.LEFT, SolePose(0.15, 0.096, 0.0), 0.1, 0.8, 0.015, tilt)
    for k in range(round(0.8 / DT_S)):
        t = k * DT_S
        left_force = weight if t < 0.1 else 0.0
        measured = {Foot.LEFT: SoleWrench.from_cop(left_force, (0, 0)),
                    Foot.RIGHT: SoleWrench.from_cop(weight - left_force, (0, 0))}  # fmt: skip
        wbc.step(_inputs(t, com, measured, measured, step))
    sole = _state(wbc).sole_placement(Foot.LEFT)
    pitch = -math.asin(float(sole.rotation[2, 0]))
    assert pitch == pytest.approx(-math.radians(5.0), abs=math.radians(0.3))
    assert abs(math.asin(float(sole.rotation[2, 1]))) < math.radians(0.3)  # no roll
    np.testing.assert_allclose(sole.translation, [0.15, 0.096, 0.015], atol=3e-3)
