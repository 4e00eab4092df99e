"""Plug-and-walk (issue 5): robots other than JVRC-1 walk in the MuJoCo closed loop with
nothing but their robot file (``config/robots/<robot>.yaml``) — the same controller, scheme
and options as JVRC-1.

Each robot walks forward at 0.15 m/s for 15 s, the command held until 3 s before the end,
and must meet the walking criteria of issue 5: no fall, max base tilt < 10°, final base
position within 0.3 m of where the command leads. Also: no controller error (no failed
IS-MPC or whole-body QP update), the measured ZMP inside the soles in contact at every
tick, and the steps the command asks for actually made (touchdowns detected by force).
"""

import functools

import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

VX_MPS = 0.15
DURATION_S = 15.0
MAX_TILT_DEG = 10.0
MAX_FINAL_ERROR_M = 0.3
ZMP_OUTSIDE_TOLERANCE_M = 1e-3

H1_REASON = (
    "H1's legs have no ankle roll: a sole's roll is the leg's. To shift the CoM sideways with "
    "both soles held flat, the whole-body QP rolls the pelvis instead (7 deg at 0.32 s, "
    "17 deg at 0.52 s after the walk starts) while the measured ZMP moves opposite to its "
    "command; the IS-MPC is infeasible from 0.35 s and the robot falls within 2.4 s "
    "(lambda = 40 1/s; with K_a = 0 it falls at 4.1 s)"
)


@functools.cache
def _walk(robot: str):
    spec = SimulationSpec(robot=load_robot_config(robot), vx_mps=VX_MPS, duration_s=DURATION_S)
    return run_simulation(spec)


@pytest.mark.parametrize(
    "robot",
    ["talos", "g1", pytest.param("h1", marks=pytest.mark.xfail(reason=H1_REASON, strict=True))],
)
def test_walks_forward_with_only_its_robot_file(robot):
    result = _walk(robot)
    summary = result.summary
    assert not summary["fell"], summary["duration_s"]
    assert summary["duration_s"] == pytest.approx(DURATION_S)
    assert summary["max_base_tilt_deg"] < MAX_TILT_DEG
    assert summary["final_error_m"] <= MAX_FINAL_ERROR_M, summary["final_base_xy"]
    assert summary["controller_errors"] == []
    assert summary["max_zmp_outside_support_m"] <= ZMP_OUTSIDE_TOLERANCE_M


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_makes_the_commanded_steps_forward(robot):
    """12 s of command at one nominal step (T_ds + T_ss) each: at least that many
    touchdowns, alternating feet, and the soles land where the base went (the last sole is
    within a step of the final base position)."""
    result = _walk(robot)
    steps = load_robot_config(robot).steps
    step_s = steps.nominal_double_support_s + steps.nominal_single_support_s
    commanded_s = result.summary["command"]["until_s"]
    assert result.summary["steps_completed"] >= int(commanded_s / step_s)
    landed = result.soles[2:]  # the two initial soles first, then every touchdown
    feet = [foot for _, foot in landed]
    assert all(a != b for a, b in zip(feet, feet[1:], strict=False)), feet
    final_x = result.summary["final_base_xy"][0]
    last_x = max(pose.x_m for pose, _ in landed[-2:])
    assert abs(last_x - final_x) < steps.box_x_m / 2
