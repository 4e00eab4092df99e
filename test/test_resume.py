"""A whole-body controller restarted mid-walk resumes on the plan in force, not "standing".

JVRC-1 walks in process at 0.2 m/s; at a tick in single support and one in double support a
second :class:`WalkingController` starts on the same sensor sample with ``resume`` on the
plan the first one executes (as a respawned ``wbc_node`` gets it from the pipeline). Checked
against the uninterrupted controller, the known answer: the estimate (its CoM and base),
the feet's states (which stands, which swings, and the swing's trajectory) and the first
joint command. The standing start (``reset``) on the same sample is the failure this
replaces: it puts the start frame under the robot, centimetres from the plan's frame.
"""

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.walking_controller import WalkingController
from sim_bridge.simulator import Simulator

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

ROBOT = load_robot_config("jvrc1")
COMMAND = VelocityCommand(0.2, 0.0, 0.0)
RESUME_AT_S = (2.33, 2.87, 3.13)
"""Single support (the left foot swinging since 2.3 s), later in it, then double support
(none an IS-MPC update, which may re-target the swing)."""


@pytest.fixture(scope="module")
def restarts():
    """Per resume time: (the uninterrupted controller's estimate, its feet, its command at
    that tick; the resumed controller, its estimate, its command; the standing start's
    estimate)."""
    sim = Simulator(ROBOT)
    obs = sim.reset()
    controller = WalkingController(ROBOT)
    mapping = SensorMap(sim.joint_names, controller.joint_names)
    controller.reset(mapping.sensors(sim.readings(obs)))
    found = {}
    for _ in range(round(max(RESUME_AT_S) / controller.period_s) + 1):
        sensors = mapping.sensors(sim.readings(obs))
        resume = [t for t in RESUME_AT_S if abs(sensors.t_s - t) < 1e-9]
        if resume:
            plan = controller.layer.plan
            resumed = WalkingController(ROBOT)
            estimate = resumed.resume(sensors, plan)
            standing = WalkingController(ROBOT)
            standing_estimate = standing.reset(sensors)
            feet = dict(controller.wbc._feet)
        out = controller.step(sensors, COMMAND)
        if resume:
            first = resumed.act(sensors, estimate, _pendulum(out))
            found[resume[0]] = (out, feet, resumed, estimate, first, standing_estimate, plan)
        obs = sim.step(mapping.command(obs.command_rad, out.joint_positions_rad))
    return found


def _pendulum(out):
    """The pendulum layer's answer the uninterrupted controller acted on (its plan, ZMP
    command and references), for the resumed one to act on too."""
    from closedloop_walking.core.walking_controller import FootReferences, PendulumCommand

    layer = out.layer
    feet = None if layer.feet is None else FootReferences.of(layer.feet)
    return PendulumCommand(layer.t_s, layer.plan, layer.zmp_command_xy_m, None, feet, layer.mode)


@pytest.mark.parametrize("t_s", RESUME_AT_S)
def test_the_resumed_estimate_is_the_uninterrupted_one(restarts, t_s):
    out, _, _, estimate, _, standing, _ = restarts[t_s]
    com_error = np.linalg.norm(estimate.com_m - out.estimate.com_m)
    base_error = np.linalg.norm(estimate.q[:3] - out.estimate.q[:3])
    standing_error = np.linalg.norm(standing.com_m[:2] - out.estimate.com_m[:2])
    print(f"t = {t_s} s: CoM {1e3 * com_error:.2f} mm, base {1e3 * base_error:.2f} mm; "
          f"standing start: CoM {1e3 * standing_error:.1f} mm")  # fmt: skip
    assert com_error < 0.01 and base_error < 0.01  # the plan's landed poses vs the estimate's
    assert standing_error > 0.1  # the standing start: a start frame under the robot


@pytest.mark.parametrize("t_s", RESUME_AT_S)
def test_the_resumed_feet_stand_and_swing_as_the_plan_says(restarts, t_s):
    _, feet, resumed, _, _, _, plan = restarts[t_s]
    contacts = {c.foot for c in plan.contacts_at(t_s)}
    assert resumed.wbc.support == contacts == {f for f, s in feet.items() if not hasattr(s, "step")}
    for foot, state in feet.items():
        if foot in contacts:
            continue
        mine = resumed.wbc._feet[foot]
        assert mine.step.lift_off_s == state.step.lift_off_s
        assert mine.trajectory.start_s == state.trajectory.start_s
        assert mine.trajectory.end_s == state.trajectory.end_s
        assert np.allclose(mine.trajectory.target_m[:2], state.trajectory.target_m[:2], atol=1e-9)
        # lifted from the plan's contact, where the estimate had the sole within millimetres
        assert np.allclose(mine.trajectory.start_m, state.trajectory.start_m, atol=0.003)


@pytest.mark.parametrize("t_s", RESUME_AT_S)
def test_the_first_resumed_command_is_close_to_the_uninterrupted_one(restarts, t_s):
    out, _, _, _, first, _, _ = restarts[t_s]
    assert first.error is None
    difference = np.abs(first.joint_positions_rad - out.joint_positions_rad).max()
    print(f"t = {t_s} s: largest joint command difference {difference:.4f} rad")
    # the resumed control robot starts at the measured joints, the other one at its own
    # commanded state: the servos' tracking error (about 0.02 rad) separates them
    assert difference < 0.05


def test_the_resume_times_cover_single_and_double_support(restarts):
    plans = {t: restarts[t][6] for t in RESUME_AT_S}
    assert [len(plans[t].contacts_at(t)) for t in RESUME_AT_S] == [1, 1, 2]
