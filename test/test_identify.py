"""Identification of the first-order-with-delay models (humanoid/first_order_fit.py,
humanoid/identify.py): the fits recover known parameters from data that the closed forms
(17), (23) generate, and a short JVRC-1 run gives plausible values."""

import math

import numpy as np
import pytest

from closedloop_walking.core.config import load_robot_config
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.walking import Mode
from closedloop_walking.core.zmp_dynamics import first_order_zmp, zmp_trajectory
from closedloop_walking.humanoid.first_order_fit import (
    evaluate_first_order,
    first_order_response,
    fit_first_order,
    jitter,
    segments,
)
from closedloop_walking.humanoid.identify import (
    REFIT_TOLERANCE,
    StepInPlaceRecord,
    _verify,
    agrees,
    fit_record,
    guideline_start,
    record_step_in_place,
    with_parameters,
)
from sim_bridge.terrain import Terrain

pytestmark = pytest.mark.slow  # long simulations or ROS processes: not in `make test-fast`

PERIOD_S = 0.005  # δ of JVRC-1
HOLD_S = 0.05  # references held over Δt, as the IS-MPC sends them


def synthetic(lambda_per_s, delay_s, n_holds=80, seed=0, x0=0.0):
    """Measured ZMP from the closed form (21)-(23) under random references held over Δt,
    sampled at δ; the first hold repeats the applied reference x^* = x0."""
    rng = np.random.default_rng(seed)
    inputs = np.concatenate(([0.0], rng.normal(0.0, 0.03, n_holds - 1)))
    t = PERIOD_S * np.arange(round(n_holds * HOLD_S / PERIOD_S))
    measured = zmp_trajectory(t, x0, x0, inputs, HOLD_S, lambda_per_s, delay_s)
    reference = x0 + np.cumsum(inputs)[np.minimum((t / HOLD_S + 1e-9).astype(int), n_holds - 1)]
    return t, measured, reference


def test_the_sampled_model_is_the_closed_form_step_response():
    """A reference step at tick 10: x = 1 − e^{−λ (t − t_step − δ_d)} after the delay (17),
    0 before it, to rounding."""
    lam, d = 25.0, 4
    t = PERIOD_S * np.arange(200)
    reference = (np.arange(200) >= 10).astype(float)
    model = first_order_response(np.zeros(200), reference, lam, d, PERIOD_S)
    since = t - (10 + d) * PERIOD_S
    expected = np.where(since >= 0.0, first_order_zmp(np.maximum(since, 0.0), 0.0, 1.0, lam), 0.0)
    np.testing.assert_allclose(model, expected, atol=1e-12)


@pytest.mark.parametrize(("lam", "delay_ticks"), [(25.0, 5), (8.0, 0), (60.0, 3)])
def test_fit_recovers_lambda_and_delay_from_the_closed_form(lam, delay_ticks):
    _, measured, reference = synthetic(lam, delay_ticks * PERIOD_S)
    fit = fit_first_order(measured, reference, PERIOD_S)
    assert fit.delay_ticks == delay_ticks
    assert fit.delay_s == pytest.approx(delay_ticks * PERIOD_S)
    assert fit.lambda_per_s == pytest.approx(lam, rel=1e-3)
    assert fit.rms < 1e-6 and fit.r_squared > 1.0 - 1e-8
    # every other delay fits worse
    assert all(rms > fit.rms for d, rms in zip(fit.delays_ticks, fit.rms_by_delay, strict=True)
               if d != delay_ticks)  # fmt: skip


