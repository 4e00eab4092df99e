"""The pendulum push sweep over gait phases (pendulum/sweep.py): its push instants on the
plan, the default phase's equality with the middle of step 3's single support, input
errors, and one tiny real sweep through the command."""

import json

import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.pendulum.sweep import SweepSetup, single_supports
from closedloop_walking.push_phases import phase_fractions


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("jvrc1")


def test_the_default_phase_is_the_middle_of_step_3s_single_support(robot):
    """φ = 0.5 of the cycle that starts in the middle of the third single support (step
    2's) is the middle of step 3's; lateral-swing points to the foot that swings there."""
    for direction in ("lateral-swing", "lateral-stance", "forward"):
        setup = SweepSetup(robot, direction=direction)
        push = setup.spec("closed-loop", 12.0).pushes[0]
        step = setup.base("closed-loop").plan().steps[3]
        assert push.start_s == pytest.approx(0.5 * (step.t_ds_s + step.t_s_s), abs=1e-12)
        towards_swing = 1.0 if step.foot.other is Foot.LEFT else -1.0
        expected = {"lateral-swing": (0.0, 120.0 * towards_swing),
                    "lateral-stance": (0.0, -120.0 * towards_swing),
                    "forward": (120.0, 0.0)}[direction]  # fmt: skip
        assert (push.force_x_n, push.force_y_n) == pytest.approx(expected)
        assert push.duration_s == 0.1


def test_eight_phases_cover_two_steps_of_the_plan(robot):
    """JVRC-1's nominal step is 0.9 s: eight phases 0.225 s apart from the middle of the
    third single support; the lateral push alternates side with the swing foot."""
    plan = SweepSetup(robot).base("closed-loop").plan()
    supports = single_supports(plan)
    assert [s.swing_foot for s in supports[:4]] == [s.foot.other for s in plan.steps[:4]]
    middle = 0.5 * (plan.steps[2].t_ds_s + plan.steps[2].t_s_s)
    pushes = [SweepSetup(robot, phase=p).push(plan, 1.0) for p in phase_fractions(8)]
    assert [p.start_s for p in pushes] == pytest.approx(
        [middle + 0.225 * k for k in range(8)], abs=5e-4
    )
    sides = [p.force_y_n > 0.0 for p in pushes]
    assert sides[0] != sides[4]  # half a cycle later the other foot swings
    assert all(p.force_x_n == 0.0 for p in pushes)


@pytest.mark.parametrize("kwargs", [{"direction": "lateral"}, {"direction": "left"},
                                    {"phase": 1.0}, {"phase": -0.1}])  # fmt: skip
def test_bad_setups_are_refused(robot, kwargs):
    with pytest.raises(InvalidInputError):
        SweepSetup(robot, **kwargs)


def test_the_command_refuses_a_bad_direction(tmp_path, capsys):
    from closedloop_walking.cli import main

    out = tmp_path / "out"
    assert main(["lipm-sweep", "--direction", "forward,up", "--out", str(out)]) == 2
    assert "direction 'up'" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow  # a MuJoCo or pendulum run: not in `make test-fast`
def test_a_tiny_real_sweep_through_the_command(tmp_path):
    """Two phases of a forward push on the JVRC-1 pendulum (no halving: the unpushed walk
    and 40 N s, far above the 27 N s it survives at φ = 0.5 without adaptation): sweep.json
    in the form {direction: {scheme: {median_Ns, min_Ns, per_phase}}}, and the plot."""
    from closedloop_walking.cli import main

    argv = ["lipm-sweep", "--robot", "jvrc1", "--scheme", "closed-loop", "--direction",
            "forward", "--phases", "2", "--iterations", "0", "--max-impulse", "40",
            "--scan-step", "0", "--jobs", "1", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    table = json.loads((tmp_path / "sweep.json").read_text())
    row = table["forward"]["closed-loop"]
    assert set(row) == {"median_Ns", "min_Ns", "per_phase"}
    assert [p["phase"] for p in row["per_phase"]] == [0.0, 0.5]
    for phase in row["per_phase"]:
        assert phase["trials"] == [{"impulse_Ns": 0.0, "survived": True},
                                   {"impulse_Ns": 40.0, "survived": False}]  # fmt: skip
    assert (tmp_path / "sweep.png").stat().st_size > 10_000
