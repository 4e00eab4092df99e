"""The humanoid walking controller: sensors in, joint position commands out (Sec. III-VII).

One :meth:`WalkingController.step` per whole-body period δ:

1. the state estimator (:mod:`~closedloop_walking.core.estimation`) turns the IMU, joint
   and foot wrench readings into the measured CoM, CoM velocity and ZMP;
2. the pendulum layer (:mod:`~closedloop_walking.core.walking`) runs, every Δt, the
   velocity-command planner, the standing recovery, the feasibility solver and the IS-MPC of
   the scheme on that measured state, and the force distribution in double support;
3. the CoM reference of the whole-body QP is the IS-MPC's own model (20) — the CoM, its
   velocity and the delayed first-order ZMP — restarted after each solved update where the
   scheme says (the state the IS-MPC was given,
   :meth:`~closedloop_walking.core.control_scheme.Scheme.restart_state`) and integrated
   every δ with the ZMP command sent δ_d earlier; its
   acceleration is ω² (c − z) (1). The CoM height is held above the support soles;
4. the reference wrenches of the support soles: the force distribution's per-foot vertical
   force and CoP in double support (Sec. V-A); in single support the whole weight at the ZMP
   command (clamped into the sole's ZMP rectangle);
5. the swing step is the plan's next touchdown, on the ground plane estimated from the soles
   on the ground (height and tilt, :meth:`WalkingController._swing_step`); the whole-body
   QP (:mod:`~closedloop_walking.core.wbc`) turns all of it into joint position commands.

A bad sensor sample or a failed QP holds the last command and says why (``error``).
The three schemes of Sec. VI-B drive the same robot: only the pendulum layer's scheme
object (:mod:`~closedloop_walking.core.control_scheme`) differs.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.estimation import Estimate, EstimatorParams, Sensors, StateEstimator
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import Foot, FootstepPlan, SoleContact, SolePose, Stance
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.force_distribution import ForceDistributionSolution
from closedloop_walking.core.ismpc import MpcState
from closedloop_walking.core.lipm import delayed_zmp_lipm_transition
from closedloop_walking.core.qp import InfeasibleQpError
from closedloop_walking.core.robot_model import RobotModel, frame_yaw_rad, model_spec
from closedloop_walking.core.schemes import PendulumMeasurement
from closedloop_walking.core.swing import tilt_of
from closedloop_walking.core.walking import LayerOutput, Mode, WalkingLayer
from closedloop_walking.core.wbc import WbcConfig, WholeBodyController, elapsed_periods
from closedloop_walking.core.wbc_io import SwingStep, WbcInput, WbcOutput


@dataclass(frozen=True)
class ControllerOptions:
    """What the pendulum layer runs: step adaptation (Sec. IV), standing recovery (Sec.
    IV-E), force distribution (Sec. V-A); the estimator's filter constants."""

    adapt: bool = True
    recovery: bool = True
    force_distribution: bool = True
    recovery_margin_m: float = 0.0
    estimator: EstimatorParams = EstimatorParams()


@dataclass(frozen=True)
class ControllerOutput:
    """One tick: the joint position commands [rad] (model joint order, ``joint_names``) and
    what they came from. ``timings_ms``: this tick's components (``estimator``,
    ``pendulum`` — feasibility, MPC and force distribution when they ran —, ``wbc``)."""

    t_s: float
    joint_names: tuple[str, ...]
    joint_positions_rad: np.ndarray
    mode: Mode
    estimate: Estimate | None
    layer: LayerOutput | None
    wbc: WbcOutput | None
    com_reference_m: np.ndarray
    zmp_command_xy_m: np.ndarray
    reference_wrenches: dict[Foot, SoleWrench]
    error: str | None
    timings_ms: dict[str, float]


@dataclass(frozen=True)
class FootReferences:
    """The force distribution's per-foot references over one Δt (Sec. V-A): sample i is
    held from ``times_s[i]`` [s]; vertical force [N] and CoP in the sole frame [m] per foot."""

    times_s: np.ndarray
    force_n: dict[Foot, np.ndarray]
    cop_in_sole_xy_m: dict[Foot, np.ndarray]

    @classmethod
    def of(cls, solution: ForceDistributionSolution) -> FootReferences:
        return cls(
            solution.reference_times_s,
            {f: solution.foot(f).force_reference_n for f in Foot},
            {f: solution.foot(f).cop_reference_in_sole_xy_m for f in Foot},
        )

    def at(self, t_s: float) -> dict[Foot, SoleWrench]:
        """The references held at ``t_s`` (the first before the first sample, the last after
        the last)."""
        k = max(int(np.searchsorted(self.times_s, t_s, "right")) - 1, 0)
        k = min(k, len(self.force_n[Foot.LEFT]) - 1)
        return {
            f: SoleWrench.from_cop(float(self.force_n[f][k]), self.cop_in_sole_xy_m[f][k])
            for f in Foot
        }


