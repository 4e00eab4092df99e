"""The pendulum layer's modes (core/walking.py) on the pendulum plant."""

import itertools

import numpy as np

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode
from closedloop_walking.pendulum.plant import Push


def runs(modes: np.ndarray) -> list[str]:
    """The sequence of modes with repeats collapsed."""
    return [mode for mode, _ in itertools.groupby(modes.tolist())]


def test_start_walk_stop_and_stand_on_command():
    """Velocity command 0.2 m/s from t = 0 until 5 s, then zero: standing until the first
    step, walking, stopping while the planner closes the gait, standing at the end; the
    robot moved forward and stopped."""
    robot = load_robot_config("jvrc1")
    episode = run_episode(EpisodeSpec(robot=robot, vx_mps=0.2, duration_s=10.0, planner=True,
                                      stop_s=5.0))  # fmt: skip
    modes, t = episode.series["mode"], episode.series["t_s"]
    assert not episode.summary["fell"]
    assert runs(modes) == ["standing", "walking", "stopping", "standing"]
    assert t[modes == "stopping"][0] >= 5.0 - 1e-9  # stops only once the command is zero
    assert t[modes == "walking"][-1] < 5.0
    assert episode.series["com_xy_m"][-1, 0] > 0.5
    still = episode.series["com_xy_m"][t > 9.0]
    assert np.ptp(still[:, 0]) < 0.005  # at rest


def test_a_push_while_standing_switches_to_recovery_then_back_to_standing():
    """20 N s forward while standing (as in test_step_recovery): standing, recovery
    steps, standing again; without the push the mode never leaves standing."""
    robot = load_robot_config("jvrc1")
    push = (Push(start_s=1.0, duration_s=0.1, force_x_n=200.0, force_y_n=0.0),)
    pushed = run_episode(EpisodeSpec(robot=robot, duration_s=6.0, pushes=push, recovery=True))
    modes, t = pushed.series["mode"], pushed.series["t_s"]
    assert runs(modes) == ["standing", "recovery", "standing"]
    assert t[modes == "recovery"][0] >= 1.0
    calm = run_episode(EpisodeSpec(robot=robot, duration_s=3.0, recovery=True))
    assert runs(calm.series["mode"]) == ["standing"]


def test_a_fixed_plan_walks_then_stands():
    robot = load_robot_config("jvrc1")
    episode = run_episode(EpisodeSpec(robot=robot, vx_mps=0.15, duration_s=8.0))
    assert runs(episode.series["mode"]) == ["standing", "walking", "standing"]
