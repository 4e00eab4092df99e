"""Velocity-command footstep planner: the reference footsteps P̂_f and timings T̂_s (Sec. III-B).

Gait. A command (v_x [m/s], v_y [m/s], ω_z [rad/s]) is given in the robot's heading frame,
the frame of the last planned sole shifted by l/2 towards the other foot (l the nominal
lateral offset). Each step advances that frame by (v_x T, v_y T) and turns it by ω_z T, with
T the nominal step (double plus single support, both nominal and inside (48)); the next sole,
of the other foot, lies at l/2 on the other side of the advanced frame, with its yaw. A step
is a function of the previous sole and the command only, so a plan replanned under the same
command reproduces its own steps bit for bit.

Limits. In the previous sole's frame the step lands at an offset
(v_x T ∓ (l/2) sin ω_z T, v_y T ∓ (l/2)(1 − cos ω_z T)) from the centre (0, ±l) of the box of
(29)-(31); the command is clamped so that this offset lies inside the box half-size, the yaw
change per step ω_z T within ``max_yaw_rad`` and each component within the robot's velocity
range, and every clamp is reported. Steps are then inside (29)-(31) by construction (a last
projection onto the box only absorbs rounding). A non-finite command is replaced by the zero
command, with a reason: an exception would stop a controller that is walking, and holding the
last command would keep walking on a broken input, whereas zero brings the robot to a stop.

Replanning rule, applied at every update (time t):

* kept unchanged (poses and phase times, bit-identical): the contacts on the ground at t
  (step i >= 1 has touched down at t_s^{i−1} <= t) and the contact being swung to, i.e. the
  next touchdown once its swing has started (t >= t_ds of the current support, Fig. 5);
  during a double support the next touchdown has not left yet and is replanned;
* trimmed: contacts older than the previous support p_f^{−1} (the sole the swing foot left);
  a plan from stance keeps its stance until its first swing step touches down;
* regenerated from the command: every later contact, until the last t_s reaches t + T_p.

Start: from standing with a non-zero command at t, a double support of nominal duration slides
the ZMP from the stance midpoint onto the support sole from t + ``start_delay_s``; the first
swing foot is on the side of v_y (of ω_z when v_y = 0; the left one for a straight walk). The
delay lets the IS-MPC shift the ZMP before the sliding rectangle of (27)-(28) leaves the
midpoint: with a double support starting at the update itself, the IS-MPC of ``ismpc.py``
(ZMP delay δ_d and lag λ of (19)) is infeasible from rest.

Stop: under the zero command (exactly zero; a deadband belongs to the node layer) the plan ends
standing (``ends_standing``) with two closing steps: the other foot beside the last kept
contact at the nominal offset l, then the first foot beside it (kept contacts already side by
side, to :data:`STOP_SETTLED_M`, end the plan as they are); the last step's t_s is a
placeholder inside (48). Once the first closing step has left the ground, the second is
dropped if that step is still beside its predecessor to :data:`STOP_SETTLED_M`; if the
feasibility solver (Sec. IV) has moved it farther, to catch a DCM the stop alone cannot
hold, the second stays (or, for a last step moved in its swing, is added), and the rule
applies again to it. A last step already on the ground ends the plan as it is: the standing
recovery's plans end where their steps landed. Undisturbed, two more steps touch
down. With a single closing step the solver had to move the stance's midpoint, and with it
the standing region (44), under the DCM with one step, twice as far as the DCM's error: a
push before the stop that walking survives made the robot fall. Once the final double
support is over the plan is ``FootstepPlan.standing(final stance)``. Once the last step has
left the ground the stop is committed: a new command is deferred, with a reason, and starts
walking again from standing. A zero command while standing leaves the standing plan
unchanged; a zero command before the first swing (during the start delay or the first double
support) cancels the start: the plan is standing again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from closedloop_walking.core.config import StepConfig
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose, Stance
from closedloop_walking.core.zmp_constraints import kinematic_bounds

DEFAULT_START_DELAY_S = 0.3
"""Standing time before the first double support [s]. Measured with the IS-MPC on JVRC-1
(pendulum model, five start directions): 0 s is infeasible from rest, 0.05-0.2 s gives single
infeasible updates, 0.25 s and above none. About 1/ω = 0.30 s for its CoM height."""
_BOX_MARGIN_M = 1e-9
"""Steps are kept this far inside the box of (29)-(31), so that rounding cannot violate it."""
_YAW_MARGIN_RAD = 1e-12
"""Yaw changes are kept this far inside ``max_yaw_rad``, for the same reason."""
STOP_SETTLED_M = 0.05
"""A stop ends with a sole whose pose relative to the sole before it is (0, ±l, 0) to this
[m] (and [rad] in yaw); a closing step the feasibility solver has moved farther is followed
by another one. Undisturbed, the solver moves JVRC-1's closing step by less than 1 cm and
Talos's by 2.2 cm (at 2 cm, Talos stepped on and fell); a push before the stop moved
JVRC-1's by up to 0.3 m (docs/terrain-diagnosis.md, eighth pass)."""
_TIME_TOLERANCE_S = 1e-9
"""Phase times within this of the update time (or of the horizon) count as reached [s]: the
plan's times come from solvers whose last bits differ between processes (and machines), and
a tie decided by rounding noise changed the number of planned steps (seen: two processes
1e-15 s apart, one step more, 18 cm apart after 8 s)."""


