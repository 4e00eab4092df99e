"""The pendulum layer's controller of a scheme of Sec. VI-B: feasibility, IS-MPC, and the
ZMP command every δ.

:class:`PendulumController` runs any of the three schemes of
:mod:`~closedloop_walking.core.control_scheme` (``closed-loop``,
``dcm-closed-loop-stabilizer``, ``open-loop-stabilizer``); the scheme object decides the
ZMP model, the state the IS-MPC is given, whether known forces reach it and the command
between updates, so nothing here asks which scheme it runs.

A controller is stepped at the whole-body rate δ; the MPC runs when its
:class:`~closedloop_walking.core.update_clock.UpdateClock` says (every Δt from the first
tick).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from closedloop_walking.core.control_scheme import (
    SCHEMES,
    PendulumMeasurement,
    UpdateReference,
    make_scheme,
)
from closedloop_walking.core.errors import InvalidInputError, require_finite
from closedloop_walking.core.feasibility import (
    FeasibilityResult,
    FeasibilitySolver,
    steps_for_lagged_zmp,
)
from closedloop_walking.core.footsteps import Footstep, FootstepPlan, SoleContact
from closedloop_walking.core.ismpc import ExternalForce, IsMpc, MpcSolution, MpcState
from closedloop_walking.core.qp import InfeasibleQpError
from closedloop_walking.core.update_clock import UpdateClock

__all__ = ["SCHEMES", "ControlOutput", "PendulumController", "PendulumMeasurement"]


@dataclass(frozen=True)
class ControlOutput:
    """What the controller sends for the next δ, and what it based it on."""

    zmp_command_xy_m: np.ndarray
    plan: FootstepPlan
    solution: MpcSolution | None  # the MPC update of this tick, if one ran and succeeded
    error: str | None  # why the MPC update of this tick failed (the last command is held)


class PendulumController:
    """The scheme called ``scheme`` (one of :data:`SCHEMES`) for a robot (a RobotConfig),
    stepped every ``period_s``.

    What it keeps of the last solved update, also set by a node that gets the update over
    DDS: :attr:`update` (what the stabilizer tracks) and :attr:`model_state` (the update's
    modelled (c, ċ, z) at the next update, rows (3, 2)); :attr:`given`: the state the
    IS-MPC was given at the last update."""

    def __init__(self, scheme: str, robot, period_s: float | None = None, adapt: bool = False):
        self.robot = robot
        self.period = robot.force_control.wbc_period_s if period_s is None else period_s
        self.scheme = make_scheme(scheme, robot, self.period)
        self.clock = UpdateClock(robot.mpc.dt_s)
        model = self.scheme.zmp_model
        self.mpc = IsMpc(robot.mpc, robot.omega_per_s, model, robot.feet, robot.steps)
        self.command = None
        self.solution: MpcSolution | None = None
        self.update: UpdateReference | None = None
        self.model_state: np.ndarray | None = None
        self.given: MpcState | None = None
        self.executed: FootstepPlan | None = None
        self.failures = 0
        # Sec. IV: re-plan step positions and timings before each MPC update
        self.lag_s = model.response_s
        steps = steps_for_lagged_zmp(robot.steps, model)
        self.feasibility = (
            FeasibilitySolver(robot.omega_per_s, robot.feet, steps) if adapt else None
        )
        self.last_feasibility: FeasibilityResult | None = None
        self.timings_ms: dict[str, float] = {}  # this tick's feasibility and MPC updates [ms]

    def mpc_state(self, m: PendulumMeasurement) -> MpcState:
        """The state the scheme gives its MPC at ``m`` (with the command in force)."""
        return self.scheme.mpc_state(m, self.command, self.model_state)

    def mpc_state_of(self, measured: MpcState) -> MpcState:
        """:meth:`mpc_state` for a measured state that carries the command in force (what
        a node receives on ``/pendulum/state``); that command becomes the one in force."""
        self.command = measured.zmp_command_xy_m
        m = PendulumMeasurement(
            measured.t_s, measured.com_xy_m, measured.com_velocity_xy_mps, measured.zmp_xy_m,
            measured.contacts,
        )  # fmt: skip
        return self.mpc_state(m)

    def step(
        self,
        measurement: PendulumMeasurement,
        plan: FootstepPlan,
        external_force: ExternalForce | None = None,
    ) -> ControlOutput:
        """One tick of δ for the reference ``plan`` (the planner's footsteps P̂_f).

        Returns the plan being executed: the reference with the MPC's optimized positions
        of the coming steps and the positions where the past steps landed. Never returns a
        non-finite command: on bad input or a failed MPC the last command is held and the
        reason is returned. ``external_force``: a disturbance known to the closed-loop
        IS-MPC for the rest of its duration (40); the baselines ignore it."""
        error = None
        solution = None
        try:
            m = PendulumMeasurement(
                float(measurement.t_s),
                require_finite("measured CoM", measurement.com_xy_m),
                require_finite("measured CoM velocity", measurement.com_velocity_xy_mps),
                require_finite("measured ZMP", measurement.zmp_xy_m),
                measurement.contacts,
            )
        except InvalidInputError as exc:
            m, error = None, str(exc)
        if self.command is None:
            if m is None:
                raise InvalidInputError(f"first measurement unusable: {error}")
            self.command = m.zmp_xy_m.copy()
        self.timings_ms = {}
        if m is not None and self.clock.tick(m.t_s):
            state = self.given = self.mpc_state(m)
            try:
                base = self.feasible_plan(state, plan)
            except (InfeasibleQpError, InvalidInputError) as exc:
                error = str(exc)
                self.failures += 1
            else:
                solution, error = self.solve(state, base, external_force)
        executed = self.executed_plan(plan, m.t_s if m is not None else -math.inf)
        if m is not None and self.update is not None:
            self.command = self.scheme.command(m, self.update, executed, self.command)
        return ControlOutput(self.command.copy(), executed, solution, error)

    # The stages of one update, in order; the node graph runs each in its own node
    # (feasibility_node, mpc_node) with the same code, so both loops compute the same numbers.
    def feasible_plan(self, state: MpcState, reference: FootstepPlan) -> FootstepPlan:
        """Stage 1 (Sec. IV): the reference P̂_f rebased on the plan being executed
        (:attr:`executed`) and, with ``adapt``, its step positions and timings re-planned by
        the feasibility solver. Raises InfeasibleQpError / InvalidInputError."""
        base = self._rebased(reference, state.t_s, contacts=state.contacts)
        if self.feasibility is not None:
            start = time.perf_counter()
            base = self._adapt(base, state)
            self.timings_ms["feasibility"] = 1e3 * (time.perf_counter() - start)
        return base

    def solve(
        self, state: MpcState, base: FootstepPlan, external_force: ExternalForce | None = None
    ) -> tuple[MpcSolution | None, str | None]:
        """Stage 2 (Sec. III): the IS-MPC (24)-(38) on ``base``; a solved update becomes the
        plan being executed and (closed loop) the command. ``(solution, None)`` or ``(None,
        reason)``: on failure the last command is held."""
        known = self.scheme.known_force(external_force)
        start = time.perf_counter()
        try:
            solution = self.mpc.solve(state, base, known)
        except (InfeasibleQpError, InvalidInputError) as exc:
            self.failures += 1
            return None, str(exc)
        self.timings_ms["mpc"] = 1e3 * (time.perf_counter() - start)
        self.accept(solution)
        return solution, None

    def accept(self, solution: MpcSolution) -> None:
        """Keep a solved update: it becomes the plan being executed, what the stabilizer
        tracks, the model's state at the next update, and the command the scheme sends."""
        self.solution = solution
        self.update = UpdateReference.of(solution)
        self.model_state = solution.next_state
        self.executed = solution.plan
        self.command = self.scheme.command_after_update(solution.zmp_reference_xy_m, self.command)

    def executed_plan(self, reference: FootstepPlan, t_s: float) -> FootstepPlan:
        """The plan being executed for the reference ``reference`` at ``t_s``: the last solved
        plan while it has the reference's feet, else the reference rebased on it."""
        if self.executed is not None and _same_feet(self.executed, reference):
            return self.executed
        return self._rebased(reference, t_s)

    def _rebased(
        self,
        reference: FootstepPlan,
        t_s: float,
        coming: FootstepPlan | None = None,
        contacts: tuple[SoleContact, ...] = (),
    ) -> FootstepPlan:
        """The plan to adapt and optimize: the contacts already on the ground as they were
        executed (poses and phase times), the coming steps at the planner's positions P̂_f
        with the planner's phase durations (or at those of ``coming``, a plan with the same
        feet), chained after the current support. A coming step whose sole is measured on
        the ground (``contacts``, an early touchdown) is where it landed
        (:meth:`FootstepPlan.with_landed_step`)."""
        executed = self.executed
        if contacts:  # in every plan the result is built from
            reference, executed, coming = (
                None if plan is None else plan.with_landed_step(t_s, contacts)
                for plan in (reference, executed, coming)
            )
        if executed is None or not reference.steps or not _same_feet(executed, reference):
            return reference
        old = executed.steps
        current = 0  # the last contact on the ground
        while current + 1 < len(old) and old[current].t_s_s <= t_s:
            current += 1
        steps = list(old[: current + 1])
        end = old[current].t_s_s
        source = reference if coming is None or not _same_feet(coming, reference) else coming
        for i in range(current + 1, len(old)):
            ref, previous = source.steps[i], source.steps[i - 1]
            t_ds = end + (ref.t_ds_s - previous.t_s_s)
            t_end = t_ds + (ref.t_s_s - ref.t_ds_s)
            steps.append(Footstep(ref.foot, ref.pose, t_ds, t_end))
            end = t_end
        return replace(reference, steps=tuple(steps))

    def _adapt(self, plan: FootstepPlan, state: MpcState) -> FootstepPlan:
        """Sec. IV on the DCM the MPC sees now, for the plan being executed: the coming steps
        where the last IS-MPC update put them, with the timings of the last adaptation (the
        planner's P̂_f before the first update). A plan still feasible comes out unchanged.

        Measured on the pendulum sweep (JVRC-1, closed loop): re-planning from the planner's
        reference at every update let block coordinate descent jump between local minima
        (an early wide step, then a nominal step with a 1.2 s single support), and judging
        the DCM δ_d + 1/λ ahead with the ZMP held over-reacted; both made the adapted plan
        worse than none (lateral 11.7 -> 9.8 N s). Now 11.7 -> 30.9 N s."""
        if plan.is_standing_plan or state.t_s + self.lag_s >= plan.end_s:
            return plan
        omega = self.robot.omega_per_s
        dcm = state.com_xy_m + state.com_velocity_xy_mps / omega
        executing = self._rebased(plan, state.t_s, self.executed, state.contacts)
        result = self.feasibility.solve(executing, state.t_s, dcm)
        self.last_feasibility = result
        return result.plan


def _same_feet(a: FootstepPlan, b: FootstepPlan) -> bool:
    """Same stance and the same sequence of feet: ``a`` is ``b`` with steps moved or
    re-timed."""
    return (
        a.stance == b.stance
        and len(a.steps) == len(b.steps)
        and all(x.foot is y.foot for x, y in zip(a.steps, b.steps, strict=True))
    )
