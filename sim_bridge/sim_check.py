"""``closedloop-walking sim-check``: stand in half-sitting under PD and check the physics.

:func:`run_sim_check` holds the half-sitting command for ``duration_s`` (5 s) and reports, in
``sim_check.json``:

- ``mass_kg``: total mass of the simulated model;
- ``sum_fz_N``: vertical force of both F/T sensors at the end (standing at rest it must equal
  ``expected_fz_N`` = (m − the mass below the sensors)·g: m·g with rigid ankles; the sole
  plates of ``model.ankle_compliance`` hang below the sensors);
- ``tilt_deg``: largest base tilt (angle between the base z axis and the vertical);
- ``cop_error_mm``: largest distance, over every control tick after ``settle_s`` and both
  loaded feet, between the CoP from the F/T sensor and the CoP of MuJoCo's contact forces
  (:func:`sim_bridge.contacts.sole_contact_wrench`), in the sole frame;
- ``physics_steps_per_s``: physics steps per wall-clock second of the whole run (simulator
  overhead included), and ``real_time_factor``;
- ``warnings``: MuJoCo's non-zero warning counters (empty when healthy).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from sim_bridge.contacts import cop_in_sole, sole_contact_wrench
from sim_bridge.disturbances import Push
from sim_bridge.simulator import NS_PER_S, Observation, Simulator


def gravity_mps2(sim: Simulator) -> float:
    """Magnitude of the simulation's gravity [m/s²]."""
    return float(np.linalg.norm(sim.model.opt.gravity))


def tilt_deg(quat_wxyz: np.ndarray) -> float:
    """Angle between the z axis of the frame of ``quat_wxyz`` and the world vertical [deg]."""
    _, x, y, _ = quat_wxyz
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)
    return math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))


def cop_error_m(sim: Simulator, observation: Observation) -> float:
    """Largest |CoP(F/T) − CoP(contacts)| [m] over the loaded feet (0 if none is loaded)."""
    errors = [0.0]
    for index, foot in enumerate(observation.feet):
        force, torque, count = sole_contact_wrench(
            sim.model, sim.data, sim.built.sole_geom_ids[index], sim.built.sole_site_ids[index]
        )
        if count and foot.force_n[2] > 0.01 * sim.mass_kg * gravity_mps2(sim):
            errors.append(float(np.linalg.norm(foot.cop_m - cop_in_sole(force, torque))))
    return max(errors)


def run_sim_check(
    sim: Simulator, duration_s: float = 5.0, settle_s: float = 0.5, pushes: tuple[Push, ...] = ()
) -> dict:
    """Hold half-sitting for ``duration_s`` and measure (see the module docstring)."""
    observation = sim.reset()
    for push in pushes:
        sim.schedule_push(push)
    ticks = round(duration_s * NS_PER_S / sim.control_period_ns)
    settle_ns = round(settle_s * NS_PER_S)
    max_tilt, max_cop_error = 0.0, 0.0
    start = time.perf_counter()
    for _ in range(ticks):
        observation = sim.step()
        max_tilt = max(max_tilt, tilt_deg(observation.base.quat_wxyz))
        if observation.time_ns >= settle_ns:
            max_cop_error = max(max_cop_error, cop_error_m(sim, observation))
    elapsed_s = time.perf_counter() - start
    steps_per_s = ticks * sim.steps_per_control / elapsed_s
    return {
        "robot": sim.robot.name,
        "model_file": sim.built.source.name,
        "terrain": sim.terrain.kind,
        "duration_s": observation.time_s,
        "mass_kg": sim.mass_kg,
        "sum_fz_N": float(observation.left_foot.force_n[2] + observation.right_foot.force_n[2]),
        "expected_fz_N": (sim.mass_kg - sim.built.mass_below_sensors_kg) * gravity_mps2(sim),
        "tilt_deg": max_tilt,
        "cop_error_mm": 1e3 * max_cop_error,
        "physics_steps_per_s": steps_per_s,
        "real_time_factor": steps_per_s * sim.physics_dt_ns / NS_PER_S,
        "warnings": sim.warnings(),
    }


def write_sim_check(result: dict, out_dir: Path) -> Path:
    """Write ``sim_check.json`` in ``out_dir``; returns its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "sim_check.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    return path