@dataclass(frozen=True)
class PendulumCommand:
    """What the whole-body layer takes from the pendulum layer at a tick: the plan being
    executed, the ZMP command x_z^* in force, the state the IS-MPC was given if an update
    solved at this tick (None otherwise; the CoM reference then restarts where the scheme
    says, :meth:`~closedloop_walking.core.control_scheme.Scheme.restart_state`), the force
    distribution's references (None: single support, or none run), the mode and the
    update's error."""

    t_s: float
    plan: FootstepPlan
    zmp_command_xy_m: np.ndarray
    mpc_state: MpcState | None
    feet: FootReferences | None
    mode: Mode
    error: str | None = None

    @property
    def solved(self) -> bool:
        return self.mpc_state is not None


class WalkingController:
    """The controller of the module docstring for one robot (a RobotConfig)."""

    def __init__(
        self,
        robot,
        scheme: str = "closed-loop",
        options: ControllerOptions | None = None,
        robot_file=None,
    ):
        self.robot = robot
        self.scheme = scheme
        self.options = options or ControllerOptions()
        spec = model_spec(robot, robot_file)
        imu_body = robot.model.imu_body or robot.model.base_body
        self.estimator = StateEstimator(
            RobotModel(spec), imu_body, robot.omega_per_s, robot.body.mass_kg,
            self.options.estimator,
        )  # fmt: skip
        control = robot.force_control
        self.wbc = WholeBodyController(
            RobotModel(spec), control.wbc_period_s, control.admittance_gain, control.ffdc_gain,
            WbcConfig(
                touchdown_compliance=control.touchdown_compliance,
                early_touchdown_unload_s=control.early_touchdown_unload_s,
                late_touchdown_descent_mps=control.late_touchdown_descent_mps,
                swing_apex_height_m=control.swing_apex_height_m,
                swing_max_rise_speed_mps=control.swing_max_rise_speed_mps or math.inf,
            ),
        )  # fmt: skip
        self.joint_names = self.wbc.model.joint_names
        self.period_s = control.wbc_period_s
        self._ground_blend = 1.0 - math.exp(-self.period_s / robot.ground.time_constant_s)
        self.layer: WalkingLayer | None = None
        self.last: ControllerOutput | None = None

    # ------------------------------------------------------------------ start
    def reset(self, sensors: Sensors, sole_poses: dict[Foot, pin.SE3] | None = None) -> Estimate:
        """Start standing on both soles at ``sole_poses`` (world; default: where the joints
        and the IMU of ``sensors`` put them, in the start frame they define,
        :meth:`StateEstimator.standing_soles`): the estimator is anchored there, the control
        robot starts at the estimated configuration, the plan is standing on the soles'
        planar poses."""
        if sole_poses is None:
            sole_poses = self.estimator.standing_soles(sensors)
        self.estimator.reset(sole_poses)
        estimate = self.estimator.update(sensors)
        self.wbc.reset(estimate.q)
        planar = {foot: _planar(pose) for foot, pose in sole_poses.items()}
        self._begin(estimate, sole_poses, planar)
        return estimate

    def resume(self, sensors: Sensors, plan: FootstepPlan) -> Estimate:
        """Start mid-walk at ``sensors.t_s`` on ``plan``, the footstep plan in force (the one
        being executed, with the poses where past steps landed): a whole-body controller
        restarted while the robot walks, which must not start "standing". The estimator is
        anchored on the plan's soles in contact at that time, at their planned poses on the
        start frame's ground (:meth:`StateEstimator.planned_soles`); the control robot starts
        at the estimated configuration and velocity, each support foot with its touchdown,
        and a foot the plan has in the air swings on its step's trajectory from the plan's
        contact it lifted from (:meth:`WholeBodyController.resume`), as the controller that
        stopped was tracking it. The pendulum layer restarts standing where the plan last
        had each foot on the ground (an in-process :meth:`step` replans from there; the
        node graph's stages keep the plan)."""
        t = float(sensors.t_s)
        contacts = {c.foot: c for c in plan.contacts_at(t)}
        planned = {foot: c.pose for foot, c in contacts.items()}
        sole_poses = self.estimator.planned_soles(sensors, planned)
        self.estimator.reset(sole_poses)
        estimate = self.estimator.update(sensors)
        step = _swing_step(plan, t, 0.0)
        swing = step if step is not None and step.foot not in contacts else None
        stood = dict(planned)
        if swing is not None:  # where the swinging sole stood before it lifted
            before = {c.foot: c.pose for c in plan.contacts_at(swing.lift_off_s - 1e-6)}
            stood[swing.foot] = before.get(swing.foot, swing.target)
        self._begin(estimate, sole_poses, stood)
        lift_off = None
        if swing is not None:
            swing = self._swing_step(plan, t)
            pose = stood[swing.foot]
            rotation = pin.rpy.rpyToMatrix(0.0, 0.0, pose.yaw_rad)
            lift_off = pin.SE3(rotation, np.array([pose.x_m, pose.y_m, self._ground_m]))
        landed = {foot: _landing(plan, c.point) for foot, c in contacts.items()}
        self.wbc.resume(estimate.q, estimate.v, landed, swing, lift_off)
        return estimate

    def _begin(self, estimate: Estimate, sole_poses: dict[Foot, pin.SE3], planar) -> None:
        """The pendulum layer standing on ``planar`` (both feet's planar poses), the ground
        under the anchored ``sole_poses`` and the reference model at ``estimate``."""
        plan = FootstepPlan.standing(Stance(left=planar[Foot.LEFT], right=planar[Foot.RIGHT]))
        o = self.options
        self.layer = WalkingLayer(
            self.robot, plan, self.scheme, adapt=o.adapt, recovery=o.recovery,
            recovery_margin_m=o.recovery_margin_m, force_distribution=o.force_distribution,
            planner=True,
        )  # fmt: skip
        # on a robot, an infeasible update is solved with the stability condition relaxed
        # rather than holding the last reference (IsMpc._relaxed)
        self.layer.controller.mpc.relax_when_infeasible = True
        ground = float(np.mean([pose.translation[2] for pose in sole_poses.values()]))
        self.com_height_m = float(estimate.com_m[2]) - ground
        self._ground_m = ground
        self._ground_xy_m = np.mean([pose.translation[:2] for pose in sole_poses.values()], 0)
        self._ground_normal = np.array([0.0, 0.0, 1.0])  # level until the soles say otherwise
        model = self.layer.controller.mpc.model
        self._lambda, self._delay_s = model.lambda_per_s, model.delay_s
        self._transition = delayed_zmp_lipm_transition(
            self.robot.omega_per_s, self._lambda, self.period_s
        )
        delay_ticks = round(self._delay_s / self.period_s)
        zmp = estimate.zmp_xy_m if estimate.zmp_xy_m is not None else estimate.com_m[:2]
        self._sent = deque([zmp.copy()] * (delay_ticks + 1), maxlen=delay_ticks + 1)
        self._reference = np.stack([estimate.com_m[:2], estimate.com_velocity_mps[:2], zmp])
        self.last = None
        self._reference_t_s = math.nan  # the tick the CoM reference was last advanced at

    # ------------------------------------------------------------------ one tick
    def step(self, sensors: Sensors, command: VelocityCommand | None = None) -> ControllerOutput:
        """One whole-body period: the joint commands for ``sensors.t_s + δ`` (in process:
        :meth:`estimate`, the pendulum layer, :meth:`act`)."""
        timings: dict[str, float] = {}
        estimate = self.estimate(sensors, timings)
        if isinstance(estimate, ControllerOutput):
            return estimate
        measurement = self.measurement(estimate)
        start = time.perf_counter()
        layer = self.layer.step(measurement, command)
        timings["pendulum"] = 1e3 * (time.perf_counter() - start)
        given = self.layer.controller.given if layer.solution is not None else None
        pendulum = PendulumCommand(
            layer.t_s, layer.plan, layer.zmp_command_xy_m, given,
            None if layer.feet is None else FootReferences.of(layer.feet), layer.mode,
            layer.error,
        )  # fmt: skip
        return self.act(sensors, estimate, pendulum, timings, layer)

    def estimate(self, sensors: Sensors, timings: dict[str, float]) -> Estimate | ControllerOutput:
        """The state estimator on ``sensors``; a refused sample gives the held command."""
        if self.layer is None:
            raise RuntimeError("call reset() with the first sensor sample before step()")
        start = time.perf_counter()
        try:
            estimate = self.estimator.update(sensors)
        except InvalidInputError as exc:
            return self._hold(sensors.t_s, f"sensors refused: {exc}", timings)
        timings["estimator"] = 1e3 * (time.perf_counter() - start)
        return estimate

    def measurement(self, estimate: Estimate) -> PendulumMeasurement:
        """The pendulum layer's input: measured CoM, CoM velocity and ZMP (the CoM where no
        ZMP is measured, i.e. no contact force), and the soles the whole-body controller holds
        on the ground, since their touchdown, at their estimated poses (left first)."""
        zmp = estimate.zmp_xy_m if estimate.zmp_xy_m is not None else estimate.com_m[:2]
        since = self.wbc.touchdown_times_s
        contacts = tuple(
            SoleContact(foot, since[foot], _planar(estimate.sole_poses[foot]))
            for foot in Foot
            if foot in since
        )
        return PendulumMeasurement(
            estimate.t_s, estimate.com_m[:2], estimate.com_velocity_mps[:2], zmp, contacts
        )

    def predicted_measurement(
        self, measured: PendulumMeasurement, ticks: int, command_xy_m: np.ndarray
    ) -> PendulumMeasurement:
        """The pendulum state ``ticks`` whole-body periods δ after ``measured``, by the ZMP
        model of the CoM reference (19)-(20): the ZMP follows the commands sent δ_d earlier —
        those already sent, then ``command_xy_m`` [m] held — and the CoM the LIPM (1); the
        soles on the ground as measured. What an update computed from ``measured`` finds
        when it is applied ``ticks`` δ later (latency compensation over DDS)."""
        a, b = self._transition
        state = np.stack([measured.com_xy_m, measured.com_velocity_xy_mps, measured.zmp_xy_m])
        coming = list(self._sent)[1:]  # sent δ_d before each of the next ticks
        for j in range(ticks):
            state = a @ state + np.outer(b, coming[j] if j < len(coming) else command_xy_m)
        return PendulumMeasurement(
            measured.t_s + ticks * self.period_s, state[0], state[1], state[2],
            measured.contacts,
        )  # fmt: skip

    def act(
        self,
        sensors: Sensors,
        estimate: Estimate,
        pendulum: PendulumCommand,
        timings: dict[str, float] | None = None,
        layer: LayerOutput | None = None,
    ) -> ControllerOutput:
        """The whole-body layer for this tick, given the pendulum layer's output (in process
        or from the node graph; ``layer``: the in-process details, for the record)."""
        timings = {} if timings is None else timings
        if pendulum.solved:  # restart the model where the scheme says
            scheme = self.layer.controller.scheme
            self._reference = scheme.restart_state(pendulum.mpc_state, self._reference)
        ticks = elapsed_periods(estimate.t_s, self._reference_t_s, self.period_s)
        self._reference_t_s = estimate.t_s
        com = self._com_reference(pendulum.zmp_command_xy_m, ticks)
        references = self._reference_wrenches(pendulum, estimate)
        self._update_ground_normal(estimate)
        swing = self._swing_step(pendulum.plan, estimate.t_s)

        start = time.perf_counter()
        try:
            output = self.wbc.step(
                WbcInput(
                    estimate.t_s,
                    com[0],
                    com[1],
                    com[2],
                    {f: sensors.wrenches[f] for f in Foot},
                    references,
                    swing,
                )  # fmt: skip
            )
        except (InvalidInputError, InfeasibleQpError) as exc:
            return self._hold(estimate.t_s, f"whole-body QP: {exc}", timings, estimate, layer)
        timings["wbc"] = 1e3 * (time.perf_counter() - start)
        self._update_ground(output)
        self.last = ControllerOutput(
            estimate.t_s, self.joint_names, output.joint_positions_rad.copy(), pendulum.mode,
            estimate, layer, output, com[0], pendulum.zmp_command_xy_m.copy(), references,
            pendulum.error, timings,
        )  # fmt: skip
        return self.last

    def _hold(self, t_s, error, timings, estimate=None, layer=None) -> ControllerOutput:
        """The last valid command again, with the reason."""
        last = self.wbc.last_output
        mode = self.layer.mode
        return ControllerOutput(
            float(t_s), self.joint_names, last.joint_positions_rad.copy(), mode, estimate,
            layer, None, self._reference_com(), self._sent[-1].copy(), {}, error, timings,
        )  # fmt: skip

    # ------------------------------------------------------------------ CoM reference
    def _com_reference(self, zmp_command: np.ndarray, ticks: int = 1) -> np.ndarray:
        """(3, 3): CoM position, velocity, acceleration references (world) for this tick, then
        the model advanced by δ under the command sent δ_d ago (19)-(20). ``ticks`` > 1: that
        many periods passed since the last tick (a free-running controller that missed some),
        in which the command in force was held: the model first catches up over them."""
        a, b = self._transition
        for _ in range(ticks - 1):
            self._sent.append(self._sent[-1].copy())
            self._reference = a @ self._reference + np.outer(b, self._sent[0])
        omega_sq = self.robot.omega_per_s**2
        c, cd, z = self._reference
        height = self._ground_under_com_m(c) + self.com_height_m
        reference = np.array([[*c, height], [*cd, 0.0], [*(omega_sq * (c - z)), 0.0]])
        self._sent.append(np.asarray(zmp_command, dtype=float).copy())
        self._reference = a @ self._reference + np.outer(b, self._sent[0])
        return reference

    def _reference_com(self) -> np.ndarray:
        c = self._reference[0]
        return np.array([*c, self._ground_under_com_m(c) + self.com_height_m])

    # ------------------------------------------------------------------ ground
    def _update_ground(self, output: WbcOutput) -> None:
        """Ground height under the support soles of the control robot (the CoM height is held
        above it; a low-pass of ``ground.time_constant_s`` (0.5 s) spreads a touchdown on a
        bump), and the horizontal point [m] that height belongs to (the same low-pass of the
        soles' x, y), from which the swing targets climb the ground plane."""
        model = self.wbc.model
        soles = [model.sole_placement(foot).translation for foot in output.support]
        if soles:
            blend = self._ground_blend
            self._ground_m += blend * (float(np.mean([p[2] for p in soles])) - self._ground_m)
            xy = np.mean([p[:2] for p in soles], axis=0)
            self._ground_xy_m = self._ground_xy_m + blend * (xy - self._ground_xy_m)

    def _ground_plane_rise_m(self, xy_m) -> float:
        """How much higher the estimated ground plane is at ``xy_m`` (world, [m]) than at the
        ground point: −(n_x (x − x_g) + n_y (y − y_g)) / n_z [m]."""
        n, ground_xy = self._ground_normal, self._ground_xy_m
        return -float(n[0] * (xy_m[0] - ground_xy[0]) + n[1] * (xy_m[1] - ground_xy[1])) / n[2]

    def _ground_under_com_m(self, com_xy_m) -> float:
        """The ground height the CoM is held above [m]: the lower of the ground height (the
        support soles', lagging) and the ground plane under the CoM. Whichever leg stands
        lower limits the reach: uphill the rear one (the plane under the CoM stretched it to
        the knee limit, JVRC-1 fell on 5°), downhill the leg stepping down (the lagging
        height straightened both knees and the pelvis rolled by 14° on −5°). On level
        ground both are the ground height."""
        return self._ground_m + min(self._ground_plane_rise_m(com_xy_m), 0.0)

    def _update_ground_normal(self, estimate: Estimate) -> None:
        """The ground plane's normal (world, unit): the normal-force-weighted mean of the
        *estimated* soles on the ground (IMU and joint encoders, no simulator truth),
        low-passed like the height. A loaded sole lies flat on the ground, as the admittance
        (11)-(13) turns it until its CoP is the reference; its instantaneous tilt wobbles by
        about 1° with the CoP (JVRC-1 walking sideways on flat ground), which the low-pass
        averages out."""
        loaded = [foot for foot in Foot if estimate.contacts[foot]]
        weights = [max(estimate.normal_forces_n[foot], 0.0) for foot in loaded]
        if not loaded or sum(weights) <= 0.0:
            return
        pairs = zip(weights, loaded, strict=True)
        normal = sum(w * estimate.sole_poses[foot].rotation[:, 2] for w, foot in pairs)
        normal = normal / sum(weights)
        self._ground_normal = self._ground_normal + self._ground_blend * (
            normal - self._ground_normal
        )
        self._ground_normal /= np.linalg.norm(self._ground_normal)

    def _swing_step(self, plan: FootstepPlan, t_s: float) -> SwingStep | None:
        """The plan's next touchdown (:func:`_swing_step`) landing on the estimated ground
        plane: its height climbs from the ground height at the ground point along the plane,
        z = z_g − (n_x (x − x_g) + n_y (y − y_g)) / n_z, and the sole is tilted to the plane
        (n the ground normal), so that on a slope it lands flat and on time rather than on its
        toe (uphill: early, short of its step; Sec. VII-E: early contacts are detected by
        force, but the sole stops where it touched). On level ground: the ground height, a
        level sole."""
        step = _swing_step(plan, t_s, self._ground_m)
        if step is None:
            return None
        height_m = self._ground_m + self._ground_plane_rise_m((step.target.x_m, step.target.y_m))
        tilt = tuple(tilt_of(self._ground_normal))
        return replace(step, target_height_m=float(height_m), target_tilt_rad=tilt)

    # ------------------------------------------------------------------ wrenches
    def _reference_wrenches(
        self, pendulum: PendulumCommand, estimate: Estimate
    ) -> dict[Foot, SoleWrench]:
        """Per support foot: the force distribution's vertical force and CoP in double
        support; the whole weight at the ZMP command in single support."""
        contacts = pendulum.plan.contacts_at(pendulum.t_s)
        weight = estimate.mass_kg * GRAVITY_MPS2
        if len(contacts) == 2 and pendulum.feet is not None:
            return pendulum.feet.at(pendulum.t_s)
        if len(contacts) == 2:  # no force distribution: split by the ZMP's position
            return _split(pendulum.zmp_command_xy_m, estimate, weight, self.robot.feet)
        support = contacts[0].foot
        cop = _in_sole(pendulum.zmp_command_xy_m, estimate.sole_poses[support], self.robot.feet)
        return {support: SoleWrench.from_cop(weight, cop)}


