"""The cadence sweep (humanoid/cadence.py): the ladder, the scaled steps and their bounds, the
spec of a rung, the table and the common rung on made-up ladders, input errors, and one
real two-rung ladder of JVRC-1 through the command."""

import json

import pytest

from closedloop_walking.core.config import ConfigError, load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.cadence import (
    CadenceSetup,
    Rung,
    cadence_table,
    last_common_rung,
    scaled_steps,
    sweep_cadence,
)


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("jvrc1")


def test_the_ladder_is_geometric_down_to_a_double_support_of_one_mpc_period(robot):
    """JVRC-1: double support 0.2 s, Δt 0.05 s, so the floor is 0.25 and 0.9^13 = 0.254
    the last rung (0.9^14 = 0.229 would make the double support 46 ms < Δt)."""
    assert robot.steps.nominal_double_support_s == 0.2 and robot.mpc.dt_s == 0.05
    factors = CadenceSetup(robot).factors()
    assert factors == pytest.approx([0.9**k for k in range(14)])
    assert factors[-1] * 0.2 >= 0.05 > 0.9 * factors[-1] * 0.2
    assert CadenceSetup(robot, min_factor=0.5).factors() == pytest.approx(
        [0.9**k for k in range(7)]  # 0.9^6 = 0.531 >= 0.5 > 0.9^7
    )
    assert CadenceSetup(robot, ratio=0.5).factors() == pytest.approx([1.0, 0.5, 0.25])
    assert CadenceSetup(robot, min_factor=1.0).factors() == (1.0,)
    refined = CadenceSetup(robot, start_factor=0.43, ratio=0.97, min_factor=0.34).factors()
    assert refined == pytest.approx([0.43 * 0.97**k for k in range(8)])  # 0.3334 < 0.34


def test_scaled_steps_keep_the_double_support_share_and_admit_the_nominal_steps(robot):
    steps = robot.steps
    half = scaled_steps(steps, 0.5)
    assert (half.nominal_double_support_s, half.nominal_single_support_s) == pytest.approx(
        (0.1, 0.35)
    )
    assert half.nominal_step_s == pytest.approx(0.5 * steps.nominal_step_s)
    # (48)'s minima lowered only where needed: 0.1 s double support was already allowed
    assert half.double_support_min_s == steps.double_support_min_s == 0.1
    assert half.single_support_min_s == pytest.approx(0.3)
    assert half.step_min_s == pytest.approx(0.4)
    quarter = scaled_steps(steps, 0.254)
    assert quarter.single_support_min_s == pytest.approx(0.254 * 0.7)
    assert quarter.step_min_s == pytest.approx(0.254 * 0.9)
    assert quarter.double_support_max_s == steps.double_support_max_s  # maxima unchanged
    with pytest.raises(ConfigError):  # the scaled plan is validated like a robot file
        scaled_steps(steps, 0.0)


def test_a_rungs_walk_is_flat_unadapted_and_commanded_throughout(robot):
    spec = CadenceSetup(robot, vx_mps=0.2, duration_s=8.0).spec("closed-loop", 0.5)
    assert spec.robot.steps.nominal_step_s == pytest.approx(0.45)
    assert spec.robot.stabilizer == robot.stabilizer and spec.robot.name == robot.name
    assert (spec.options.adapt, spec.options.recovery) == (False, False)
    assert spec.terrain.kind == "flat" and spec.pushes == ()
    assert spec.command_end_s == 8.0 and spec.vx_mps == 0.2


@pytest.mark.parametrize(
    "kwargs",
    [{"ratio": 1.0}, {"ratio": 0.0}, {"min_factor": 0.0}, {"min_factor": 1.5},
     {"start_factor": 0.0}, {"start_factor": 1.2}, {"duration_s": 0.0}],
)  # fmt: skip
def test_bad_setups_are_refused(robot, kwargs):
    with pytest.raises(InvalidInputError):
        CadenceSetup(robot, **kwargs)


def test_an_unknown_scheme_is_refused_before_any_run(robot):
    with pytest.raises(InvalidInputError, match="scheme"):
        sweep_cadence(CadenceSetup(robot), ("open-loop",))


def _rung(factor, walked, fell=None):
    return Rung(factor, 0.2 * factor, 0.7 * factor, walked, not walked if fell is None else fell,
                10.0 if walked else 3.0, 0.1, 1.0, 10, {"t_s": []} if walked else None)  # fmt: skip


def test_the_table_and_the_last_rung_every_scheme_walks():
    ladders = {
        "a": [_rung(1.0, True), _rung(0.9, True), _rung(0.81, True), _rung(0.729, False)],
        "b": [_rung(1.0, True), _rung(0.9, False, fell=False)],
        "c": [_rung(1.0, True), _rung(0.9, True), _rung(0.81, True)],  # reached the floor
    }
    table = cadence_table(ladders)
    assert table["a"]["shortest_step_s"] == pytest.approx(0.81 * 0.9)
    assert table["a"]["failed_step_s"] == pytest.approx(0.729 * 0.9)
    assert table["b"]["shortest_step_s"] == pytest.approx(0.9)
    assert table["c"]["failed_step_s"] is None
    assert [r["walked"] for r in table["a"]["ladder"]] == [True, True, True, False]
    assert table["a"]["ladder"][1]["step_s"] == pytest.approx(0.81)
    assert "series" not in table["a"]["ladder"][0]
    json.dumps(table)  # JSON-ready
    common = last_common_rung(ladders)
    assert {s: r.factor for s, r in common.items()} == {"a": 1.0, "b": 1.0, "c": 1.0}
    assert last_common_rung({k: ladders[k] for k in ("a", "c")})["a"].factor == 0.81
    fell_at_once = ladders | {"b": [_rung(1.0, False)]}
    assert cadence_table(fell_at_once)["b"]["shortest_step_s"] is None
    assert last_common_rung(fell_at_once) is None


@pytest.mark.slow  # a MuJoCo or pendulum run: not in `make test-fast`
def test_two_real_rungs_through_the_command(robot, tmp_path):
    """JVRC-1, closed loop, 6 s walks: the nominal steps (0.9 s) and 0.9x (0.81 s), both
    walked (the floor set at 0.9): cadence.json and the Fig. 11-style plot."""
    from closedloop_walking.cli import main

    argv = ["cadence-sweep", "--robot", "jvrc1", "--scheme", "closed-loop", "--duration", "6",
            "--min-factor", "0.9", "--jobs", "1", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    table = json.loads((tmp_path / "cadence.json").read_text())
    row = table["closed-loop"]
    assert [r["step_s"] for r in row["ladder"]] == pytest.approx([0.9, 0.81])
    assert all(r["walked"] and not r["fell"] for r in row["ladder"])
    assert row["shortest_step_s"] == pytest.approx(0.81) and row["failed_step_s"] is None
    assert all(r["steps_completed"] >= 4 for r in row["ladder"])
    assert (tmp_path / "cadence_dcm_zmp.png").stat().st_size > 10_000


def test_the_command_refuses_bad_arguments(tmp_path, capsys):
    from closedloop_walking.cli import main

    out = tmp_path / "out"
    assert main(["cadence-sweep", "--ratio", "1.2", "--out", str(out)]) == 2
    assert "ratio" in capsys.readouterr().err
    assert main(["cadence-sweep", "--jobs", "0", "--out", str(out)]) == 2
    assert "jobs" in capsys.readouterr().err
    assert not out.exists()