def test_fit_with_noise_segments_and_shared_channels():
    """Two channels (axes) with one (λ, δ_d), 1 mm measurement noise, fitted on segments only
    (each restarted from its noisy first sample): λ within 10 %, the delay exact."""
    lam, d = 20.0, 5
    rng = np.random.default_rng(3)
    channels = [synthetic(lam, d * PERIOD_S, seed=s)[1:] for s in (1, 2)]
    measured = np.stack([c[0] for c in channels], axis=1) + rng.normal(0, 1e-3, (800, 2))
    reference = np.stack([c[1] for c in channels], axis=1)
    mask = (np.arange(800) // 60) % 3 != 0  # two thirds of the time, in 120-tick segments
    assert len(segments(mask)) == 5
    fit = fit_first_order(measured, reference, PERIOD_S, mask)
    assert fit.delay_ticks == d
    assert fit.lambda_per_s == pytest.approx(lam, rel=0.1)
    assert fit.rms == pytest.approx(1e-3, rel=0.3)  # the residual is the noise
    # the true parameters predict as well as the fit
    truth = evaluate_first_order(measured, reference, lam, d, PERIOD_S, mask)
    assert truth.samples == fit.samples
    assert truth.rms == pytest.approx(fit.rms, rel=0.05)


def test_segments_and_bad_input():
    assert segments(np.array([0, 1, 1, 0, 1, 0, 0, 1], dtype=bool)) == [(1, 3), (4, 5), (7, 8)]
    with pytest.raises(InvalidInputError, match="no samples"):
        fit_first_order(np.zeros(10), np.zeros(10), PERIOD_S, np.zeros(10, dtype=bool))
    with pytest.raises(InvalidInputError, match="delay"):
        first_order_response(np.zeros(10), np.zeros(10), 10.0, -1, PERIOD_S)
    with pytest.raises(InvalidInputError, match="Table I"):
        with_parameters(load_robot_config("jvrc1"), lambda_z=3.0)


def test_jitter_of_an_alternating_signal():
    """±A every tick: the 5-tick moving average is ±A/5, the deviation 4A/5; a ramp has none."""
    a = 2e-3
    values = a * (-1.0) ** np.arange(100)
    assert jitter(values, np.ones(100, dtype=bool)) == pytest.approx(0.8 * a)
    assert jitter(np.linspace(0, 1, 100), np.ones(100, dtype=bool)) == pytest.approx(0, abs=1e-12)
    assert math.isnan(jitter(values, np.zeros(100, dtype=bool)))


def test_short_step_in_place_run_gives_plausible_parameters():
    """8 s of stepping in place on JVRC-1 from the guideline's start (step 1). Plausible:
    λ, λ_f, λ_c in [5, 200] 1/s (Table I's robots: 5-20 1/s; rigid simulated contact and
    stiff servos respond faster, not 10x faster than the 40 1/s of the start), δ_d at most
    25 ms (in-process: no communication latency; Table I: 25-35 ms on the real robots), and
    the single-support ZMP model explains most of the measured ZMP (R² > 0.9)."""
    robot = guideline_start(load_robot_config("jvrc1"))
    record = record_step_in_place(robot, duration_s=8.0)
    assert not record.fell
    assert record.single_support().sum() > 200 and record.double_support().sum() > 100
    fits = fit_record(record)
    assert 0.0 <= fits["delay"]["delay_s"] <= 0.025
    for name in ("lambda", "force_lambda", "cop_lambda"):
        assert 5.0 <= fits[name]["lambda_per_s"] <= 200.0, name
    assert fits["lambda"]["r_squared"] > 0.9
    assert fits["force_lambda"]["r_squared"] > 0.9


def test_on_soft_ground_the_force_response_is_the_ffdc_loop_on_the_ground_springs():
    """8 s of stepping in place on the ``soft`` terrain (1e5 N/m under both soles, so
    k_s = 5e4 N/m under each) with jvrc1_soft.yaml (K_z = 2e-4). FFDC (14)-(16) moves the soles
    by ∓½ K_z (Δf_r − Δf_m), which changes Δf_m = f_L − f_R at k_s K_z (Δf_r − Δf_m): on
    springs the vertical force is a first-order response with λ_f = K_z k_s = 10 1/s, what
    (55) must model there (jvrc1.yaml's rigid-ground 32.3 1/s is 3x too fast). Measured:
    λ_f 10.8 1/s in these 8 s (10.3 in 20 s), R² 0.986; on flat ground the same robot gives
    93 1/s. Stated: within 20 %, R² > 0.95."""
    robot = load_robot_config("jvrc1_soft")
    terrain = Terrain(kind="soft", stiffness_n_per_m=1.0e5)
    record = record_step_in_place(robot, duration_s=8.0, terrain=terrain)
    assert not record.fell
    assert record.settings["terrain"]["kind"] == "soft"
    fits = fit_record(record)
    expected = robot.force_control.ffdc_gain * 0.5 * terrain.stiffness_n_per_m
    assert fits["force_lambda"]["lambda_per_s"] == pytest.approx(expected, rel=0.2)
    assert fits["force_lambda"]["r_squared"] > 0.95


def plant_record(lam: float, force_lam: float, cop_lam: float, seed: int = 0) -> StepInPlaceRecord:
    """A step-in-place record of a plant that follows (19), (55) and (53) with the given
    rates [1/s] and no delay, whatever the controller models: 12 cycles of 1 s single
    support on the left sole and 0.2 s double support, references held over Δt."""
    rng = np.random.default_rng(seed)
    single, double = round(1.0 / PERIOD_S), round(0.2 / PERIOD_S)
    n = 12 * (single + double)
    in_double = (np.arange(n) % (single + double)) >= single
    hold = round(HOLD_S / PERIOD_S)

    def held(scale, shape):
        values = rng.normal(0.0, scale, (n // hold + 1, *shape))
        return np.repeat(values, hold, axis=0)[:n]

    def respond(reference, rate):
        return first_order_response(reference, reference, rate, 0, PERIOD_S)

    weight = 62.4 * 9.81
    zmp_command = held(0.03, (2,))
    force_reference = np.where(in_double[:, None], 0.5 * weight + held(50.0, (2,)), 0.0)
    force_reference[~in_double, 0] = weight
    cop_reference = held(0.01, (2, 2)).reshape(n, 4)
    return StepInPlaceRecord(
        settings={"mass_kg": 62.4}, period_s=PERIOD_S, t_s=PERIOD_S * np.arange(n),
        mode=np.full(n, Mode.WALKING.value), zmp_xy_m=respond(zmp_command, lam),
        zmp_command_xy_m=zmp_command, force_n=respond(force_reference, force_lam),
        force_reference_n=force_reference,
        cop_in_sole_xy_m=respond(cop_reference, cop_lam).reshape(n, 2, 2),
        cop_reference_in_sole_xy_m=cop_reference.reshape(n, 2, 2),
        planned_contacts=np.where(in_double, 2, 1), fell=False,
    )  # fmt: skip


def test_agreement_is_relative_on_lambda_and_the_force_lambda():
    values = {"lambda_per_s": 10.0, "force_lambda_per_s": 20.0}
    inside = 1.0 + 0.99 * REFIT_TOLERANCE
    assert agrees(values, {"lambda_per_s": 10.0 * inside, "force_lambda_per_s": 20.0 / inside})
    assert not agrees(values, {"lambda_per_s": 10.0 * (1.0 + 1.01 * REFIT_TOLERANCE),
                               "force_lambda_per_s": 20.0})  # fmt: skip
    assert not agrees(values, {"lambda_per_s": 10.0, "force_lambda_per_s": 25.0})


def test_step_8_refines_to_the_plant_rates_whatever_the_first_fit():
    """On a plant that responds with λ = 11, λ_f = 21, λ_c = 12 1/s whatever the values it
    runs with, a first fit of 40 1/s is refitted to the plant's rates (to 1 %) and the run
    with those agrees with its refit: two verification runs. With no refit allowed, one run
    and the first values stay, not converged."""
    robot = load_robot_config("jvrc1")
    record = plant_record(11.0, 21.0, 12.0)
    used = []

    def run(robot_of_run):
        used.append(robot_of_run.zmp_model.lambda_per_s)
        return record

    first = {"lambda_per_s": 40.0, "delay_s": 0.0, "force_lambda_per_s": 40.0,
             "cop_lambda_per_s": 40.0, "admittance_gain": 0.01, "ffdc_gain": 1e-4}  # fmt: skip
    rounds, runs, values = _verify(robot, first, 3, run)
    assert len(rounds) == len(runs) == 2 and rounds[-1]["agrees"]
    assert used[0] == 40.0 and used[1] == pytest.approx(11.0, rel=0.01)
    for key, rate in (("lambda_per_s", 11.0), ("force_lambda_per_s", 21.0),
                      ("cop_lambda_per_s", 12.0)):  # fmt: skip
        assert values[key] == pytest.approx(rate, rel=0.01), key
    assert values["admittance_gain"] == 0.01 and values["delay_s"] == 0.0
    rounds, _, values = _verify(robot, first, 0, run)
    assert len(rounds) == 1 and not rounds[0]["agrees"] and values == first
