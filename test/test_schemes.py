"""The control schemes of Sec. VI-B as strategies (core/control_scheme.py): the registry, what
each gives its IS-MPC, where the CoM reference restarts after an update (on the pendulum and
on the humanoid), the stabilizer law against its closed form, and that no other module
compares a scheme's name."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.control_scheme import (
    SCHEMES,
    ClosedLoop,
    DcmClosedLoopStabilizer,
    OpenLoopStabilizer,
    PendulumMeasurement,
    UpdateReference,
    make_scheme,
)
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.ismpc import ExternalForce
from closedloop_walking.core.schemes import PendulumController
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.pendulum.gait import stance_at, velocity_plan
from closedloop_walking.pendulum.plant import PendulumPlant, PlantParams

REPO_ROOT = Path(__file__).resolve().parents[1]
DT = 0.002  # δ of the pendulum checks [s]


@functools.cache
def robot(name: str = "jvrc1"):
    return load_robot_config(name)


def measurement(t_s: float = 0.3) -> PendulumMeasurement:
    return PendulumMeasurement(
        t_s, np.array([0.01, -0.02]), np.array([0.1, 0.05]), np.array([0.03, -0.01])
    )


MODEL = np.array([[0.2, 0.3], [0.4, 0.5], [0.6, 0.7]])  # a modelled (c, ċ, z), rows


# ---------------------------------------------------------------------------- registry
def test_the_registry_names_the_three_schemes_closed_loop_first_and_builds_each():
    assert SCHEMES == ("closed-loop", "dcm-closed-loop-stabilizer", "open-loop-stabilizer")
    kinds = (ClosedLoop, DcmClosedLoopStabilizer, OpenLoopStabilizer)
    for name, kind in zip(SCHEMES, kinds, strict=True):
        scheme = make_scheme(name, robot(), DT)
        assert type(scheme) is kind and scheme.name == name


@pytest.mark.parametrize("name", ["stabilizer-only", "Closed-Loop", "", None])
def test_an_unknown_scheme_is_refused_naming_the_choices(name):
    with pytest.raises(ValueError, match="open-loop-stabilizer"):
        make_scheme(name, robot(), DT)


def test_the_closed_loop_plans_with_19_and_the_baselines_with_the_instantaneous_zmp():
    r = robot()
    closed = make_scheme("closed-loop", r, DT).zmp_model
    assert (closed.lambda_per_s, closed.delay_s) == (r.zmp_model.lambda_per_s, r.zmp_model.delay_s)
    for name in SCHEMES[1:]:
        model = make_scheme(name, r, DT).zmp_model
        assert model.lambda_per_s == np.inf and model.delay_s == 0.0


def test_only_the_closed_loop_is_told_a_known_external_force_40():
    force = ExternalForce(1.2, np.array([0.01, 0.02]), 0.1)
    assert make_scheme("closed-loop", robot(), DT).known_force(force) is force
    for name in SCHEMES[1:]:
        assert make_scheme(name, robot(), DT).known_force(force) is None


# ---------------------------------------------------------------------------- given state
@pytest.mark.parametrize(
    ("name", "rows"),
    [
        ("closed-loop", ("measured", "measured", "measured")),
        ("dcm-closed-loop-stabilizer", ("measured", "measured", "model")),
        ("open-loop-stabilizer", ("model", "model", "model")),
    ],
)
def test_the_state_each_scheme_gives_its_mpc(name, rows):
    """Sec. VI-B: the closed loop the measured c, ċ, z; the DCM stabilizer the measured c, ċ
    (the measured DCM) with its model's z; the pattern generator its model; before the first
    update (no model yet) every scheme the measured state. The command and the contacts are
    passed on."""
    m = measurement()
    measured = np.stack([m.com_xy_m, m.com_velocity_xy_mps, m.zmp_xy_m])
    command = np.array([0.9, -0.9])
    scheme = make_scheme(name, robot(), DT)
    state = scheme.mpc_state(m, command, MODEL)
    got = np.stack([state.com_xy_m, state.com_velocity_xy_mps, state.zmp_xy_m])
    expected = np.stack([(measured if r == "measured" else MODEL)[i] for i, r in enumerate(rows)])
    np.testing.assert_array_equal(got, expected)
    assert state.t_s == m.t_s and state.contacts == m.contacts
    np.testing.assert_array_equal(state.zmp_command_xy_m, command)
    first = scheme.mpc_state(m, command, None)
    np.testing.assert_array_equal(
        np.stack([first.com_xy_m, first.com_velocity_xy_mps, first.zmp_xy_m]), measured
    )


def test_the_restart_is_the_given_state_and_the_dcm_stabilizer_keeps_the_references_zmp():
    m, command = measurement(), np.zeros(2)
    reference = np.array([[1.0, 1.1], [1.2, 1.3], [1.4, 1.5]])
    for name in SCHEMES:
        scheme = make_scheme(name, robot(), DT)
        given = scheme.mpc_state(m, command, MODEL)
        restart = scheme.restart_state(given, reference)
        np.testing.assert_array_equal(restart[:2], [given.com_xy_m, given.com_velocity_xy_mps])
        zmp = reference[2] if name == "dcm-closed-loop-stabilizer" else given.zmp_xy_m
        np.testing.assert_array_equal(restart[2], zmp)


# ---------------------------------------------------------------------------- every δ
def test_the_closed_loop_holds_its_reference_between_updates():
    scheme = make_scheme("closed-loop", robot(), DT)
    update = UpdateReference(0.3, np.array([0.05, 0.0]), np.array([0.0, 0.0]))
    command = np.array([0.04, 0.01])
    plan = FootstepPlan.standing(stance_at(0.0, 0.0, 0.0, robot().steps.lateral_offset_m))
    assert scheme.command(measurement(0.31), update, plan, command) is command


@pytest.mark.parametrize("name", SCHEMES[1:])
def test_the_baselines_stabilizer_law_against_its_closed_form(name):
    """K_p only: x_z^* = x_z,r + K_p (x_u − x_u,r) with x_u,r = x_z,r + (x_u(t⁰) − x_z,r)
    e^{ω (t − t⁰)}, (3) with the ZMP held, e^{ω Δt} past Δt (a failed update); inside the
    standing polygon it is not clamped, outside it is projected onto its edge."""
    from dataclasses import replace

    r = robot()
    gains = replace(r.stabilizer, dcm_integral_gain_per_s=0.0, dcm_deriv_gain_s=0.0)
    r = replace(r, stabilizer=gains)
    kp, omega, dt = r.stabilizer.dcm_prop_gain, r.omega_per_s, r.mpc.dt_s
    plan = FootstepPlan.standing(stance_at(0.0, 0.0, 0.0, r.steps.lateral_offset_m))
    update = UpdateReference(0.3, np.array([0.01, 0.0]), np.array([0.012, 0.001]))
    for t_s, elapsed in ((0.3, 0.0), (0.32, 0.02), (0.5, dt)):
        scheme = make_scheme(name, r, DT)
        m = PendulumMeasurement(t_s, np.array([0.011, 0.0]), np.array([0.02, 0.01]), np.zeros(2))
        dcm = m.com_xy_m + m.com_velocity_xy_mps / omega
        ref = update.zmp_reference_xy_m
        dcm_ref = ref + (update.dcm_xy_m - ref) * np.exp(omega * elapsed)
        got = scheme.command(m, update, plan, np.zeros(2))
        np.testing.assert_allclose(got, ref + kp * (dcm - dcm_ref), rtol=0, atol=1e-15)
    far = PendulumMeasurement(0.3, np.array([0.0, 0.0]), np.array([3.0, 0.0]), np.zeros(2))
    edge = make_scheme(name, r, DT).command(far, update, plan, np.zeros(2))
    assert edge[0] == pytest.approx(0.5 * r.feet.sole_length_m)


# ---------------------------------------------------------------------------- restart
def assert_restarts_from_the_previous_prediction(updates, rows: int) -> int:
    """``updates``: per solved update, in order, (solution, CoM reference restart point (c,
    ċ, z) as far as the loop exposes it: its first ``rows`` rows). From the second update
    on, the restart point is the previous solution's prediction for this update (its
    ``next_state``), not the new solution's; returns how many updates told them apart by
    more than 1 mm."""
    told_apart = 0
    for (previous, _), (solution, restart) in zip(updates, updates[1:], strict=False):
        np.testing.assert_allclose(restart, previous.next_state[:rows], rtol=0, atol=1e-12)
        told_apart += np.abs(solution.next_state[0] - previous.next_state[0]).max() > 1e-3
    return told_apart


def test_the_open_loop_restart_on_the_pendulum_is_the_previous_solutions_state():
    """The pendulum loop: the state the open-loop IS-MPC starts from (the scheme's restart
    point, and the new solution's modelled state at t⁰) is the previous solution's
    prediction, at every update of a walk."""
    r = robot()
    s = r.steps
    plan = velocity_plan(
        stance_at(0.0, 0.0, 0.0, s.lateral_offset_m), 0.3, 0.15, 0.0, 0.0, 3,
        s.nominal_single_support_s, s.nominal_double_support_s, s.lateral_offset_m,
    )  # fmt: skip
    params = PlantParams(
        r.omega_per_s, r.body.mass_kg, 40.0, 0.0, r.feet.sole_length_m, r.feet.sole_width_m,
        physics_dt_s=0.001,
    )  # fmt: skip
    plant = PendulumPlant(params, plan.stance.midpoint_xy, plan.stance.midpoint_xy)
    controller = PendulumController("open-loop-stabilizer", r, period_s=DT)
    updates = []
    for _ in range(round(2.5 / DT)):
        p = plant.measure()
        m = PendulumMeasurement(p.t_s, p.com_xy_m, p.com_velocity_xy_mps, p.zmp_xy_m)
        out = controller.step(m, plan)
        if out.solution is not None:
            restart = controller.scheme.restart_state(controller.given, np.zeros((3, 2)))
            sol = out.solution
            modelled = np.stack([sol.com_xy_m[0], sol.com_velocity_xy_mps[0], sol.zmp_xy_m[0]])
            np.testing.assert_array_equal(modelled, restart)
            updates.append((sol, restart))
        for _ in range(2):
            plant.step(out.zmp_command_xy_m, [c.pose for c in out.plan.contacts_at(plant.t_s)])
    assert len(updates) == round(2.5 / r.mpc.dt_s)
    assert assert_restarts_from_the_previous_prediction(updates, rows=3) > 10


@pytest.mark.slow
def test_the_open_loop_restart_on_the_humanoid_is_the_previous_solutions_state():
    """JVRC-1 in MuJoCo, open-loop stabilizer, 0.15 m/s: at each solved update the
    whole-body CoM reference (its position, what the controller outputs) restarts from the
    previous solution's predicted CoM. It restarted from the new solution's ``next_state``
    (its prediction Δt ahead) before the scheme classes: 7 mm ahead at 0.15 m/s."""
    spec = SimulationSpec(robot=robot(), scheme="open-loop-stabilizer", vx_mps=0.15,
                          duration_s=3.0)  # fmt: skip
    updates = []

    def record(out):
        solution = out.layer.solution if out.layer is not None else None
        if solution is not None:
            updates.append((solution, out.com_reference_m[None, :2]))

    result = run_simulation(spec, on_tick=record)
    assert not result.summary["fell"]
    assert len(updates) == round(3.0 / robot().mpc.dt_s)
    assert assert_restarts_from_the_previous_prediction(updates, rows=1) > 10


# ---------------------------------------------------------------------------- no name tests
def test_no_module_outside_the_scheme_classes_compares_a_scheme_name():
    """STYLE item 14: a scheme name compared in several files is where behaviour diverges
    unnoticed. Only core/control_scheme.py may branch on a scheme; the rest holds a name
    to pass on (defaults, choice lists)."""
    name = "|".join(re.escape(name) for name in SCHEMES)
    quoted = rf"""["']({name})["']"""
    comparison = re.compile(rf"(==|!=|\bin)\s*[(\[{{]?\s*{quoted}|{quoted}\s*(==|!=|\bin\b)")
    found = []
    for package in ("closedloop_walking", "sim_bridge"):
        for path in sorted((REPO_ROOT / package).rglob("*.py")):
            if path.name == "control_scheme.py":
                continue
            for number, line in enumerate(path.read_text().splitlines(), 1):
                if comparison.search(line):
                    found.append(f"{path.relative_to(REPO_ROOT)}:{number}: {line.strip()}")
    assert found == []