def _planar(pose: pin.SE3) -> SolePose:
    return SolePose(float(pose.translation[0]), float(pose.translation[1]), frame_yaw_rad(pose))


def _in_sole(point_xy: np.ndarray, sole: pin.SE3, feet) -> np.ndarray:
    """A world point in a sole's frame (x, y), clamped into its ZMP rectangle [m]."""
    yaw = frame_yaw_rad(sole)
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(point_xy) - sole.translation[:2]
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    half = 0.5 * np.array([feet.zmp_rect_x_m, feet.zmp_rect_y_m])
    return np.clip(local, -half, half)


def _split(zmp_xy, estimate: Estimate, weight: float, feet) -> dict[Foot, SoleWrench]:
    """Double support without force distribution: each sole's share of the weight by where
    the ZMP lies between them (its projection on the segment), CoPs under the ZMP."""
    left = estimate.sole_poses[Foot.LEFT].translation[:2]
    right = estimate.sole_poses[Foot.RIGHT].translation[:2]
    span = right - left
    share_right = float(np.clip(np.dot(np.asarray(zmp_xy) - left, span) / (span @ span), 0, 1))
    shares = {Foot.LEFT: 1.0 - share_right, Foot.RIGHT: share_right}
    return {
        foot: SoleWrench.from_cop(
            shares[foot] * weight, _in_sole(zmp_xy, estimate.sole_poses[foot], feet)
        )  # fmt: skip
        for foot in Foot
    }


def _landing(plan: FootstepPlan, point: int) -> tuple[float, float]:
    """Touchdown and lift-off times [s] of the step at plan point ``point`` (−inf for a
    stance sole or a plan's first contact: on the ground before the plan)."""
    i = point - 2
    if i < 1:
        return -math.inf, -math.inf
    before = plan.steps[i - 1]
    return before.t_s_s, before.t_ds_s


def _swing_step(plan: FootstepPlan, t_s: float, ground_m: float) -> SwingStep | None:
    """The plan's next touchdown: contact j lands at t_s^{j−1}, its foot lifting at t_ds^{j−1}
    (the end of the double support onto contact j−1); None when no step is left."""
    j = plan.next_step_index(t_s)
    if j is None:
        return None
    step, before = plan.steps[j], plan.steps[j - 1]
    return SwingStep(step.foot, step.pose, before.t_ds_s, before.t_s_s, ground_m)
