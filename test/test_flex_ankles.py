"""Flexible ankles (issue 13, item 3): the bush of ``model.ankle_compliance`` against closed
forms, rigid ankles unchanged without it, and JVRC-1 with it (``jvrc1_flex``) standing,
walking and identifying a Table I-range λ (Sec. VII-A).

The bush joints of a foot are ``sim_<foot>_bush_{vertical,roll,pitch}``
(:data:`sim_bridge.robot_builder.BUSH_JOINTS`): slide [m] and hinges [rad] pivoting at the
sole centre, between the F/T sensor and the sole plate.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from test_humanoid import assert_walk, runs

from closedloop_walking.core.config import GRAVITY_MPS2, load_robot_config
from closedloop_walking.core.robot_description import resolve_model_file
from closedloop_walking.humanoid.identify import (
    VIBRATION_LIMIT_M,
    agrees,
    fit_record,
    record_step_in_place,
)
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from sim_bridge.disturbances import Push
from sim_bridge.robot_builder import (
    BUSH_JOINTS,
    FEET,
    ModelBuildError,
    add_compliant_plate,
    build_robot,
    compliance_joint_values,
)
from sim_bridge.sim_check import run_sim_check
from sim_bridge.simulator import Simulator
from sim_bridge.terrain import Terrain

PLATE_SIZE_M = (0.25, 0.10, 0.01)  # length (x), width (y), thickness (z) of the test plate
ANKLE_MASS_KG = 2.0


@pytest.fixture(scope="module")
def flex():
    return load_robot_config("jvrc1_flex")


def compliance_of(flex, **changes):
    return dataclasses.replace(flex.model.ankle_compliance, **changes)


def plate_on_fixed_ankle(compliance, physics_dt_s: float = 1e-4):
    """A world-fixed ankle body, the builder's bush and a box plate of PLATE_SIZE_M and the
    compliance's plate mass, no gravity, no contact: (model, data, bush qpos addresses by
    kind, plate body id)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = physics_dt_s
    spec.option.gravity = [0.0, 0.0, 0.0]
    ankle = spec.worldbody.add_body(name="ankle", mass=ANKLE_MASS_KG, inertia=[0.01] * 3)
    sensor = ankle.add_body(name="sensor")
    plate = add_compliant_plate(sensor, ankle, compliance, "left", Path("test"))
    half = [0.5 * side for side in PLATE_SIZE_M]
    plate.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=[0.0, 0.0, half[2]],
                   mass=compliance.plate_mass_kg, contype=0, conaffinity=0)  # fmt: skip
    model = spec.compile()
    addresses = {kind: int(model.jnt_qposadr[model.joint(f"sim_left_bush_{kind}").id])
                 for _, kind, _ in BUSH_JOINTS}  # fmt: skip
    return model, mujoco.MjData(model), addresses, model.body("sim_left_sole").id


def box_inertia_about_pivot(mass_kg: float, kind: str) -> float:
    """[kg m²] of the test plate about the hinge axis through its bottom-face centre (box
    about its centre, shifted by half the thickness); [kg] for the vertical slide."""
    length, width, thickness = PLATE_SIZE_M
    if kind == "vertical":
        return mass_kg
    side = length if kind == "pitch" else width  # pitch turns about y: the length swings
    return mass_kg * (side**2 + thickness**2) / 12.0 + mass_kg * (0.5 * thickness) ** 2


@pytest.mark.parametrize(("kind", "axis"), [("roll", 0), ("pitch", 1), ("vertical", 2)])
def test_a_static_load_deflects_the_bush_by_load_over_stiffness(flex, kind, axis):
    """A constant moment τ about the sole x (roll) or y (pitch) axis, or a force F along z,
    on the plate: the bush settles at τ / K (F / K_z), the other two joints at rest."""
    compliance = flex.model.ankle_compliance
    model, data, addresses, plate = plate_on_fixed_ankle(compliance, physics_dt_s=5e-4)
    load = 5.0 if kind != "vertical" else 300.0  # [N m] or [N]
    data.xfrc_applied[plate, axis if kind == "vertical" else 3 + axis] = load
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    stiffness, _, _ = compliance_joint_values(compliance, kind)
    assert data.qpos[addresses[kind]] == pytest.approx(load / stiffness, rel=1e-4)
    for other, address in addresses.items():
        if other != kind:
            assert abs(data.qpos[address]) < 1e-6 * abs(load / stiffness), other


