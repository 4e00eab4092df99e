"""The humanoid push sweep (humanoid/sweep.py): the bisection on a cheap monotone survival
test, the push's timing and direction, and one short real bisection on JVRC-1."""

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.simulate import run_simulation
from closedloop_walking.humanoid.sweep import (
    PUSH_DURATION_S,
    PushSweepSetup,
    bisect_impulse,
    push_timing,
    survived,
    sweep_scheme,
)

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`


def test_bisection_brackets_the_threshold_of_a_monotone_test():
    threshold, upper, iterations = 17.3, 60.0, 10
    result = bisect_impulse(lambda j: j <= threshold, upper, iterations)
    assert result.survived_ns <= threshold < result.failed_ns
    assert result.failed_ns - result.survived_ns == pytest.approx(upper / 2**iterations)
    assert len(result.trials) == iterations + 2  # unpushed, upper bound, the halvings
    assert all(ok == (j <= threshold) for j, ok in result.trials)


def test_bisection_edge_cases():
    never = bisect_impulse(lambda j: False, 60.0, 5)
    assert (never.survived_ns, never.failed_ns, len(never.trials)) == (0.0, 0.0, 1)
    always = bisect_impulse(lambda j: True, 60.0, 5)
    assert (always.survived_ns, always.failed_ns, len(always.trials)) == (60.0, None, 2)


def test_push_timing_is_the_middle_of_the_third_single_support():
    """Single supports at ticks 10-19, 30-39, 50-59 (δ = 5 ms): the third one's middle tick
    is 54 (0.27 s); the ZMP lies right of the CoM there, so the swing foot is on the left
    and a lateral push points to +y; the impulse sets the force over 0.1 s."""
    robot = load_robot_config("jvrc1")
    support = np.full(80, 2)
    for start in (10, 30, 50):
        support[start : start + 10] = 1
    com = np.zeros((80, 2))
    zmp = np.zeros((80, 2))
    zmp[:, 1] = -0.09
    series = {"t_s": 0.005 * np.arange(80), "support": support, "com_xy_m": com, "zmp_xy_m": zmp}
    lateral = push_timing(PushSweepSetup(robot), series)
    assert lateral.start_s == pytest.approx(0.27)
    assert lateral.direction_xy == (0.0, 1.0)
    push = lateral.push(12.0)
    assert push.duration_s == PUSH_DURATION_S
    assert push.force_n == pytest.approx((0.0, 120.0, 0.0))
    assert push.impulse_n_s == pytest.approx(12.0)
    forward = push_timing(PushSweepSetup(robot, direction="forward"), series)
    assert forward.direction_xy == (1.0, 0.0)
    with pytest.raises(InvalidInputError, match="single supports"):
        push_timing(PushSweepSetup(robot), series | {"support": np.full(80, 2)})
    with pytest.raises(InvalidInputError, match="direction"):
        PushSweepSetup(robot, direction="up")


def test_a_short_real_bisection_on_jvrc1():
    """Standing JVRC-1 pushed forward at 2 s (4 s runs), bisection over [0, 40] N s in two
    halvings: the result is a survived impulse above zero, the bracket's upper end a
    failed one, and re-running both gives the same outcomes (deterministic runs)."""
    robot = load_robot_config("jvrc1")
    setup = PushSweepSetup(robot, direction="forward", phase="standing", standing_duration_s=4.0,
                           max_impulse_ns=40.0, iterations=2)  # fmt: skip
    result = sweep_scheme(setup, "closed-loop")
    bisection = result.bisection
    assert len(bisection.trials) == 4
    assert 0.0 < bisection.survived_ns < bisection.failed_ns <= 40.0
    for impulse, expected in ((bisection.survived_ns, True), (bisection.failed_ns, False)):
        run = run_simulation(setup.spec("closed-loop", (result.timing.push(impulse),)))
        assert survived(setup, run.summary) is expected, impulse
        assert run.summary["pushes"][0]["impulse_n_s"] == pytest.approx(impulse)
