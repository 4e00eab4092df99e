"""The pendulum layer of the walking controller: what runs every Δt (Sec. III-V).

Every whole-body tick δ it takes the measured pendulum state (CoM, CoM velocity, ZMP) and,
at each multiple of Δt: the velocity-command footstep planner (Sec. III-B), the standing
step recovery (Sec. IV-E), the feasibility solver and IS-MPC of the scheme
(:class:`~closedloop_walking.core.schemes.PendulumController`, Sec. III-IV) and the
double-support force distribution (Sec. V-A). Between updates it holds their outputs. The
pendulum plant and the humanoid run the very same layer; only what measures the state and
what realizes the ZMP differ.

An explicit mode says what the robot is doing: ``standing`` (no step left to make, or the
plan not started yet),
``walking`` (steps planned and a non-zero command, or a fixed plan), ``stopping`` (the
command is zero and the planner closes the gait with the feet side by side) and
``recovery`` (steps the standing recovery planned after a push, until they are done).
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.feasibility import FeasibilitySolver, steps_for_lagged_zmp
from closedloop_walking.core.footstep_planner import FootstepPlanner, VelocityCommand
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.force_distribution import (
    ContactModelState,
    ContactPhase,
    ForceDistribution,
    ForceDistributionInput,
    ForceDistributionSolution,
    planned_zmp_samples,
)
from closedloop_walking.core.ismpc import ExternalForce, MpcSolution
from closedloop_walking.core.schemes import PendulumController, PendulumMeasurement
from closedloop_walking.core.step_recovery import Recovery, StandingRecovery


class Mode(enum.Enum):
    STANDING = "standing"
    WALKING = "walking"
    STOPPING = "stopping"
    RECOVERY = "recovery"


@dataclass(frozen=True)
class LayerOutput:
    """What the layer decided at one δ tick.

    ``plan``: the plan being executed (the reference with the MPC's and the feasibility
    solver's changes); ``reference``: the planner's (or the recovery's) P̂_f, T̂_s.
    ``solution`` / ``error``: the IS-MPC update of this tick, if one ran (an error means the
    last command is held). ``feet``: the force distribution of the last update while it is in
    double support (None in single support, where the ZMP reference goes to the support
    foot). ``recovery``: the standing recovery triggered at this tick, if any.
    ``timings_ms``: the components that ran this tick (``feasibility``, ``mpc``,
    ``force_distribution``) [ms].
    """

    t_s: float
    mode: Mode
    plan: FootstepPlan
    reference: FootstepPlan
    zmp_command_xy_m: np.ndarray
    updated: bool
    solution: MpcSolution | None
    error: str | None
    feet: ForceDistributionSolution | None
    recovery: Recovery | None
    timings_ms: dict[str, float]


class WalkingLayer:
    """Planner → recovery → feasibility → IS-MPC → force distribution, every Δt.

    ``plan``: the reference to follow when there is no planner (default: stand where the
    plan's stance is); with ``planner`` the velocity command of :meth:`step` drives a
    :class:`FootstepPlanner` from a standing start on ``plan``'s stance. ``adapt``: the
    feasibility solver re-plans step positions and timings (Sec. IV); ``recovery``: steps
    when standing becomes infeasible (Sec. IV-E), triggered ``recovery_margin_m`` inside the
    standing region; ``force_distribution``: per-foot references in double support (Sec. V-A).
    ``controller``: an instrumented PendulumController to use instead of a new one.
    """

    def __init__(
        self,
        robot,
        plan: FootstepPlan,
        scheme: str = "closed-loop",
        *,
        adapt: bool = False,
        recovery: bool = False,
        recovery_margin_m: float = 0.0,
        force_distribution: bool = False,
        planner: bool = False,
        controller: PendulumController | None = None,
    ):
        self.robot = robot
        self.controller = controller or PendulumController(scheme, robot, adapt=adapt)
        self.planner = (
            FootstepPlanner(robot.steps, robot.mpc.preview_horizon_s) if planner else None
        )
        self.reference = FootstepPlan.standing(plan.stance) if planner else plan
        self.plan = self.reference
        model = self.controller.mpc.model
        self.recovery = None
        if recovery:
            steps = steps_for_lagged_zmp(robot.steps, model)
            solver = FeasibilitySolver(robot.omega_per_s, robot.feet, steps)
            self.recovery = StandingRecovery(solver, steps, margin_m=recovery_margin_m)
        self.distribution = ForceDistribution(robot) if force_distribution else None
        self.contact_state = ContactModelState.standing(robot.body.mass_kg)
        self.feet: ForceDistributionSolution | None = None
        self.mode = Mode.STANDING if self.reference.is_standing_plan else Mode.WALKING
        self._recovering_until = -np.inf

    @property
    def period_s(self) -> float:
        return self.controller.period

    def step(
        self,
        measurement: PendulumMeasurement,
        command: VelocityCommand | None = None,
        external_force: ExternalForce | None = None,
    ) -> LayerOutput:
        """One δ tick at ``measurement.t_s``; the Δt components run when it is time.

        ``command``: the velocity command (only with a planner; None holds zero).
        ``external_force``: a disturbance known to the closed-loop IS-MPC (40).
        """
        robot, controller = self.robot, self.controller
        t = measurement.t_s
        updates = t >= controller.next_update_s - 1e-9
        triggered = None
        if updates and self.recovery is not None and t >= self.reference.end_s:
            plan = self.plan
            stance = plan.final_stance() if plan.steps else plan.stance
            dcm = measurement.com_xy_m + measurement.com_velocity_xy_mps / robot.omega_per_s
            triggered = self.recovery.update(
                t, stance, dcm, measurement.zmp_xy_m, robot.omega_per_s, controller.lag_s
            )
            if triggered is not None:
                self.reference = triggered.plan
                self._recovering_until = triggered.plan.end_s
        moving = command is not None and not command.is_zero
        recovering = t < self._recovering_until  # the recovery's steps, not the planner's
        if updates and self.planner is not None and not recovering:
            velocity = command if command is not None else VelocityCommand()
            self.reference = self.planner.update(t, self.plan, velocity).plan
        previous_command = (
            measurement.zmp_xy_m if controller.command is None else controller.command
        )
        out = controller.step(measurement, self.reference, external_force)
        timings = dict(controller.timings_ms)
        self.plan = out.plan
        if self.distribution is not None and out.solution is not None:
            start = time.perf_counter()
            self.feet = self._distribute(out.solution, measurement, previous_command)
            timings["force_distribution"] = 1e3 * (time.perf_counter() - start)
        self.mode = self._mode(t, moving)
        return LayerOutput(
            t_s=t,
            mode=self.mode,
            plan=self.plan,
            reference=self.reference,
            zmp_command_xy_m=out.zmp_command_xy_m,
            updated=updates,
            solution=out.solution,
            error=out.error,
            feet=self.feet,
            recovery=triggered,
            timings_ms=timings,
        )

    def _mode(self, t_s: float, moving: bool) -> Mode:
        plan = self.plan
        if not plan.steps or t_s >= plan.end_s or (plan.starts_from_stance and t_s < plan.start_s):
            return Mode.STANDING
        if t_s < self._recovering_until:
            return Mode.RECOVERY
        if self.planner is not None and not moving:
            return Mode.STOPPING
        return Mode.WALKING

    def _distribute(self, solution: MpcSolution, m: PendulumMeasurement, command: np.ndarray):
        """Sec. V-A on this update's MPC solution: per-foot references over the next Δt (None
        in single support), and the contact model state carried to the next update."""
        robot, model = self.robot, self.controller.mpc.model
        zmp = planned_zmp_samples(
            m.zmp_xy_m, command, solution.inputs_xy_m, model, robot.mpc.dt_s,
            self.distribution.zmp_samples,
        )  # fmt: skip
        phase = ContactPhase.from_plan(solution.plan, m.t_s)
        request = ForceDistributionInput(
            m.t_s, phase, zmp, solution.zmp_reference_xy_m, self.contact_state,
            robot.body.mass_kg,
        )  # fmt: skip
        result = self.distribution.solve(request)
        self.contact_state = result.next_state
        return result if result.double_support else None
