"""Each packaged humanoid stands 5 s under PD in half-sitting (issue 4, "Done when").

ΣFz from the F/T sensors equals m·g within 1 %, the base tilts less than 2°, and the CoP of
each F/T sensor equals the CoP of MuJoCo's own contact forces within 1 mm; no MuJoCo warning.
"""

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from sim_bridge.robot_builder import FEET
from sim_bridge.sim_check import run_sim_check, tilt_deg
from sim_bridge.simulator import Simulator

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

ROBOTS = ("jvrc1", "talos", "g1", "h1")


@pytest.fixture(scope="module", params=ROBOTS)
def standing(request):
    sim = Simulator(load_robot_config(request.param))
    return sim, run_sim_check(sim, duration_s=5.0)


def test_vertical_force_is_the_weight(standing):
    sim, result = standing
    assert result["sum_fz_N"] == pytest.approx(result["expected_fz_N"], rel=0.01)
    assert result["mass_kg"] == pytest.approx(float(sim.model.body_mass.sum()))


def test_base_stays_upright(standing):
    _, result = standing
    assert result["tilt_deg"] < 2.0


def test_cop_of_the_sensors_is_the_cop_of_the_contacts(standing):
    _, result = standing
    assert result["cop_error_mm"] < 1.0


def test_no_mujoco_warning(standing):
    sim, result = standing
    assert result["warnings"] == {}
    assert all(w.number == 0 for w in sim.data.warning)


def test_both_soles_carry_the_robot_level_on_the_ground(standing):
    sim, _ = standing
    observation = sim.observe()
    weight = sim.mass_kg * float(np.linalg.norm(sim.model.opt.gravity))
    for foot in observation.feet:
        assert foot.in_contact
        assert 0.2 * weight < foot.force_n[2] < 0.8 * weight  # both feet share the load
        assert tilt_deg(foot.sole_quat_wxyz) < 2.0
        assert abs(foot.sole_position_m[2]) < 0.005  # rigid floor: millimetre penetration
    assert observation.imu.linear_acceleration_mps2 @ observation.imu.linear_acceleration_mps2 == (
        pytest.approx(9.81**2, rel=0.01)
    )  # at rest the accelerometer reads g


def test_sole_frame_matches_the_yaml_rectangle(standing):
    sim, _ = standing
    feet = sim.robot.feet
    for index, _ in enumerate(FEET):
        half = sim.model.geom_size[sim.built.sole_geom_ids[index]]
        assert 2 * half[:2] == pytest.approx([feet.sole_length_m, feet.sole_width_m])


def test_sim_check_command_writes_its_json(tmp_path):
    import json

    from closedloop_walking.cli import main

    assert main(["sim-check", "--robot", "g1", "--duration", "1", "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "sim_check.json").read_text())
    for key in ("mass_kg", "sum_fz_N", "tilt_deg", "cop_error_mm", "physics_steps_per_s"):
        assert isinstance(result[key], float)
    assert result["warnings"] == {}
    assert result["sum_fz_N"] == pytest.approx(result["mass_kg"] * 9.81, rel=0.01)


def test_sim_check_refuses_a_missing_robot_file(tmp_path, capsys):
    from closedloop_walking.cli import main

    missing = str(tmp_path / "absent.urdf")
    assert main(["sim-check", "--robot-file", missing, "--out", str(tmp_path)]) == 2
    assert "--robot-file: file not found" in capsys.readouterr().err
