"""tune-stabilizer (humanoid/tune.py): the coordinate search on score functions with a known
optimum, its budget, the tracking errors on series with known errors, the YAML block, input
errors, and one real evaluation budget of JVRC-1 through the command."""

import json
import math

import numpy as np
import pytest
import yaml

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.tune import (
    GAIN_GRID,
    SearchResult,
    TuneSetup,
    coordinate_search,
    grid_edges,
    tracking_errors,
    yaml_block,
)

START = {"dcm_prop_gain": 3.0, "dcm_integral_gain_per_s": 5.0, "dcm_deriv_gain_s": 0.0}


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("jvrc1")


def _known(g):
    """Optimum (4, 10, 0.02), on the grid; K_p and K_i coupled, a fall plateau below
    K_p = 2 (as a stabilizer too weak to walk)."""
    if g["dcm_prop_gain"] < 2.0:
        return 1000.0
    kp, ki, kd = (
        g["dcm_prop_gain"] - 4.0,
        (g["dcm_integral_gain_per_s"] - 10.0) / 5.0,
        (g["dcm_deriv_gain_s"] - 0.02) / 0.01,
    )
    return kp**2 + ki**2 + 0.5 * kp * ki + kd**2


def test_the_search_finds_the_known_optimum_and_never_repeats_an_evaluation():
    batches = []

    def score_many(candidates):
        batches.append(candidates)
        return [_known(g) for g in candidates]

    result = coordinate_search(score_many, GAIN_GRID, START, budget=100)
    assert result.best == {"dcm_prop_gain": 4.0, "dcm_integral_gain_per_s": 10.0,
                           "dcm_deriv_gain_s": 0.02}  # fmt: skip
    assert result.score == 0.0 and result.converged and result.passes == 2
    seen = [tuple(sorted(g.items())) for batch in batches for g in batch]
    assert len(seen) == len(set(seen)) == len(result.evaluations)
    assert batches[0] == [START]  # then one axis at a time: 5, 4 and 3 other grid values
    assert [len(b) for b in batches[1:4]] == [5, 4, 3]
    assert result.evaluations[0] == (START, _known(START))


def test_the_budget_bounds_the_evaluations_and_an_unfinished_search_is_not_converged():
    result = coordinate_search(lambda cs: [_known(g) for g in cs], GAIN_GRID, START, budget=4)
    assert len(result.evaluations) == 4 and not result.converged
    # nearest grid values first: K_p 2 and 4 around 3, then 1.5
    assert [g["dcm_prop_gain"] for g, _ in result.evaluations[1:]] == [2.0, 4.0, 1.5]
    assert result.best["dcm_prop_gain"] == 4.0
    assert result.score == min(s for _, s in result.evaluations)


def test_a_start_at_the_optimum_stays_there():
    best = {"dcm_prop_gain": 4.0, "dcm_integral_gain_per_s": 10.0, "dcm_deriv_gain_s": 0.02}
    result = coordinate_search(lambda cs: [_known(g) for g in cs], GAIN_GRID, best, budget=50)
    assert result.best == best and result.converged and result.passes == 1
    assert len(result.evaluations) == 1 + 5 + 4 + 3


@pytest.mark.parametrize(
    "kwargs",
    [{"budget": 0}, {"max_passes": 0}, {"start": {"dcm_prop_gain": 3.0}},
     {"grid": GAIN_GRID | {"dcm_deriv_gain_s": ()}}],
)  # fmt: skip
def test_bad_searches_are_refused(kwargs):
    arguments = {"grid": GAIN_GRID, "start": START, "budget": 10} | kwargs
    with pytest.raises(InvalidInputError, match="search"):
        coordinate_search(lambda cs: [0.0] * len(cs), **arguments)


