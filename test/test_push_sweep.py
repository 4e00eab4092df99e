"""The humanoid push sweep (humanoid/sweep.py): the single supports and push instants read
from a walk's series, the survival criterion, input errors, and one short real bisection on
JVRC-1 through the sweep and its JSON form."""

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.humanoid.simulate import run_simulation
from closedloop_walking.humanoid.sweep import (
    PUSH_DURATION_S,
    STANDING_PUSH_S,
    PushSweepSetup,
    push_instants,
    sim_push,
    single_supports,
    survived,
    sweep,
)
from closedloop_walking.push_phases import PushInstant


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("jvrc1")


def _walk_series(n_ticks=160):
    """Single supports at ticks 10-19, 30-39, ..., 110-119 (δ = 5 ms, a row's time is its
    tick's): the ZMP lies right of the CoM in the odd ones (left foot swinging), left of it
    in the even ones."""
    support = np.full(n_ticks, 2)
    zmp = np.zeros((n_ticks, 2))
    for i, start in enumerate(range(10, 120, 20)):
        support[start : start + 10] = 1
        zmp[start : start + 10, 1] = -0.09 if i % 2 == 0 else 0.09
    return {"t_s": 0.005 * np.arange(n_ticks), "support": support,
            "com_xy_m": np.zeros((n_ticks, 2)), "zmp_xy_m": zmp}  # fmt: skip


def test_single_supports_and_their_swing_feet_from_the_series():
    supports = single_supports(_walk_series())
    assert [s.start_s for s in supports] == pytest.approx([0.05 + 0.1 * i for i in range(6)])
    assert [s.end_s for s in supports] == pytest.approx([0.1 + 0.1 * i for i in range(6)])
    assert [s.swing_foot for s in supports] == [Foot.LEFT, Foot.RIGHT] * 3


def test_push_instants_cover_the_cycle_from_the_third_single_support(robot):
    """Middles of the third (0.275 s) and fifth (0.475 s) single supports; four phases 50 ms
    apart; the push towards the swing foot, or the next to lift off in a double support."""
    setup = PushSweepSetup(robot, phases=4)
    lateral = push_instants(setup, _walk_series(), "lateral-swing")
    assert [t.phase for t in lateral] == [0.0, 0.25, 0.5, 0.75]
    assert [t.start_s for t in lateral] == pytest.approx([0.275, 0.325, 0.375, 0.425])
    # 0.275: third single support (left swings); 0.325: the double support before the
    # fourth (right swings next); 0.375: fourth; 0.425: before the fifth (left)
    assert [t.direction_xy for t in lateral] == [(0, 1), (0, -1), (0, -1), (0, 1)]
    stance = push_instants(setup, _walk_series(), "lateral-stance")
    assert [t.direction_xy for t in stance] == [(0, -1), (0, 1), (0, 1), (0, -1)]
    assert {t.direction_xy for t in push_instants(setup, _walk_series(), "forward")} == {(1, 0)}
    with pytest.raises(InvalidInputError, match="fewer than the 5"):
        push_instants(setup, _walk_series(90), "forward")
    standing = push_instants(PushSweepSetup(robot, mode="standing"), {}, "backward")
    assert standing == [PushInstant(None, STANDING_PUSH_S, (-1.0, 0.0))]


def test_a_push_of_an_impulse_is_its_force_over_the_push_duration():
    push = sim_push(PushInstant(0.25, 3.1, (0.0, -1.0)), 12.0)
    assert (push.start_s, push.duration_s) == (3.1, PUSH_DURATION_S)
    assert push.force_n == pytest.approx((0.0, -120.0, 0.0))
    assert push.impulse_n_s == pytest.approx(12.0)


