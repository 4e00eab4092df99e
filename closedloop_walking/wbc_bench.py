"""Whole-body controller benchmark.

``bench_wbc`` times one whole-body tick (model update, task assembly, QP, integration) over a
few seconds of stepping in place on the kinematic control robot: double support with the
CoM swaying onto the support foot, then swings that touch down at their planned time, with
measured wrenches a few newton-metres off their references so that admittance and FFDC act.
The fields are those of :mod:`closedloop_walking.bench`.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from closedloop_walking.core.config import GRAVITY_MPS2, RobotConfig, load_robot_config
from closedloop_walking.core.footsteps import Foot, SolePose
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_model import RobotModel, model_spec
from closedloop_walking.core.wbc import SwingStep, WbcInput, WholeBodyController


# ------------------------------------------------------------------------------ benchmark
def stepping_inputs(model: RobotModel, duration_s: float, period_s: float):
    """Yield (t, WbcInput) of stepping in place: 0.2 s double support, 0.7 s swings, the CoM
    over the support sole; measured wrenches 5 N m and 20 N off their references."""
    weight_n = model.mass_kg * GRAVITY_MPS2
    com0 = model.com_m.copy()
    soles = {f: model.sole_placement(f).translation.copy() for f in Foot}
    ds_s, ss_s = 0.2, 0.7
    for k in range(round(duration_s / period_s)):
        t = k * period_s
        cycle, phase = divmod(t, ds_s + ss_s)
        swing_foot = Foot.LEFT if int(cycle) % 2 == 0 else Foot.RIGHT
        support = swing_foot.other
        lift_off = cycle * (ds_s + ss_s) + ds_s
        blend = min(phase / ds_s, 1.0)
        com = com0.copy()
        com[1] = blend * soles[support][1] * 0.8
        swing = SwingStep(swing_foot, SolePose(*soles[swing_foot][:2]), lift_off, lift_off + ss_s)
        forces = {support: weight_n * (0.5 + 0.5 * blend), swing_foot: weight_n * 0.5 * (1 - blend)}
        if phase >= ds_s:
            forces = {support: weight_n, swing_foot: 0.0}
            if phase >= ds_s + ss_s - period_s:
                forces[swing_foot] = weight_n
        references = {f: SoleWrench.from_cop(fz, (0.0, 0.0)) for f, fz in forces.items()}
        measured = {
            f: SoleWrench(np.array([0.0, 0.0, fz + 20.0]), np.array([5.0, -5.0, 0.0]))
            for f, fz in forces.items()
        }
        if phase >= ds_s:
            references.pop(swing_foot)
        zero = np.zeros(3)
        yield t, WbcInput(t, com, zero, zero, measured, references, swing)


def bench_wbc(robot: str | RobotConfig = "jvrc1", duration_s: float = 5.0) -> dict:
    """Median and p95 time of one whole-body tick [ms] over ``duration_s`` of stepping in
    place, with the robot file's force-control gains and period (Table I)."""
    from closedloop_walking.bench import timings

    config = load_robot_config(robot) if isinstance(robot, str) else robot
    model = RobotModel(model_spec(config))
    gains = config.force_control
    period_s = gains.wbc_period_s
    wbc = WholeBodyController(model, period_s, gains.admittance_gain, gains.ffdc_gain)
    samples = []
    for _t, inputs in stepping_inputs(model, duration_s, period_s):
        start = time.perf_counter()
        wbc.step(inputs)
        samples.append(1e3 * (time.perf_counter() - start))
    n_joints = len(model.joint_names)
    return timings("wbc", SimpleNamespace(name=config.name), samples) | {
        "qp_size": {
            "variables": model.nv,
            "equalities": {"double_support": 7, "single_support": 4},
            "inequalities": n_joints,
        },
    }