@dataclass(frozen=True)
class VelocityCommand:
    """Walking velocity in the robot's heading frame: v_x, v_y [m/s], ω_z [rad/s]."""

    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_radps: float = 0.0
    step_in_place: bool = False
    """Keep stepping at zero velocity (otherwise a zero command stops and stands)."""

    @property
    def is_zero(self) -> bool:
        """Zero velocity and no stepping in place: the command to stop and stand."""
        still = self.vx_mps == 0.0 and self.vy_mps == 0.0 and self.wz_radps == 0.0
        return still and not self.step_in_place


@dataclass(frozen=True)
class PlannerOutput:
    """One planner update: the plan, the command it realises and why it differs, if it does.

    ``clamped`` is true when ``command_used`` is not the requested command (out of range or not
    finite); ``reasons`` says why, and also reports a command deferred by a committed stop.
    """

    plan: FootstepPlan
    clamped: bool
    command_used: VelocityCommand
    reasons: tuple[str, ...] = ()


def pose_in_frame(pose: SolePose, frame: SolePose) -> tuple[float, float, float]:
    """``pose`` in the frame of the sole ``frame``: (x [m], y [m], yaw in (−π, π] [rad])."""
    c, s = math.cos(frame.yaw_rad), math.sin(frame.yaw_rad)
    dx, dy = pose.x_m - frame.x_m, pose.y_m - frame.y_m
    dyaw = math.remainder(pose.yaw_rad - frame.yaw_rad, 2.0 * math.pi)
    return c * dx + s * dy, -s * dx + c * dy, dyaw


def pose_from_frame(frame: SolePose, x_m: float, y_m: float, yaw_rad: float) -> SolePose:
    """The world pose of (x_m, y_m, yaw_rad) given in the frame of the sole ``frame``."""
    c, s = math.cos(frame.yaw_rad), math.sin(frame.yaw_rad)
    return SolePose(
        frame.x_m + c * x_m - s * y_m,
        frame.y_m + s * x_m + c * y_m,
        math.remainder(frame.yaw_rad + yaw_rad, 2.0 * math.pi),
    )


def _side(foot: Foot) -> float:
    """+1 for the left foot, −1 for the right one (the sign of its lateral offset)."""
    return 1.0 if foot is Foot.LEFT else -1.0


def first_swing_foot(command: VelocityCommand) -> Foot:
    """The foot on the side of v_y (of ω_z when v_y = 0); the left one for a straight walk."""
    direction = command.vy_mps if command.vy_mps != 0.0 else command.wz_radps
    return Foot.RIGHT if direction < 0.0 else Foot.LEFT