def test_survival_criteria(robot):
    walking, standing = PushSweepSetup(robot), PushSweepSetup(robot, mode="standing")
    ok = {"fell": False, "final_error_m": 0.2}
    assert survived(walking, ok) and survived(standing, ok)
    assert not survived(walking, ok | {"final_error_m": 0.6})
    assert survived(standing, ok | {"final_error_m": 0.6})  # standing: upright is enough
    assert not survived(standing, ok | {"fell": True})


@pytest.mark.parametrize(
    "kwargs, match",
    [({"mode": "running"}, "mode"), ({"phases": 0}, "phases"), ({"iterations": -1}, "iter"),
     ({"max_impulse_ns": 0.0}, "max_impulse")],
)  # fmt: skip
def test_bad_setups_are_refused(robot, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        PushSweepSetup(robot, **kwargs)


def test_a_direction_of_the_other_mode_is_refused_before_any_run(robot):
    with pytest.raises(InvalidInputError, match="standing"):
        sweep(PushSweepSetup(robot, mode="standing"), ("closed-loop",), ("lateral-swing",))


@pytest.mark.slow  # a MuJoCo or pendulum run: not in `make test-fast`
def test_a_short_real_bisection_on_jvrc1(robot):
    """Standing JVRC-1 pushed forward at 2 s (4 s runs), bisection over [0, 40] N s in two
    halvings (no scan from below, to keep it short), through the sweep: the result is a
    survived impulse above zero, the bracket's upper end a failed one, and re-running both
    gives the same outcomes."""
    setup = PushSweepSetup(robot, mode="standing", standing_duration_s=4.0, max_impulse_ns=40.0,
                           iterations=2, scan_step_ns=None)  # fmt: skip
    table = sweep(setup, ("closed-loop",), ("forward",))
    row = table["forward"]["closed-loop"]
    assert row["unpushed"]["fell"] is False and row["cycle_s"] is None
    (phase,) = row["per_phase"]
    assert phase["phase"] is None and phase["push_start_s"] == STANDING_PUSH_S
    assert len(phase["trials"]) == 4
    assert row["median_Ns"] == row["min_Ns"] == phase["impulse_Ns"]
    assert 0.0 < phase["impulse_Ns"] < phase["failed_Ns"] <= 40.0
    instant = PushInstant(None, STANDING_PUSH_S, (1.0, 0.0))
    for impulse, expected in ((phase["impulse_Ns"], True), (phase["failed_Ns"], False)):
        run = run_simulation(setup.spec("closed-loop", (sim_push(instant, impulse),)))
        assert survived(setup, run.summary) is expected, impulse
        assert run.summary["pushes"][0]["impulse_n_s"] == pytest.approx(impulse)


@pytest.mark.parametrize(
    "argv, message",
    [(["--direction", "up"], "direction 'up'"), (["--phases", "0"], "phases"),
     (["--jobs", "0"], "jobs"), (["--mode", "standing", "--direction", "lateral-swing"],
                                 "standing")],
)  # fmt: skip
def test_the_command_refuses_bad_arguments_before_running(tmp_path, capsys, argv, message):
    from closedloop_walking.cli import main

    out = tmp_path / "out"
    assert main(["push-sweep", "--scheme", "closed-loop", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_schemes_are_all_or_a_list_of_known_names(tmp_path, capsys):
    from closedloop_walking.cli import _schemes, main
    from closedloop_walking.core.schemes import SCHEMES

    assert _schemes("all") == SCHEMES
    assert _schemes("closed-loop, open-loop-stabilizer") == ("closed-loop", "open-loop-stabilizer")
    with pytest.raises(SystemExit) as exit_info:
        main(["push-sweep", "--scheme", "closed-loop,open-loop", "--out", str(tmp_path / "o")])
    assert exit_info.value.code == 2
    assert "unknown schemes ['open-loop']" in capsys.readouterr().err


def test_adaptation_is_the_controllers_default_and_can_be_switched_off(robot):
    assert PushSweepSetup(robot).spec("closed-loop").options.adapt
    assert not PushSweepSetup(robot, adapt=False).spec("closed-loop").options.adapt
