"""Whole-body task-space QP of Sec. VII (Table IV), integrated into joint position commands.

mc_rtc-style kinematic control: every whole-body period δ the QP chooses the floating-base
and joint accelerations a of the controller's own *control robot* (its configuration q and
velocity v, not the measured ones); they are integrated twice, v⁺ = v + a δ,
q⁺ = q ⊕ δ (v + ½ δ a), and the joints of q⁺ are the position commands of the servos. The
measured robot enters through the references (MPC, force distribution) and the measured wrenches of
the force-control tasks.

QP layout, one solve per tick:

    Variables    a (nv): base (6, in the base frame) and joint accelerations
    Objective    Σ_k w_k ‖J_k a + J̇_k v − ẍ_k‖² + ε ‖a‖² (divided by the largest w_k),
                 tasks k of Table IV (CoM, chest, pelvis, swing foot in
                 :mod:`~closedloop_walking.core.wbc_tasks`) with
                 ẍ_k = ẍ_r + K_d (ẋ_r − ẋ) + K_p (x_r − x):
                 CoM (3)            the MPC's CoM position, velocity and acceleration
                 CoP (2 or 3/foot)  admittance (11)-(13) on each support sole's roll and
                                    pitch; in double support FFDC (14)-(16) on its normal
                 swing foot (6)     :class:`~closedloop_walking.core.swing.SwingTrajectory`
                 chest (3)          upright, heading = mean yaw of the two soles
                 pelvis (3)         the same for the floating base (not in Table IV)
                 posture (nj)       half-sitting: low gain on the legs, stiffer elsewhere
    Equalities   each support sole's remaining components (x, y, yaw; and normal in single
                 support; in double support the sum of the two normals, which FFDC leaves
                 unchanged): a stiff PD back to the contact pose, the foot stays put
    Inequalities joint velocities v⁺ within their limits and joint positions approaching
                 their limits at most by the fraction ρ of the distance left per tick:
                 ρ (q_min − q) ≤ q⁺ − q ≤ ρ (q_max − q), so q⁺ never crosses a limit

Contacts. A support foot lifts when the plan's :class:`SwingStep` says so (at its lift-off
time t_ds); a swinging foot becomes a support when its measured normal force passes a
threshold once past the swing's apex (early touchdown: it stops where it touched), or,
after the planned touchdown t_s without contact, keeps descending slowly until then (late
touchdown). The contact pose is the sole's pose at the switch.

Each support sole tracks a *target pose*: the contact pose at touchdown, moved every tick by
the admittance velocity references of (13)-(15) (as mc_rtc's admittance tasks integrate
theirs). The CoP task is (11) about it, ẍ = −K_d (V − V_r) − K_p e, with Table IV's
K_d = 150 s⁻¹ and K_p = 1 s⁻² (a weak spring on the target pose error e); the contact
components are held to the target by a stiff PD (``contact_stiffness_per_s2``) rather than
a bare zero acceleration, which would let integration errors accumulate.

Integration is exact for a constant acceleration over δ: q⁺ = q ⊕ δ (v + ½ δ a). (The
semi-implicit q ⊕ δ v⁺ moves a sole held at zero task acceleration by ½ δ² J̇v per tick:
20 µrad of roll for a 5 cm CoM shift on JVRC-1, instead of 0.2 µrad.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.footsteps import Foot, mean_angle
from closedloop_walking.core.force_control import (
    SoleWrench,
    admittance_angular_velocity,
    ffdc_velocity_difference,
    ffdc_vertical_velocities,
    tracking_acceleration,
)
from closedloop_walking.core.qp import DenseQp, QpProblem
from closedloop_walking.core.robot_model import RobotModel, frame_yaw_rad
from closedloop_walking.core.swing import SwingTrajectory, tilt_of
from closedloop_walking.core.wbc_config import TaskGains, WbcConfig
from closedloop_walking.core.wbc_io import (
    SwingStep,
    TaskErrors,
    WbcInput,
    WbcOutput,
    validated,
)
from closedloop_walking.core.wbc_tasks import (
    com_task,
    orientation_task,
    swing_task,
    upright_error,
)

_max_reduce = np.maximum.reduce  # np.max without its Python wrapper (the same reduction)
_any = np.logical_or.reduce  # ndarray.any without its Python wrapper
_FEET = frozenset(Foot)
_CENTRED = SoleWrench(np.zeros(3), np.zeros(3))  # no force, CoP at the sole centre
_CENTRED.force_n.flags.writeable = _CENTRED.torque_nm.flags.writeable = False

__all__ = ["SwingStep", "TaskErrors", "TaskGains", "WbcConfig", "WbcInput", "WbcOutput",
           "WholeBodyController"]  # fmt: skip

# sole-frame components in pinocchio's order: linear x, y, z, angular x, y, z
_NORMAL, _ROLL, _PITCH = 2, 3, 4
_HARD_SINGLE = np.array([0, 1, 2, 5])  # x, y, normal, yaw
_HARD_DOUBLE = np.array([0, 1, 5])
_SOFT_SINGLE = np.array([_ROLL, _PITCH])
_SOFT_DOUBLE = np.array([_NORMAL, _ROLL, _PITCH])
_REPORTED = np.array([_ROLL, _PITCH, _NORMAL])  # the admittance velocities reported per foot
_SETTLING_MIN_LOAD = 0.03
"""Fraction of the weight below which an early-landed sole's CoP is not trusted (no
compliance; see :meth:`WholeBodyController._contact_rows`)."""
_SAME_TIME_S = 1e-6


# ---------------------------------------------------------------------------- contact states
@dataclass(frozen=True)
class _Support:
    pose: pin.SE3  # target pose of the sole in the world: the contact pose moved by (13)-(15)


@dataclass(frozen=True)
class _Swing:
    step: SwingStep
    trajectory: SwingTrajectory


MAX_INTEGRATED_PERIODS = 2
"""Most periods δ one update integrates the control robot over; after a longer gap it lags
the time that passed. In process, JVRC-1 at 0.2 m/s answering only every third tick: with 3δ
per update the QP failed 70 times in 6 s (a failed QP runs to its iteration limit: a slow
tick, then a longer gap), with at most 2δ once; answering every tick but two ticks late, or
every second tick, it walks either way."""


def elapsed_periods(t_s: float, last_t_s: float, period_s: float) -> int:
    """Whole periods δ from the last update at ``last_t_s`` to ``t_s`` [s], at least one (one
    before the first update, NaN): a controller that runs free and missed sensor ticks
    integrates its control robot and references over the time that passed, not over δ, or it
    falls behind the robot (in process, answering every second tick with δ per update fell
    at 3.3 s, walking at 0.2 m/s)."""
    if math.isnan(last_t_s):
        return 1
    return max(round((t_s - last_t_s) / period_s), 1)


class WholeBodyController:
    """The QP of the module docstring on ``model``; one :meth:`step` per period δ.

    ``admittance_gain`` K_a [rad/(N m s)] of (13), ``ffdc_gain`` K_z [m/(N s)] of (16),
    ``period_s`` δ [s] (``force_control`` of the robot's YAML, Table I).
    """

    def __init__(
        self,
        model: RobotModel,
        period_s: float,
        admittance_gain: float,
        ffdc_gain: float,
        config: WbcConfig | None = None,
    ):
        if not period_s > 0.0:
            raise ValueError(f"whole-body period must be > 0 s (got {period_s})")
        self.model = model
        self.period_s = float(period_s)
        self._dt = self.period_s  # this tick's integration step [s]: the time since the last tick
        self.admittance_gain = float(admittance_gain)
        self.ffdc_gain = float(ffdc_gain)
        self.config = config or WbcConfig()
        self._touchdown_force_n = self.config.touchdown_force_ratio * model.mass_kg * GRAVITY_MPS2
        c = self.config
        self._swing_fractions = (
            c.swing_takeoff_fraction,
            c.swing_landing_fraction,
            c.swing_plateau_fraction,
        )
        self._build_constant_blocks()
        self._qps: dict[int, DenseQp] = {}
        self.reset()

    def _build_constant_blocks(self) -> None:
        """Posture Hessian, regularisation and the joint-limit rows: fixed for the model."""
        m, c = self.model, self.config
        nv, joints_v = m.nv, m.joint_v_index
        self._selection = np.zeros((len(joints_v), nv))
        self._selection[np.arange(len(joints_v)), joints_v] = 1.0
        # the cost is divided by the largest weight: the same minimiser, better scaled
        weights = (c.com.weight, c.cop.weight, c.swing_foot.weight, c.chest.weight,
                   c.pelvis.weight, c.posture.weight, c.upper_body_posture.weight)  # fmt: skip
        self._cost_scale = 1.0 / max(weights)
        legs = _leg_joints(m)
        gains = [c.posture if name in legs else c.upper_body_posture for name in m.joint_names]
        self._posture_weight = np.array([g.weight for g in gains])
        self._posture_kp = np.array([g.stiffness_per_s2 for g in gains])
        self._posture_kd = np.array([g.damping_per_s for g in gains])
        self._hessian_constant = (self._selection.T * self._posture_weight) @ self._selection
        self._hessian_constant += c.regularization * np.eye(nv)
        self._hessian_constant *= self._cost_scale
        self._posture_gradient_weight = self._posture_weight * self._cost_scale
        self._lower_rad, self._upper_rad = m.lower_limits_rad, m.upper_limits_rad
        self._speed_radps = m.velocity_limits_radps
        # the bounds of _problem, upper row then lower row (joint position limits, speeds)
        self._limits_rad = np.stack([self._upper_rad, self._lower_rad])
        self._speeds_radps = np.stack([self._speed_radps, -self._speed_radps])
        self._weights_memo: dict[tuple, np.ndarray] = {}  # task rows' sizes and weights -> w
        self._half_sitting_joints = m.joint_positions(m.half_sitting_q)
        # (11)'s gains for a support sole's CoP task and for the stiff hold of its contact
        k_p = c.contact_stiffness_per_s2
        self._contact_damping = np.array([[c.cop.damping_per_s], [2.0 * math.sqrt(k_p)]])
        self._contact_stiffness = np.array([[c.cop.stiffness_per_s2], [k_p]])
        m.update(m.half_sitting_q, np.zeros(nv))
        self._chest_rest = m.placement(m.chest_frame).rotation.copy()  # soles' yaw: 0
        self._pelvis_rest = m.placement(m.base_frame).rotation.copy()

    def reset(self, q: np.ndarray | None = None) -> WbcOutput:
        """Start from ``q`` (default: half-sitting) at rest, both feet in support."""
        m = self.model
        self.q = (m.half_sitting_q if q is None else require_finite("q", q, (m.nq,))).copy()
        self.v = np.zeros(m.nv)
        m.update(self.q, self.v)
        self._feet: dict[Foot, _Support | _Swing] = {
            foot: _Support(m.sole_placement(foot).copy()) for foot in Foot
        }
        self._landed: dict[Foot, float] = {}  # lift-off time of the step each foot landed
        # each foot's last touchdown: (time [s], how long before its plan it landed [s])
        self._touchdowns: dict[Foot, tuple[float, float]] = dict.fromkeys(Foot, (-math.inf, 0.0))
        for qp in self._qps.values():
            qp.reset()
        self.last_output = WbcOutput(
            math.nan, m.joint_names, m.joint_positions(self.q), frozenset(Foot), None
        )
        return self.last_output

    def resume(
        self,
        q: np.ndarray,
        v: np.ndarray,
        landed: dict[Foot, tuple[float, float]],
        swing: SwingStep | None = None,
        lift_off_sole: pin.SE3 | None = None,
    ) -> WbcOutput:
        """Start mid-walk (a restarted controller) from ``q``, ``v`` (the estimate): the feet
        of ``landed`` in support, each with its touchdown time and the lift-off time of the
        step it landed [s] (−inf, −inf: on the ground since the start); the other foot on
        the swing of ``swing``, lifted at ``lift_off_sole`` (its sole's pose when it left
        the ground: the plan's contact before the step), so that its trajectory is the one
        the controller that stopped was tracking."""
        self.reset(q)
        self.v = require_finite("v", v, (self.model.nv,)).copy()
        self.model.update(self.q, self.v)
        self._feet = {foot: _Support(self.model.sole_placement(foot).copy()) for foot in landed}
        for foot, (touchdown_s, lift_off_s) in landed.items():
            self._touchdowns[foot] = (touchdown_s, 0.0)
            if math.isfinite(lift_off_s):
                self._landed[foot] = lift_off_s
        if swing is not None:
            if swing.foot in landed:
                raise InvalidInputError(f"the {swing.foot.value} foot cannot swing and stand")
            self._feet[swing.foot] = self._lifted(swing, lift_off_sole)
        missing = set(Foot) - set(self._feet)
        if missing:
            raise InvalidInputError(f"resume: no state for the {missing.pop().value} foot")
        self.last_output = replace(self.last_output, support=self.support)
        return self.last_output

    @property
    def support(self) -> frozenset[Foot]:
        return frozenset(f for f, s in self._feet.items() if isinstance(s, _Support))

    @property
    def touchdown_times_s(self) -> dict[Foot, float]:
        """Each support sole's touchdown time [s] (−inf for a sole on the ground since
        :meth:`reset`)."""
        return {foot: self._touchdowns[foot][0] for foot in self.support}

    # ---------------------------------------------------------------------------- one tick
    def step(self, inputs: WbcInput) -> WbcOutput:
        """One whole-body update. Raises :class:`InvalidInputError` on bad input and
        :class:`~closedloop_walking.core.qp.InfeasibleQpError` on a failed QP; in both cases
        nothing changes and :attr:`last_output` still holds the last valid command."""
        inputs = validated(inputs)
        m = self.model
        periods = elapsed_periods(inputs.t_s, self.last_output.t_s, self.period_s)
        self._dt = self.period_s * min(periods, MAX_INTEGRATED_PERIODS)
        m.update(self.q, self.v)
        feet, landed, touchdown, early_s = self._contact_transitions(inputs)
        joints, speeds = m.joint_positions(self.q), self.v[m.joint_v_index]
        rows, posture_acc, equalities, errors = self._tasks(inputs, feet, joints, speeds)
        problem = self._problem(rows, posture_acc, equalities, joints, speeds)
        n_eq = len(equalities[1])
        if n_eq not in self._qps:
            self._qps[n_eq] = DenseQp(m.nv, n_eq, len(self._lower_rad))
        a = self._qps[n_eq].solve(problem, "whole-body QP")
        self.q, self.v = self._integrated(a, joints)
        self._feet, self._landed = feet, landed
        if touchdown is not None:
            self._touchdowns[touchdown] = (inputs.t_s, early_s)
        self.last_output = WbcOutput(
            inputs.t_s, m.joint_names, m.joint_positions(self.q), self.support, touchdown, errors
        )
        return self.last_output

    def _integrated(self, a: np.ndarray, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q ⊕ δ (v + ½ δ a), v + δ a; joints clipped into their limits (the QP meets them
        to its tolerance; a joint that started beyond one, ``joints`` of q, is kept where it
        was)."""
        m, dt = self.model, self._dt
        q = m.integrate(self.q, dt * (self.v + 0.5 * dt * a))
        index = m.joint_q_index
        low, high = np.minimum(self._lower_rad, joints), np.maximum(self._upper_rad, joints)
        q[index] = np.minimum(np.maximum(q[index], low), high)  # np.clip, without its wrapper
        return q, self.v + dt * a

    # ---------------------------------------------------------------------------- contacts
    def _contact_transitions(self, inputs: WbcInput):
        """The feet's states and landed steps after this tick's lift-off or touchdown, the
        foot that touched down and how long before its planned touchdown [s] (nothing is
        committed here)."""
        feet, landed, touchdown, early_s = dict(self._feet), dict(self._landed), None, 0.0
        step = inputs.swing
        for foot, state in self._feet.items():
            if not isinstance(state, _Swing):
                continue
            replanned = step is not None and step is not state.step
            if replanned and _same_step(step, state.step) and step != state.step:
                moved = state.trajectory.retargeted(
                    inputs.t_s,
                    _target_m(step),
                    step.target.yaw_rad,
                    step.touchdown_s,
                    step.target_tilt_rad,
                )  # the step was re-planned mid-swing
                feet[foot] = state = _Swing(step, moved)
            if self._touches_down(foot, state, inputs):
                feet[foot] = _Support(self.model.sole_placement(foot).copy())
                landed[foot] = state.step.lift_off_s
                touchdown, early_s = foot, state.step.touchdown_s - inputs.t_s
        if step is not None and touchdown is None and _may_lift(step, feet, landed, inputs.t_s):
            feet[step.foot] = self._lifted(step)
        return feet, landed, touchdown, early_s

    def _touches_down(self, foot: Foot, state: _Swing, inputs: WbcInput) -> bool:
        """Measured normal force above the threshold, past the swing's apex."""
        past_apex = inputs.t_s >= state.trajectory.apex_s
        force = inputs.measured_wrenches[foot].normal_force_n
        return past_apex and force >= self._touchdown_force_n

    def _lifted(self, step: SwingStep, sole: pin.SE3 | None = None) -> _Swing:
        """The swing of ``step`` from ``sole`` (default: the sole's current pose and tilt)."""
        sole = self.model.sole_placement(step.foot) if sole is None else sole
        trajectory = SwingTrajectory(
            sole.translation.copy(), frame_yaw_rad(sole), _target_m(step), step.target.yaw_rad,
            step.lift_off_s, step.touchdown_s, self.config.swing_apex_height_m,
            self.config.late_touchdown_descent_mps,
            *(f * (step.touchdown_s - step.lift_off_s) for f in self._swing_fractions),
            self.config.swing_descends_through, tuple(tilt_of(sole.rotation[:, 2])),
            step.target_tilt_rad, self.config.swing_max_rise_speed_mps,
        )  # fmt: skip
        return _Swing(step, trajectory)

    # ---------------------------------------------------------------------------- tasks
    def _tasks(self, inputs: WbcInput, feet: dict, joints: np.ndarray, speeds: np.ndarray):
        """Rows (J, ẍ − J̇v, w) of every task but the posture, the posture's desired joint
        accelerations (its rows are constant), the equality rows, the errors; ``joints``
        [rad] and ``speeds`` [rad/s] of the control robot's q and v."""
        m, c = self.model, self.config
        rows = []
        com_error, row = com_task(m, inputs, c.com)
        rows.append(row)
        yaws = [frame_yaw_rad(m.sole_placement(f)) for f in (Foot.LEFT, Foot.RIGHT)]
        heading = pin.rpy.rpyToMatrix(0.0, 0.0, mean_angle(*yaws))  # the soles' mean heading
        chest_error = upright_error(m, m.chest_frame, self._chest_rest, heading)
        rows.append(orientation_task(m, m.chest_frame, chest_error, c.chest))
        pelvis_error = upright_error(m, m.base_frame, self._pelvis_rest, heading)
        rows.append(orientation_task(m, m.base_frame, pelvis_error, c.pelvis))
        swing_error = None
        for foot, state in feet.items():
            if isinstance(state, _Swing):
                frame = m.sole_frames[foot]
                swing_error, row = swing_task(m, frame, state.trajectory, inputs.t_s, c.swing_foot)
                rows.append(row)
        equalities, moment_errors, velocities, v_df = self._contact_rows(inputs, feet, rows)
        posture_error = self._half_sitting_joints - joints
        posture_acc = self._posture_kp * posture_error
        posture_acc -= self._posture_kd * speeds
        errors = TaskErrors(
            com_error, chest_error, float(_max_reduce(np.abs(posture_error))), swing_error,
            moment_errors, velocities, v_df,
        )  # fmt: skip
        return rows, posture_acc, equalities, errors

    def _contact_rows(self, inputs: WbcInput, feet: dict, rows: list):
        """Admittance (11)-(13) and FFDC (14)-(16) rows of each support sole (appended to
        ``rows``), and the equality rows holding its other components.

        A sole that touched down before the plan's double support has no reference wrench
        (the plan is in single support on the other foot). With ``touchdown_compliance``
        its (13) runs with τ_r = 0, a CoP at its centre: a sole landed on an obstacle's
        edge rotates about that edge onto what it touched, as a compliant ankle would,
        instead of being held at its touchdown orientation. With
        ``early_touchdown_unload_s`` a sole that landed more than that before its planned
        touchdown also gets a zero normal force reference: FFDC (16) then runs on the two
        soles with the plan's whole weight on the support, and (14)-(15) lift the early
        sole's share off it until the plan's double support (its reference wrench then
        comes from the force distribution). Measured on JVRC-1 (docs/terrain-diagnosis.md,
        fourth pass): a sole landed 135 ms early on a 15 mm platform took 330-360 N within
        50 ms, the measured ZMP left the command by 15 cm towards it, the DCM started the
        single support on that sole 8.5 cm inside its centre and the robot fell; unloaded,
        it carried 18 N after 50 ms and the robot walked on. On flat ground touchdowns are
        40-60 ms early: with a threshold of 80 ms flat walking is unchanged.

        With ``touchdown_compliance`` such a sole also turns at the rate of a sole carrying
        the whole weight: its K_a is scaled by m g / f_z (the CoP error, not the moment,
        sets the rate; no compliance below 3 % of the weight, where the CoP is not
        measured). An unloaded sole landed on an obstacle's edge otherwise hardly turned:
        K_a f_z d = 0.02 × 18 N × 0.1 m gives 0.04 rad/s, and it was still on its edge when
        the plan's double support loaded it (JVRC-1 on the 1 cm random floor,
        docs/terrain-diagnosis.md, seventh pass)."""
        c = self.config
        support = [f for f in (Foot.LEFT, Foot.RIGHT) if isinstance(feet[f], _Support)]
        double = len(support) == 2
        # per foot: row 0 the velocity reference of the CoP task (13)-(15), row 1 the contact
        # hold's (zero)
        reference_velocity = {f: np.zeros((2, 6)) for f in support}
        moment_errors, v_df = {}, 0.0
        references = dict(inputs.reference_wrenches)
        weight = sum(w.normal_force_n for w in references.values())
        centred = _CENTRED
        early = [f for f in support if references and f not in references]
        admittance = dict.fromkeys(support, self.admittance_gain)
        compliant = set()  # touched down early: (13) to a centred CoP, no force control
        for foot in early:
            if 0.0 < c.early_touchdown_unload_s < self._touchdowns[foot][1]:
                references[foot] = centred
            elif c.touchdown_compliance:
                compliant.add(foot)
            if c.touchdown_compliance:
                load = inputs.measured_wrenches[foot].normal_force_n
                settles = load > _SETTLING_MIN_LOAD * weight
                admittance[foot] = self.admittance_gain * weight / load if settles else 0.0
        for foot in support:
            reference = centred if foot in compliant else references.get(foot)
            if reference is not None:
                measured = inputs.measured_wrenches[foot]
                moment_errors[foot] = measured.torque_nm[:2] - reference.torque_nm[:2]
                reference_velocity[foot][0, _ROLL : _PITCH + 1] = admittance_angular_velocity(
                    admittance[foot], measured, reference
                )
        if double and references.keys() >= _FEET:
            ref, meas = references, inputs.measured_wrenches
            v_df = ffdc_velocity_difference(
                self.ffdc_gain, ref[Foot.LEFT].normal_force_n, ref[Foot.RIGHT].normal_force_n,
                meas[Foot.LEFT].normal_force_n, meas[Foot.RIGHT].normal_force_n,
            )  # fmt: skip
            left, right = ffdc_vertical_velocities(v_df)
            reference_velocity[Foot.LEFT][0, _NORMAL] = left
            reference_velocity[Foot.RIGHT][0, _NORMAL] = right
        hard, soft = (_HARD_DOUBLE, _SOFT_DOUBLE) if double else (_HARD_SINGLE, _SOFT_SINGLE)
        eq_rows, eq_targets, normals = [], [], []
        for foot in support:
            jacobian, drift, velocity, error = self._sole_state(foot, feet[foot].pose)
            # (11) for the CoP task (row 0) and the stiff hold of the contact (row 1)
            targets = tracking_acceleration(
                self._contact_damping, velocity, reference_velocity[foot],
                self._contact_stiffness, error,
            ) - drift  # fmt: skip
            rows.append((jacobian[soft], targets[0, soft], c.cop.weight))
            eq_rows.append(jacobian[hard])
            eq_targets.append(targets[1, hard])
            normals.append((jacobian[_NORMAL], targets[1, _NORMAL]))
            moved = _moved(feet[foot].pose, reference_velocity[foot][0], self._dt)
            feet[foot] = _Support(moved)
        if double:  # FFDC moves the feet apart only: their mean height is held
            eq_rows.append((normals[0][0] + normals[1][0])[None])
            eq_targets.append(np.array([normals[0][1] + normals[1][1]]))
        velocities = {f: reference_velocity[f][0, _REPORTED] for f in support}
        equalities = (np.concatenate(eq_rows), np.concatenate(eq_targets))
        return equalities, moment_errors, velocities, v_df

    def _sole_state(self, foot: Foot, contact: pin.SE3):
        """Jacobian, drift, velocity of the sole and its pose error from ``contact``, all in
        the sole frame (pinocchio order: linear, angular)."""
        m = self.model
        frame = m.sole_frames[foot]
        sole = m.placement(frame)
        rotation = sole.rotation
        stacked = np.empty((6, m.nv + 2))  # J, drift, velocity side by side
        stacked[:, :-2] = m.jacobian(frame)
        stacked[:, -2], stacked[:, -1] = m.drift(frame), m.velocity(frame)
        in_sole = np.matmul(rotation.T, stacked.reshape(2, 3, -1)).reshape(6, -1)
        relative = contact.actInv(sole)
        error = np.concatenate((relative.translation, pin.log3(relative.rotation)))
        return in_sole[:, :-2], in_sole[:, -2], in_sole[:, -1], error

    # ---------------------------------------------------------------------------- QP
    def _weights(self, rows: list) -> np.ndarray:
        """The rows' weights times the cost scale, by the tasks' sizes and weights (a few
        combinations: the support and swing states), read only."""
        key = tuple((len(r[1]), r[2]) for r in rows)
        weights = self._weights_memo.get(key)
        if weights is None:
            weights = np.concatenate([np.full(len(r[1]), r[2]) for r in rows]) * self._cost_scale
            weights.flags.writeable = False
            self._weights_memo[key] = weights
        return weights

    def _problem(self, rows: list, posture_acc, equalities: tuple, joints, speeds) -> QpProblem:
        """H = Σ w JᵀJ + posture + ε I, g = −Σ w Jᵀ b; joint bounds on a (see module doc)
        from the control robot's ``joints`` [rad] and ``speeds`` [rad/s]."""
        c = self.config
        jacobians = np.concatenate([r[0] for r in rows])
        targets = np.concatenate([r[1] for r in rows])
        weighted = jacobians.T * self._weights(rows)
        H = weighted @ jacobians + self._hessian_constant
        posture = self._posture_gradient_weight * posture_acc
        g = -(weighted @ targets) - self._selection.T @ posture
        rho, dt = c.joint_limit_approach, self._dt
        # q⁺ − q = δ v + ½ δ² a within ρ of the distance to each limit (a joint already
        # beyond one may stay, not go further); |v + δ a| <= speed limit. Row 0: the upper
        # bounds, row 1: the lower ones.
        steps = rho * (self._limits_rad - joints)
        np.maximum(steps[0], 0.0, out=steps[0])
        np.minimum(steps[1], 0.0, out=steps[1])
        by_speed = (self._speeds_radps - speeds) / dt
        by_position = (steps - dt * speeds) / (0.5 * dt * dt)
        upper = np.minimum(by_speed[0], by_position[0])
        lower = np.maximum(by_speed[1], by_position[1])
        lower = np.minimum(lower, upper)
        return QpProblem(H, g, equalities[0], equalities[1], self._selection, lower, upper)


def _moved(pose: pin.SE3, velocity_in_sole: np.ndarray, dt_s: float) -> pin.SE3:
    """``pose`` moved for ``dt_s`` at the sole-frame velocity (linear, angular)."""
    if not _any(velocity_in_sole):
        return pose
    return pose * pin.exp6(pin.Motion(velocity_in_sole[:3], velocity_in_sole[3:]) * dt_s)


def _target_m(step: SwingStep) -> np.ndarray:
    return np.array([step.target.x_m, step.target.y_m, step.target_height_m])


def _leg_joints(model: RobotModel) -> set[str]:
    """Names of the joints between the floating base and either sole."""
    pinocchio_model = model.model
    names = set()
    for frame in model.sole_frames.values():
        joint = pinocchio_model.frames[frame].parentJoint
        while joint > 1:
            names.add(pinocchio_model.names[joint])
            joint = pinocchio_model.parents[joint]
    return names


def _same_step(a: SwingStep, b: SwingStep) -> bool:
    """The same step of the plan (its lift-off time, already past, does not move)."""
    return a.foot is b.foot and abs(a.lift_off_s - b.lift_off_s) <= _SAME_TIME_S


def _may_lift(step: SwingStep, feet: dict, landed: dict, t_s: float) -> bool:
    """``step``'s foot lifts now: inside its swing, both feet down, not yet landed."""
    already = landed.get(step.foot)
    return (
        step.lift_off_s <= t_s < step.touchdown_s
        and all(isinstance(s, _Support) for s in feet.values())
        and (already is None or abs(already - step.lift_off_s) > _SAME_TIME_S)
    )