@pytest.mark.parametrize("kind", ["roll", "pitch", "vertical"])
def test_undamped_bush_oscillates_at_its_natural_frequency(flex, kind):
    """No damping, the plate released from a small deflection: period 2π √((I + a) / K), I
    the box plate's inertia about the hinge (its mass for the slide) and a the joint's
    armature, within 0.5 % (zero crossings at 0.1 ms steps)."""
    no_damping = {f"{kind}_damping_n_m_s_per_rad": 0.0 for kind in ("roll", "pitch")}
    undamped = compliance_of(flex, vertical_damping_n_s_per_m=0.0, **no_damping)
    model, data, addresses, _ = plate_on_fixed_ankle(undamped)
    stiffness, _, armature = compliance_joint_values(undamped, kind)
    inertia = box_inertia_about_pivot(undamped.plate_mass_kg, kind) + armature
    expected_s = 2.0 * math.pi * math.sqrt(inertia / stiffness)
    data.qpos[addresses[kind]] = 1e-3
    values = []
    for _ in range(round(5.0 * expected_s / model.opt.timestep)):
        mujoco.mj_step(model, data)
        values.append(data.qpos[addresses[kind]])
    values = np.array(values)
    rising = np.flatnonzero((values[:-1] < 0.0) & (values[1:] >= 0.0)) * model.opt.timestep
    assert len(rising) >= 4
    assert np.mean(np.diff(rising)) == pytest.approx(expected_s, rel=5e-3)


def compiled_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    names = (name for name in dir(model) if not name.startswith("_"))
    return {name: getattr(model, name) for name in names
            if isinstance(getattr(model, name), np.ndarray)}  # fmt: skip


def test_without_the_section_the_model_is_jvrc1s(flex):
    """jvrc1_flex with ``model.ankle_compliance`` removed builds jvrc1's model, array for
    array; with it, only the six bush joints are added (no servo on them) and the mass is
    the same."""
    rigid = load_robot_config("jvrc1")
    off = dataclasses.replace(flex, model=dataclasses.replace(flex.model, ankle_compliance=None))
    built = [build_robot(r, resolve_model_file(r.model), Terrain()) for r in (rigid, off, flex)]
    a, b = compiled_arrays(built[0].model), compiled_arrays(built[1].model)
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert np.array_equal(built[0].initial_qpos, built[1].initial_qpos)
    assert built[0].mass_below_sensors_kg == 0.0
    rigid_model, flex_model = built[0].model, built[2].model
    assert flex_model.nv == rigid_model.nv + 6 and flex_model.nu == rigid_model.nu
    assert built[2].joint_names == built[0].joint_names
    assert built[2].mass_kg == pytest.approx(built[0].mass_kg, abs=1e-9)
    plates_kg = 2 * flex.model.ankle_compliance.plate_mass_kg
    assert built[2].mass_below_sensors_kg == pytest.approx(plates_kg)


def test_a_plate_heavier_than_its_foot_is_refused(flex):
    heavy = dataclasses.replace(flex.model, ankle_compliance=compliance_of(flex, plate_mass_kg=5.0))
    robot = dataclasses.replace(flex, model=heavy)
    with pytest.raises(ModelBuildError, match=r"jvrc1.urdf: model.ankle_compliance.plate_mass_kg"):
        build_robot(robot, resolve_model_file(robot.model), Terrain())


@pytest.fixture(scope="module")
def standing_flex(flex):
    """6 s in half-sitting under PD, a constant 20 N forward and 15 N leftward push on the
    pelvis loading the bushes in roll and pitch: per tick, the bush joints and the
    measured wrenches of both feet."""
    sim = Simulator(flex)
    sim.schedule_push(Push("PELVIS_S", 0.0, 6.0, (20.0, 15.0, 0.0)))
    addresses = [[int(sim.model.jnt_qposadr[sim.model.joint(f"sim_{foot}_bush_{kind}").id])
                  for _, kind, _ in BUSH_JOINTS] for foot in FEET]  # fmt: skip
    bush, forces, torques = [], [], []
    for _ in range(round(6.0 / 0.005)):
        observation = sim.step()
        bush.append(sim.data.qpos[addresses].copy())
        forces.append([foot.force_n for foot in observation.feet])
        torques.append([foot.torque_nm for foot in observation.feet])
    return sim, np.array(bush), np.array(forces), np.array(torques)


