"""The update clock (core/update_clock.py) and the gait mode (core/gait_mode.py): the one rule
of every loop and node for when an IS-MPC update runs and what the robot is doing."""

import math

import pytest

from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose, Stance
from closedloop_walking.core.gait_mode import GaitIntent, Mode, gait_mode
from closedloop_walking.core.update_clock import UpdateClock


def updates(clock: UpdateClock, period_s: float, n: int) -> list[int]:
    return [k for k in range(n) if clock.tick(k * period_s)]


def test_every_tenth_tick_when_delta_divides_the_mpc_period():
    assert updates(UpdateClock(0.05), 0.005, 41) == [0, 10, 20, 30, 40]


def test_the_interval_alternates_when_delta_does_not_divide_it():
    """HRP-2KAI: Δt = 50 ms, δ = 4 ms: the first tick at or after each multiple of Δt."""
    ticks = updates(UpdateClock(0.05), 0.004, 100)
    assert ticks == [0, 13, 25, 38, 50, 63, 75, 88]
    assert {4 * (b - a) for a, b in zip(ticks, ticks[1:], strict=False)} == {48, 52}


def test_the_grid_starts_at_the_first_tick_and_missed_multiples_are_skipped():
    clock = UpdateClock(0.05)
    assert clock.tick(1.234) and not clock.due(1.283) and clock.due(1.284)
    assert clock.tick(1.5)  # nine multiples missed: one update, then the grid goes on
    assert clock.next_s == pytest.approx(1.534)
    with pytest.raises(ValueError):
        UpdateClock(0.0)


def one_step_plan() -> FootstepPlan:
    stance = Stance(left=SolePose(0.0, 0.1, 0.0), right=SolePose(0.0, -0.1, 0.0))
    step = Footstep(Foot.LEFT, SolePose(0.2, 0.1, 0.0), 1.2, 1.9)
    return FootstepPlan(stance, 0.3, (Footstep(Foot.RIGHT, stance.right, 0.5, 1.0), step))


@pytest.mark.parametrize(
    ("t_s", "intent", "mode"),
    [
        (0.1, GaitIntent(), Mode.STANDING),  # before the plan starts
        (0.8, GaitIntent(), Mode.WALKING),
        (0.8, GaitIntent(stopping=True), Mode.STOPPING),
        (0.8, GaitIntent(1.9), Mode.RECOVERY),
        (1.95, GaitIntent(2.5, stopping=True), Mode.STANDING),  # the plan is done
    ],
)
def test_the_gait_mode_of_a_plan(t_s, intent, mode):
    plan = one_step_plan()
    assert gait_mode(plan, t_s, intent) is mode
    assert gait_mode(FootstepPlan.standing(plan.stance), t_s, intent) is Mode.STANDING
    assert GaitIntent().recovering_until_s == -math.inf