def test_tracking_errors_of_series_with_known_errors(robot):
    """A CoM reference moving at 0.1 m/s, restarted 3 mm further at each MPC update (every
    10th tick): the DCM reference is c_r + 0.1/ω; a measured DCM 4 mm and a ZMP 3 mm off
    their references give those RMS errors, restarts and unloaded rows (NaN) left out."""
    n, period, omega = 400, robot.force_control.wbc_period_s, robot.omega_per_s
    t = period * np.arange(n)
    com = np.zeros((n, 3))
    com[:, 0] = 0.1 * t + 0.003 * (np.arange(n) // 10)  # a jump at every update
    dcm = com[:, :2] + np.array([0.1 / omega, 0.004])
    zmp_command = np.zeros((n, 2))
    zmp = zmp_command + np.array([0.0, -0.003])
    zmp[50:60] = np.nan  # no sole loaded
    series = {"com_reference_m": com, "dcm_xy_m": dcm, "zmp_xy_m": zmp,
              "zmp_command_xy_m": zmp_command}  # fmt: skip
    errors = tracking_errors(series, robot)
    assert errors["dcm_rms_m"] == pytest.approx(0.004, rel=1e-9)
    assert errors["zmp_rms_m"] == pytest.approx(0.003, rel=1e-9)
    dcm_off = series | {"dcm_xy_m": dcm + np.array([0.0, 0.003])}
    assert tracking_errors(dcm_off, robot)["dcm_rms_m"] == pytest.approx(0.007, rel=1e-9)
    unloaded = series | {"zmp_xy_m": np.full((n, 2), np.nan)}
    assert math.isinf(tracking_errors(unloaded, robot)["zmp_rms_m"])


def test_the_yaml_block_pastes_into_a_robot_file(robot):
    result = SearchResult({**START, "dcm_prop_gain": 4.0}, 0.02, (), 2, True)
    command = "closedloop-walking tune-stabilizer --robot jvrc1"
    block = yaml_block(result, robot, {"command": command, "date": "X"})
    assert block.splitlines()[0] == f"    # command: {command}"
    gains = yaml.safe_load(block)["stabilizer"]
    assert gains == {"dcm_prop_gain": 4.0, "dcm_integral_gain_per_s": 5.0,
                     "dcm_deriv_gain_s": 0.0, "integral_leak_per_s": 0.5}  # fmt: skip
    assert all(line.startswith("    ") for line in block.splitlines())


@pytest.mark.parametrize(
    "kwargs",
    [{"scheme": "closed-loop"}, {"push_direction": "left"}, {"push_phase": 1.0},
     {"push_impulse_ns": -1.0}, {"duration_s": 3.0}],
)  # fmt: skip
def test_bad_setups_are_refused(robot, kwargs):
    with pytest.raises(InvalidInputError):
        TuneSetup(robot, **kwargs)


@pytest.mark.slow  # a MuJoCo or pendulum run: not in `make test-fast`
def test_a_real_budget_of_two_evaluations_through_the_command(tmp_path):
    """JVRC-1, DCM stabilizer, 8 s walks, budget 2: the YAML's gains then K_p 2 (its nearest
    grid neighbour). Each evaluation walked the nominal run (or its score says it did not);
    tune.json holds both, stabilizer.yaml the best with its provenance."""
    from closedloop_walking.cli import main

    argv = ["tune-stabilizer", "--robot", "jvrc1", "--scheme", "dcm-closed-loop-stabilizer",
            "--duration", "8", "--budget", "2", "--jobs", "1", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    result = json.loads((tmp_path / "tune.json").read_text())
    evaluations = result["evaluations"]
    assert [e["gains"]["dcm_prop_gain"] for e in evaluations] == [3.0, 2.0]
    for e in evaluations:
        walked = e["nominal"]["walked"]
        assert (e["score"] < 1000.0) == walked
        assert (e["pushed"] is not None) == walked
    assert result["best"]["score"] == min(e["score"] for e in evaluations)
    assert result["converged"] is False
    block = (tmp_path / "stabilizer.yaml").read_text()
    assert "tune-stabilizer" in block and "score" in block
    assert (
        yaml.safe_load(block)["stabilizer"]["dcm_prop_gain"]
        == result["best"]["gains"]["dcm_prop_gain"]
    )


def test_the_command_refuses_a_scheme_without_stabilizer(tmp_path, capsys):
    from closedloop_walking.cli import main

    out = tmp_path / "out"
    assert main(["tune-stabilizer", "--scheme", "closed-loop", "--out", str(out)]) == 2
    assert "no stabilizer" in capsys.readouterr().err
    assert not out.exists()


def test_gains_at_the_edge_of_their_grid_are_named():
    assert grid_edges(START) == ["dcm_deriv_gain_s"]  # K_d = 0 is its grid's lowest
    inside = START | {"dcm_deriv_gain_s": 0.02}
    assert grid_edges(inside) == []
    assert grid_edges(inside | {"dcm_prop_gain": 8.0}) == ["dcm_prop_gain"]
