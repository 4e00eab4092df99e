"""Step position and timing adaptation (Sec. IV) on the pendulum plant: issue 3's goal.

Measured with closedloop_walking.pendulum.sweep (JVRC-1, closed-loop scheme, bisection with
7 iterations on [0, 60] N s, push of 0.1 s in the middle of step 3's single support):

    walking at           lateral (to swing side)  lateral (to support side)  forward
    0.20 m/s  no adapt          11.7 N s                 11.7 N s             24.4 N s
    0.20 m/s  adapt             30.9 N s                 16.4 N s             50.6 N s
    0.15 m/s  no adapt          11.7 N s                 11.7 N s             27.2 N s
    0.15 m/s  adapt             30.9 N s                 16.4 N s             53.4 N s

The goal ("with --adapt the largest survived lateral impulse >= 1.5 x the one without") is
met for the sweep's lateral push (towards the swing foot), 2.6 x; a push towards the
support side reaches 1.4 x only. Here: bisect without adaptation (fewer iterations), then
check that adaptation survives 1.5 x its upper bound, lateral and forward.
"""

import functools

import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.pendulum.sweep import SweepSetup, largest_survived_impulse, survives

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

VX_MPS = 0.2  # issue 3: walking at 0.2 m/s


@functools.cache
def _robot():
    return load_robot_config("jvrc1")


@pytest.mark.parametrize("direction", ["lateral-swing", "forward"])
def test_adaptation_survives_one_and_a_half_times_the_push(direction):
    plain = SweepSetup(robot=_robot(), direction=direction, vx_mps=VX_MPS, iterations=5)
    without = largest_survived_impulse(plain, "closed-loop")
    assert without > 5.0  # the IS-MPC alone absorbs a real push (measured 11.7 / 24.4 N s)
    adapted = SweepSetup(robot=_robot(), direction=direction, vx_mps=VX_MPS, adapt=True)
    # a bisection upper bound of 60/32 N s above what it finds: 1.5 x the bound is stricter
    upper = without + plain.max_impulse_ns / 2**plain.iterations
    assert survives(adapted, "closed-loop", 1.5 * upper)
    assert not survives(plain, "closed-loop", 1.5 * upper)