def test_the_sensor_weighs_what_the_bush_carries(standing_flex, flex):
    """Averaged over the last 2 s (the robot rocks slowly on its bushes under plain PD): the
    F/T sensor, between ankle and bush, reads what the springs carry: K_z q_z = F_z and
    K q = τ about the sole centre (the pivot), per foot; together ΣF_z = (m − 2 m_plate) g
    (the plates hang below the sensors). Measured: within 0.011 N and 0.011 N m."""
    sim, bush, forces, torques = standing_flex
    compliance = flex.model.ankle_compliance
    last = slice(-round(2.0 / 0.005), None)
    stiffness = np.array([compliance_joint_values(compliance, kind)[0]
                          for _, kind, _ in BUSH_JOINTS])  # fmt: skip
    carried = stiffness * bush[last].mean(axis=0)  # (foot, [F_z, τ_x, τ_y])
    measured = np.stack([forces[last, :, 2], torques[last, :, 0], torques[last, :, 1]], axis=2)
    measured = measured.mean(axis=0)
    np.testing.assert_allclose(carried[:, 0], measured[:, 0], atol=0.2)
    np.testing.assert_allclose(carried[:, 1:], measured[:, 1:], atol=0.05)
    assert np.abs(measured[:, 1:]).min() > 1.0  # the push loads every hinge
    weight_above_n = (sim.mass_kg - 2 * compliance.plate_mass_kg) * GRAVITY_MPS2
    assert forces[last, :, 2].sum(axis=1).mean() == pytest.approx(weight_above_n, rel=1e-3)


def test_standing_sensor_reads_its_share_and_the_contacts_cop(flex):
    """sim-check on jvrc1_flex (5 s of PD standing): ΣF_z = (m − 2 m_plate) g within 0.5 %,
    the sensor CoP within 1.5 mm of the CoP of MuJoCo's contact forces (measured 0.85 mm:
    the plates' weight and tilt, below the sensor), no MuJoCo warning."""
    result = run_sim_check(Simulator(flex), duration_s=5.0)
    weight_above_n = (62.4 - 2 * flex.model.ankle_compliance.plate_mass_kg) * GRAVITY_MPS2
    assert result["expected_fz_N"] == pytest.approx(weight_above_n)
    assert result["sum_fz_N"] == pytest.approx(weight_above_n, rel=5e-3)
    assert result["cop_error_mm"] < 1.5
    assert result["warnings"] == {}


@pytest.mark.slow
def test_jvrc1_flex_stands_10_s(flex):
    result = run_simulation(SimulationSpec(robot=flex, duration_s=10.0))
    assert_walk(result.summary)
    assert result.summary["steps_completed"] == 0
    assert runs(result.series["mode"]) == ["standing"]


@pytest.mark.slow
def test_jvrc1_flex_walks_forward_at_0_2_mps_for_20_s(flex):
    """0.2 m/s for 20 s (command until 17 s), closed loop, the walking criteria of
    test_humanoid.py. Measured: 3.42 m, final error 0.02 m, max tilt 0.8°, 20 steps."""
    result = run_simulation(SimulationSpec(robot=flex, vx_mps=0.2, duration_s=20.0))
    assert_walk(result.summary)
    assert runs(result.series["mode"]) == ["standing", "walking", "stopping", "standing"]
    assert result.summary["steps_completed"] >= 17
    assert result.summary["mujoco_warnings"] == {}


@pytest.mark.slow
def test_jvrc1_flex_yaml_holds_what_identify_measures_on_it(flex):
    """Step 8 of Sec. VII-A as ``identify`` checks it: 20 s of stepping in place with
    jvrc1_flex.yaml's own Table I values, refitted (δ_d kept): λ of (19) and λ_f of (55)
    agree with the file's within identify's REFIT_TOLERANCE (measured 10.6 for 11.3 and 20.8
    for 21.1 1/s), λ lies in Table I's 5-20 1/s and so do λ_x and λ_y fitted per axis
    (measured 13.1 and 9.7; rigid JVRC-1: ~280 forward and ~9 lateral, no one first-order
    model); the fit explains the ZMP (R² > 0.99) and the sole does not vibrate (step 4)."""
    record = record_step_in_place(flex, duration_s=20.0)
    assert not record.fell
    fits = fit_record(record, delay_ticks=round(flex.zmp_model.delay_s / record.period_s))
    refit = {"lambda_per_s": fits["lambda"]["lambda_per_s"],
             "force_lambda_per_s": fits["force_lambda"]["lambda_per_s"]}  # fmt: skip
    values = {"lambda_per_s": flex.zmp_model.lambda_per_s,
              "force_lambda_per_s": flex.force_distribution.force_lambda_per_s}  # fmt: skip
    assert agrees(values, refit), (values, refit)
    assert 5.0 <= flex.zmp_model.lambda_per_s <= 20.0
    for name in ("lambda", "lambda_x", "lambda_y"):
        assert 5.0 <= fits[name]["lambda_per_s"] <= 20.0, (name, fits[name]["lambda_per_s"])
    assert fits["lambda"]["r_squared"] > 0.99
    assert fits["vibration"]["single_support_cop_jitter_m"] < VIBRATION_LIMIT_M
