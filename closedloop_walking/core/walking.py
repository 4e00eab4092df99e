"""The pendulum layer of the walking controller: what runs every Δt (Sec. III-V).

Every whole-body tick δ it takes the measured pendulum state (CoM, CoM velocity, ZMP) and,
at each multiple of Δt: the velocity-command footstep planner (Sec. III-B), the standing
step recovery (Sec. IV-E), the feasibility solver and IS-MPC of the scheme
(:class:`~closedloop_walking.core.schemes.PendulumController`, Sec. III-IV) and the
double-support force distribution (Sec. V-A). Between updates it holds their outputs. The
pendulum plant and the humanoid run the very same layer; only what measures the state and
what realizes the ZMP differ.

An explicit mode says what the robot is doing (:mod:`~closedloop_walking.core.gait_mode`:
standing, walking, stopping, recovery).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.feasibility import FeasibilitySolver, steps_for_lagged_zmp
from closedloop_walking.core.footstep_planner import (
    DEFAULT_START_DELAY_S,
    FootstepPlanner,
    VelocityCommand,
)
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.force_distribution import (
    ContactPhase,
    ForceDistribution,
    ForceDistributionInput,
    ForceDistributionSolution,
    planned_zmp_samples,
)
from closedloop_walking.core.force_distribution_models import ContactModelState
from closedloop_walking.core.gait_mode import GaitIntent, Mode, gait_mode
from closedloop_walking.core.ismpc import ExternalForce, MpcSolution
from closedloop_walking.core.schemes import PendulumController, PendulumMeasurement
from closedloop_walking.core.step_recovery import Recovery, StandingRecovery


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


class ReferenceStage:
    """The footstep reference P̂_f, T̂_s of each update: the standing step recovery (Sec.
    IV-E) when standing becomes infeasible, else the velocity-command planner (Sec. III-B)
    from a standing start on ``stance`` (with ``planner``; without, the fixed ``plan``).
    ``footstep_planner_node`` runs this stage over DDS."""

    def __init__(
        self,
        robot,
        plan: FootstepPlan,
        lag_s: float,
        zmp_model,
        *,
        recovery: bool = False,
        recovery_margin_m: float = 0.0,
        planner: bool = False,
        start_delay_s: float = DEFAULT_START_DELAY_S,
    ):
        self.robot = robot
        self.lag_s = lag_s
        self.planner = (
            FootstepPlanner(robot.steps, robot.mpc.preview_horizon_s, start_delay_s)
            if planner
            else None
        )
        self.reference = FootstepPlan.standing(plan.stance) if planner else plan
        self.recovery = None
        if recovery:
            steps = steps_for_lagged_zmp(robot.steps, zmp_model)
            solver = FeasibilitySolver(robot.omega_per_s, robot.feet, steps)
            self.recovery = StandingRecovery(solver, steps, margin_m=recovery_margin_m)
        self.recovering_until_s = -np.inf

    def update(
        self, m: PendulumMeasurement, executed: FootstepPlan, command: VelocityCommand | None
    ) -> Recovery | None:
        """One update at ``m.t_s`` given the plan being executed; the recovery it triggered,
        if any. The new reference is :attr:`reference`."""
        robot, t = self.robot, m.t_s
        triggered = None
        if self.recovery is not None and t >= self.reference.end_s:
            stance = executed.final_stance() if executed.steps else executed.stance
            dcm = m.com_xy_m + m.com_velocity_xy_mps / robot.omega_per_s
            triggered = self.recovery.update(
                t, stance, dcm, m.zmp_xy_m, robot.omega_per_s, self.lag_s
            )
            if triggered is not None:
                self.reference = triggered.plan
                self.recovering_until_s = triggered.plan.end_s
        if self.planner is not None and not self.recovering(t):
            velocity = command if command is not None else VelocityCommand()
            self.reference = self.planner.update(t, executed, velocity).plan
        return triggered

    def recovering(self, t_s: float) -> bool:
        """The recovery's steps are being made (the planner waits)."""
        return t_s < self.recovering_until_s

    def intent(self, moving: bool) -> GaitIntent:
        """What this stage decided at its last update, ``moving``: the command is not zero."""
        return GaitIntent(self.recovering_until_s, self.planner is not None and not moving)

    def mode(self, plan: FootstepPlan, t_s: float, moving: bool) -> Mode:
        """The gait mode of the executed ``plan`` at ``t_s`` (:func:`gait_mode`)."""
        return gait_mode(plan, t_s, self.intent(moving))


class ForceDistributionStage:
    """Sec. V-A on each update's MPC solution, with the contact model state carried from
    one update to the next; ``force_distribution_node`` runs this stage over DDS."""

    def __init__(self, robot, zmp_model):
        self.robot = robot
        self.zmp_model = zmp_model
        self.distribution = ForceDistribution(robot)
        self.contact_state = ContactModelState.standing(robot.body.mass_kg)

    def update(
        self,
        plan: FootstepPlan,
        inputs_xy_m: np.ndarray,
        zmp_reference_xy_m: np.ndarray,
        m: PendulumMeasurement,
        command_xy_m: np.ndarray,
    ) -> ForceDistributionSolution | None:
        """Per-foot references over the next Δt for the MPC update at ``m`` (its plan, inputs
        u^k (C, 2) and reference x_z,r [m]; ``command_xy_m`` the ZMP command in force before
        it); None in single support."""
        robot = self.robot
        zmp = planned_zmp_samples(
            m.zmp_xy_m, command_xy_m, inputs_xy_m, self.zmp_model, robot.mpc.dt_s,
            self.distribution.zmp_samples,
        )  # fmt: skip
        phase = ContactPhase.from_plan(plan, m.t_s)
        request = ForceDistributionInput(
            m.t_s, phase, zmp, zmp_reference_xy_m, self.contact_state, robot.body.mass_kg
        )
        result = self.distribution.solve(request)
        self.contact_state = result.next_state
        return result if result.double_support else None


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
        model = self.controller.mpc.model
        self.references = ReferenceStage(
            robot, plan, self.controller.lag_s, model, recovery=recovery,
            recovery_margin_m=recovery_margin_m, planner=planner,
        )  # fmt: skip
        self.plan = self.references.reference
        self.distribution = ForceDistributionStage(robot, model) if force_distribution else None
        self.feet: ForceDistributionSolution | None = None
        self.mode = Mode.STANDING if self.plan.is_standing_plan else Mode.WALKING

    @property
    def reference(self) -> FootstepPlan:
        return self.references.reference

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
        controller = self.controller
        t = measurement.t_s
        updates = controller.clock.due(t)
        triggered = None
        if updates:
            triggered = self.references.update(measurement, self.plan, command)
        moving = command is not None and not command.is_zero
        previous_command = (
            measurement.zmp_xy_m if controller.command is None else controller.command
        )
        out = controller.step(measurement, self.reference, external_force)
        timings = dict(controller.timings_ms)
        self.plan = out.plan
        if self.distribution is not None and out.solution is not None:
            start = time.perf_counter()
            sol = out.solution
            self.feet = self.distribution.update(
                sol.plan, sol.inputs_xy_m, sol.zmp_reference_xy_m, measurement, previous_command
            )
            timings["force_distribution"] = 1e3 * (time.perf_counter() - start)
        self.mode = self.references.mode(self.plan, t, moving)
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
