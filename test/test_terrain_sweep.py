"""The humanoid terrain sweep (humanoid/terrain_sweep.py): the walking criteria, the table,
its input checks, and one short real sweep of JVRC-1 in two processes."""

import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.simulate import run_simulation
from closedloop_walking.humanoid.terrain_sweep import (
    TerrainRun,
    TerrainSweepSetup,
    sweep_table,
    sweep_terrain,
)

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`


@pytest.fixture(scope="module")
def robot():
    return load_robot_config("jvrc1")


def test_walked_needs_all_three_criteria(robot):
    setup = TerrainSweepSetup(robot)
    good = {"fell": False, "max_base_tilt_deg": 2.0, "final_error_m": 0.1}
    assert setup.walked(good)
    for key, value in (("fell", True), ("max_base_tilt_deg", 10.0), ("final_error_m", 0.3)):
        assert not setup.walked({**good, key: value}), key


def test_table_counts_per_height():
    def run(h, seed, fell, walked, t=20.0):
        return TerrainRun(h, seed, fell, t, 0.1, 1.0, walked)

    runs = [run(0.01, 0, False, True), run(0.01, 1, True, False, 8.0),
            run(0.01, 2, False, False), run(0.03, 0, True, False, 5.0),
            run(0.03, 1, True, False, 7.0)]  # fmt: skip
    table = sweep_table(runs)
    assert list(table) == ["0.01", "0.03"]
    low = table["0.01"]
    assert (low["seeds"], low["walked"], low["not_fallen"]) == (3, 1, 2)
    assert table["0.01"]["mean_fall_time_s"] == 8.0
    assert (table["0.03"]["walked"], table["0.03"]["not_fallen"]) == (0, 0)
    assert table["0.03"]["mean_fall_time_s"] == pytest.approx(6.0)
    assert [r["seed"] for r in table["0.03"]["runs"]] == [0, 1]


@pytest.mark.parametrize(
    "kwargs",
    [{"heights_m": ()}, {"seeds": ()}, {"heights_m": (0.5,)}, {"heights_m": (0.0,)},
     {"scheme": "open-loop"}, {"duration_s": 3.0}],
)  # fmt: skip
def test_bad_setups_are_refused(robot, kwargs):
    with pytest.raises(InvalidInputError):
        TerrainSweepSetup(robot, **kwargs)


def test_jobs_must_be_positive(robot):
    with pytest.raises(InvalidInputError, match="jobs"):
        sweep_terrain(TerrainSweepSetup(robot, heights_m=(0.01,), seeds=(0,)), jobs=0)


def test_a_short_real_sweep_in_two_processes(robot):
    """0.5 cm and 3 cm floors of seed 7, 8 s walks, in two worker processes: each run's
    outcome is the one of the same floor simulated here (the height and the seed reach the
    worker), in (height, seed) order. Across processes the last bits may differ (measured:
    final errors 4e-13 m apart over 8 s), hence the tolerance."""
    setup = TerrainSweepSetup(robot, heights_m=(0.005, 0.03), seeds=(7,), duration_s=8.0)
    runs = sweep_terrain(setup, jobs=2)
    assert [(r.height_m, r.seed) for r in runs] == [(0.005, 7), (0.03, 7)]
    for run in runs:
        summary = run_simulation(setup.spec(run.height_m, run.seed)).summary
        assert run.fell == summary["fell"]
        assert run.duration_s == summary["duration_s"]
        assert run.final_error_m == pytest.approx(summary["final_error_m"], abs=1e-6)
        assert run.max_base_tilt_deg == pytest.approx(summary["max_base_tilt_deg"], abs=1e-6)
        assert run.walked == setup.walked(summary)
    assert abs(runs[0].final_error_m - runs[1].final_error_m) > 1e-3  # two different floors


def test_the_command_writes_its_table_and_plot(tmp_path, capsys):
    """``terrain-sweep`` on one 0.5 cm floor for 5 s (in this process): the robot starts
    walking over it without falling, and the table and the plot are written."""
    import json

    from closedloop_walking.cli import main

    argv = ["terrain-sweep", "--heights", "0.005", "--seeds", "1", "--duration", "5",
            "--jobs", "1", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    table = json.loads((tmp_path / "terrain_sweep.json").read_text())
    assert (table["0.005"]["seeds"], table["0.005"]["walked"]) == (1, 1)
    assert (tmp_path / "terrain_sweep.png").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


def test_the_command_refuses_malformed_heights(tmp_path, capsys):
    from closedloop_walking.cli import main

    out = tmp_path / "out"
    assert main(["terrain-sweep", "--heights", "0.01,high", "--out", str(out)]) == 2
    assert "--heights" in capsys.readouterr().err
    assert not out.exists()