class FootstepPlanner:
    """Reference footstep plans from velocity commands; see the module docstring.

    ``steps`` gives the box (29)-(31), the yaw limit, the nominal durations inside (48) and
    the velocity range; ``preview_horizon_s`` is T_p, the time a walking plan covers;
    ``start_delay_s`` [s] is the standing time between a start command and the first double
    support. Its default, :data:`DEFAULT_START_DELAY_S`, is measured, not from the paper.
    """

    def __init__(
        self,
        steps: StepConfig,
        preview_horizon_s: float,
        start_delay_s: float = DEFAULT_START_DELAY_S,
    ) -> None:
        for name, value in (
            ("preview_horizon_s", preview_horizon_s),
            ("start_delay_s", start_delay_s),
        ):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if preview_horizon_s == 0.0:
            raise ValueError("preview_horizon_s must be > 0, got 0")
        self.cfg = steps
        self.preview_horizon_s = float(preview_horizon_s)
        self.start_delay_s = float(start_delay_s)
        self.step_s = steps.nominal_step_s

    # ------------------------------------------------------------------ command limits
    def limit(self, command: VelocityCommand) -> tuple[VelocityCommand, tuple[str, ...]]:
        """The command inside the robot's and the step box's limits, and the clamps made."""
        values = {"vx_mps": command.vx_mps, "vy_mps": command.vy_mps, "wz_radps": command.wz_radps}
        bad = [f"{name}={value}" for name, value in values.items() if not math.isfinite(value)]
        if bad:
            reason = f"non-finite command ({', '.join(bad)}): replaced by the zero command (stop)"
            return VelocityCommand(), (reason,)
        reasons: list[str] = []
        wz = self._clamp("wz_radps", command.wz_radps, self._yaw_rate_limits(), reasons)
        turn_rad = abs(wz) * self.step_s
        vx = self._clamp("vx_mps", command.vx_mps, self._forward_limits(turn_rad), reasons)
        vy = self._clamp("vy_mps", command.vy_mps, self._lateral_limits(turn_rad), reasons)
        return VelocityCommand(vx, vy, wz, command.step_in_place), tuple(reasons)

    def _yaw_rate_limits(self) -> dict[str, float]:
        """Limits of |ω_z| [rad/s]: the robot's range, the yaw change per step, and the turn at
        which the turning offsets alone fill the box."""
        c, half_l = self.cfg, 0.5 * self.cfg.lateral_offset_m
        turn = min(
            math.asin(min(1.0, 0.5 * c.box_x_m / half_l)),
            math.acos(max(-1.0, 1.0 - 0.5 * c.box_y_m / half_l)),
        )
        return {
            "steps.max_wz_radps": c.max_wz_radps,
            "steps.max_yaw_rad per nominal step": c.max_yaw_rad / self.step_s,
            "steps.box_x_m/box_y_m while turning": turn / self.step_s,
        }

    def _forward_limits(self, turn_rad: float) -> dict[str, float]:
        """Limits of |v_x| [m/s]: the robot's range and the box length (29)-(31)."""
        c = self.cfg
        room_m = 0.5 * c.box_x_m - 0.5 * c.lateral_offset_m * math.sin(turn_rad)
        return {"steps.max_vx_mps": c.max_vx_mps, "steps.box_x_m": max(room_m, 0.0) / self.step_s}

    def _lateral_limits(self, turn_rad: float) -> dict[str, float]:
        """Limits of |v_y| [m/s]: the robot's range and the box width (29)-(31)."""
        c = self.cfg
        room_m = 0.5 * c.box_y_m - 0.5 * c.lateral_offset_m * (1.0 - math.cos(turn_rad))
        return {"steps.max_vy_mps": c.max_vy_mps, "steps.box_y_m": max(room_m, 0.0) / self.step_s}

    @staticmethod
    def _clamp(name: str, value: float, limits: dict[str, float], reasons: list[str]) -> float:
        source, limit = min(limits.items(), key=lambda item: item[1])
        if abs(value) <= limit:
            return float(value)
        clamped = math.copysign(limit, value)
        reasons.append(f"{name}={value:g} clamped to {clamped:g} (limit of {source})")
        return clamped

    # ------------------------------------------------------------------ one update
    def update(self, t_s: float, executed: FootstepPlan, command: VelocityCommand) -> PlannerOutput:
        """The reference plan at time ``t_s`` [s], replanned from ``executed`` (the plan being
        walked, e.g. the previous output) for ``command``; see the module's replanning rule.

        Raises :class:`InvalidInputError` for a non-finite time, or a walking plan that ended
        before ``t_s`` (the planner must be updated at least once per T_p).
        """
        if not math.isfinite(t_s):
            raise InvalidInputError(f"planner time is not finite: {t_s}")
        used, reasons = self.limit(command)
        clamped = used != command
        if executed.steps and executed.ends_standing and t_s >= executed.end_s:
            executed = FootstepPlan.standing(executed.final_stance())
        if executed.is_standing_plan:
            plan = executed if used.is_zero else self._start(t_s, executed.stance, used)
            return PlannerOutput(plan, clamped, used, reasons)
        if not executed.ends_standing and t_s >= executed.steps[-1].t_s_s:
            raise InvalidInputError(
                f"the walking plan ended at t={executed.steps[-1].t_s_s:.3f} s, before "
                f"t={t_s:.3f} s: update the planner at least once per preview horizon"
            )
        plan, note = self._replan(t_s, executed, used)
        return PlannerOutput(plan, clamped, used, reasons + note)

    def _start(self, t_s: float, stance: Stance, command: VelocityCommand) -> FootstepPlan:
        """Leave ``stance`` after ``start_delay_s``: a nominal double support onto the support
        sole, then steps (the first swing foot by :func:`first_swing_foot`)."""
        c = self.cfg
        support = first_swing_foot(command).other
        start_s = t_s + self.start_delay_s
        t_ds = start_s + c.nominal_double_support_s
        first = Footstep(support, stance.sole(support), t_ds, t_ds + c.nominal_single_support_s)
        steps = self._walk([first], t_s, command)
        return FootstepPlan(stance, start_s, tuple(steps), ends_standing=False)

    def _replan(
        self, t_s: float, executed: FootstepPlan, command: VelocityCommand
    ) -> tuple[FootstepPlan, tuple[str, ...]]:
        """Keep, trim and regenerate ``executed`` at ``t_s`` (a plan under way)."""
        steps = executed.steps
        landed = _last_landed(executed, t_s + _TIME_TOLERANCE_S)
        swinging = landed + 1 < len(steps) and t_s >= steps[landed].t_ds_s - _TIME_TOLERANCE_S
        kept_end = landed + 1 if swinging else landed
        from_stance = executed.starts_from_stance and landed == 0
        first = 0 if from_stance else max(landed - 1, 0)
        kept = list(steps[first : kept_end + 1])
        if executed.ends_standing and kept_end == len(steps) - 1:
            if command.is_zero and swinging and not self._settled(kept[-2], kept[-1]):
                # the solver moved the closing step in its swing: one more (module docstring)
                kept.append(self._closing_step(kept[-1]))
                return self._plan(executed, from_stance, kept, ends_standing=True), ()
            note = () if command.is_zero else (_deferred(executed),)
            return self._plan(executed, from_stance, kept, ends_standing=True), note
        if not command.is_zero:
            kept = self._walk(kept, t_s, command)
            return self._plan(executed, from_stance, kept, ends_standing=False), ()
        if from_stance and kept_end == 0:  # nothing has left the ground: cancel the start
            return FootstepPlan.standing(executed.stance), ()
        if kept_end == 0 or not self._settled(steps[kept_end - 1], steps[kept_end]):
            kept.append(self._closing_step(kept[-1]))
            kept.append(self._closing_step(kept[-1]))  # dropped if the first one settles
        return self._plan(executed, from_stance, kept, ends_standing=True), ()

    def _plan(
        self, executed: FootstepPlan, from_stance: bool, steps: list[Footstep], ends_standing: bool
    ) -> FootstepPlan:
        """A plan from ``executed``'s stance, or one under way whose stance is p_f^{−1}, p_f^0."""
        if from_stance:
            stance, start_s = executed.stance, executed.start_s
        else:
            a, b = steps[0], steps[1]
            left, right = (a, b) if a.foot is Foot.LEFT else (b, a)
            stance, start_s = Stance(left.pose, right.pose), -math.inf  # start_s unused
        return FootstepPlan(stance, start_s, tuple(steps), ends_standing, from_stance)

    # ------------------------------------------------------------------ steps
    def _walk(self, steps: list[Footstep], t_s: float, command: VelocityCommand) -> list[Footstep]:
        """``steps`` followed by steps at ``command`` until the last t_s reaches t_s + T_p."""
        horizon_s = t_s + self.preview_horizon_s
        steps = list(steps)
        while steps[-1].t_s_s < horizon_s - _TIME_TOLERANCE_S:
            steps.append(self._next_step(steps[-1], command))
        return steps

    def _next_step(self, previous: Footstep, command: VelocityCommand) -> Footstep:
        """The step after ``previous`` at ``command`` (module docstring), inside (29)-(31)."""
        c, period = self.cfg, self.step_s
        half_l = 0.5 * c.lateral_offset_m
        max_turn = c.max_yaw_rad - _YAW_MARGIN_RAD
        turn = min(max(command.wz_radps * period, -max_turn), max_turn)
        side = _side(previous.foot.other)
        # heading frame: the previous sole shifted by l/2 towards the next foot, then advanced
        origin_x, origin_y = command.vx_mps * period, side * half_l + command.vy_mps * period
        x = origin_x - math.sin(turn) * side * half_l
        y = origin_y + math.cos(turn) * side * half_l
        x, y = self._inside_box(previous.foot, x, y)
        return self._step_after(previous, pose_from_frame(previous.pose, x, y, turn))

    def _closing_step(self, previous: Footstep) -> Footstep:
        """The other foot beside ``previous`` at the nominal offset l, same yaw (the centre of
        the box of (29)-(31)); its t_s is a placeholder inside (48), as the plan stands from
        its t_ds."""
        y = _side(previous.foot.other) * self.cfg.lateral_offset_m
        return self._step_after(previous, pose_from_frame(previous.pose, 0.0, y, 0.0))

    def _step_after(self, previous: Footstep, pose: SolePose) -> Footstep:
        """The other foot at ``pose``, touching down at t_s of ``previous``; nominal phases."""
        t_ds = previous.t_s_s + self.cfg.nominal_double_support_s
        return Footstep(previous.foot.other, pose, t_ds, t_ds + self.cfg.nominal_single_support_s)

    def _inside_box(self, previous_foot: Foot, x_m: float, y_m: float) -> tuple[float, float]:
        """(x_m, y_m), in the previous sole's frame, projected onto the box of (29)-(31)."""
        c = self.cfg
        lower, upper = kinematic_bounds(previous_foot, c.box_x_m, c.box_y_m, c.lateral_offset_m)
        x = min(max(x_m, lower[0] + _BOX_MARGIN_M), upper[0] - _BOX_MARGIN_M)
        y = min(max(y_m, lower[1] + _BOX_MARGIN_M), upper[1] - _BOX_MARGIN_M)
        return float(x), float(y)

    def _settled(self, a: Footstep, b: Footstep) -> bool:
        """Whether ``b`` stands beside ``a`` at the nominal offset l with the same yaw, to
        :data:`STOP_SETTLED_M`."""
        x, y, yaw = pose_in_frame(b.pose, a.pose)
        target_y = _side(b.foot) * self.cfg.lateral_offset_m
        return max(abs(x), abs(y - target_y), abs(yaw)) <= STOP_SETTLED_M


def _last_landed(plan: FootstepPlan, t_s: float) -> int:
    """Index of the latest step on the ground at ``t_s`` (step 0 always is, Fig. 5)."""
    upcoming = plan.next_step_index(t_s)
    return len(plan.steps) - 1 if upcoming is None else upcoming - 1


def _deferred(plan: FootstepPlan) -> str:
    return (
        f"stop committed (the closing step has left the ground): the command applies from "
        f"standing, at t={plan.end_s:.3f} s"
    )
