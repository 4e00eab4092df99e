"""Identification of a humanoid's Table I models in simulation, Sec. VII-A steps 1-8.

The guideline, on step-in-place runs of the closed loop in MuJoCo (no ground truth: every
measurement comes from the soles' F/T sensors, as on the robot):

1. start from K_a = 0.01, K_z = 1e-4 and λ = λ_f = λ_c = 40 1/s (δ_d from the robot file)
   and step in place;
2. δ_d from the transition into walking (Fig. 13): the delay, in whole control periods δ,
   of the first-order model (19) that best fits the measured ZMP's response to the ZMP
   command sent, from the first walking tick to the end of the first single support;
3. λ: the model ZMP (19) against the measured ZMP in single support (δ_d of step 2);
4. foot vibration in single support: the jitter of the support sole's measured CoP, in
   the identification run and in step 8's run; above 1 mm, K_a doubles and steps 1-3 are
   repeated (the higher K_a gives a faster response, hence a higher λ);
5. λ_f: (55) against each foot's measured vertical force in double support;
6. vibration in double support: the jitter of the measured force difference f_L − f_R
   (reported; K_z is kept);
7. λ_c: (53) against each foot's measured CoP (sole frame) in double support;
8. instead of stepping forward and backward: a second step-in-place run with the identified
   values (they change the MPC's and the force distribution's models, hence the commands)
   checks that the robot still steps without vibrating, and how well the identified models
   predict that run; then refinement: while the refit of that run (δ_d kept) differs from
   the values it ran with by more than REFIT_TOLERANCE in λ or λ_f, the refit values run
   again, up to ``max_refits`` times. The closed loop moves the fit: the first run's MPC
   models a 40 1/s ZMP, so on a robot whose ZMP is several times slower (flexible ankles,
   soft ground) the first fit depends on δ_d and λ of that start (jvrc1_flex: λ 12.4, 15.3,
   16.6 1/s from δ_d 25, 5, 0 ms), while the refit of a run with the robot's own values
   settles (11.1-11.4 1/s from those three). The values returned are those of the last
   run: with ``converged``, a run whose own refit agrees with them.

The fits are of closed-loop data: the ZMP command depends on the measured ZMP (the IS-MPC
starts from it) and the per-foot references on the measured forces (the force distribution
starts from them), which biases an output-error fit; the transition into walking (step 2)
is where the command is driven by the plan more than by the measurement.

The fits are :mod:`~closedloop_walking.humanoid.first_order_fit`'s output-error fits of the
sampled first-order model. Measured ZMP: the estimator's, from both soles' F/T wrenches
(what the closed-loop IS-MPC consumes); the ZMP command: what the pendulum layer sends;
per-foot references: the wrenches the controller hands the whole-body QP
(``ControllerOutput.reference_wrenches``), which :func:`record_step_in_place` records by
running the loop of :func:`~closedloop_walking.humanoid.simulate.run_simulation` itself.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.sensor_map import SensorMap
from closedloop_walking.core.walking import Mode
from closedloop_walking.core.walking_controller import WalkingController
from closedloop_walking.humanoid.first_order_fit import (
    evaluate_first_order,
    fit_first_order,
    jitter,
)
from closedloop_walking.humanoid.simulate import (
    FALL_HEIGHT_RATIO,
    FALL_TILT_DEG,
    SimulationSpec,
    _tilt_deg,
)
from sim_bridge.simulator import Simulator
from sim_bridge.terrain import Terrain

GUIDELINE_LAMBDA_PER_S = 40.0  # step 1
GUIDELINE_ADMITTANCE_GAIN = 0.01  # K_a, step 1
GUIDELINE_FFDC_GAIN = 1e-4  # K_z, step 1
LOADED_FRACTION = 0.1  # a sole carrying less than 10 % of m g has no meaningful CoP
MAX_DELAY_TICKS = 10
VIBRATION_LIMIT_M = 1e-3  # step 4: support-sole CoP jitter above 1 mm counts as vibrating
REFIT_TOLERANCE = 0.1
"""Step 8: a run's values hold when its refit λ and λ_f agree with them within 10 %."""


# ---------------------------------------------------------------------------------- runs
@dataclass(frozen=True)
class StepInPlaceRecord:
    """One step-in-place run, per control tick k (t_k = k δ): the measurement at t_k and what
    the controller sent at t_k. Feet in the order (left, right); forces [N], positions [m]
    (ZMP in the world, CoPs in each sole's frame); NaN where a value does not exist."""

    settings: dict
    period_s: float
    t_s: np.ndarray  # (N,)
    mode: np.ndarray  # (N,) Mode values
    zmp_xy_m: np.ndarray  # (N, 2) measured (estimator, F/T)
    zmp_command_xy_m: np.ndarray  # (N, 2)
    force_n: np.ndarray  # (N, 2) measured normal forces
    force_reference_n: np.ndarray  # (N, 2), 0 for a foot without a reference (swing)
    cop_in_sole_xy_m: np.ndarray  # (N, 2, 2) measured
    cop_reference_in_sole_xy_m: np.ndarray  # (N, 2, 2)
    planned_contacts: np.ndarray  # (N,) feet with a reference wrench
    fell: bool

    @property
    def weight_n(self) -> float:
        return self.settings["mass_kg"] * GRAVITY_MPS2

    def walking(self) -> np.ndarray:
        return self.mode == Mode.WALKING.value

    def single_support(self) -> np.ndarray:
        loaded = (self.force_n > LOADED_FRACTION * self.weight_n).sum(axis=1)
        return self.walking() & (self.planned_contacts == 1) & (loaded == 1)

    def double_support(self) -> np.ndarray:
        return self.walking() & (self.planned_contacts == 2)

    def cop_mask(self) -> np.ndarray:
        """(N, 2): double support with the foot loaded and a loaded reference."""
        limit = LOADED_FRACTION * self.weight_n
        loaded = (self.force_n > limit) & (self.force_reference_n > limit)
        return self.double_support()[:, None] & loaded

    def support_cop_in_sole(self) -> np.ndarray:
        """(N, 2): the measured CoP of the more loaded sole."""
        index = np.argmax(self.force_n, axis=1)
        return self.cop_in_sole_xy_m[np.arange(len(index)), index]


def settings_of(
    robot, duration_s: float, scheme: str, seed: int, terrain: Terrain | None = None
) -> dict:
    """The Table I values a run uses, the run's length and its ground."""
    control = robot.force_control
    ground = (terrain or Terrain()).__dict__
    return {
        "robot": robot.name, "scheme": scheme, "duration_s": duration_s, "seed": seed,
        "terrain": dict(ground),
        "step_in_place": True, "mass_kg": robot.body.mass_kg,
        "lambda_per_s": robot.zmp_model.lambda_per_s, "delay_s": robot.zmp_model.delay_s,
        "force_lambda_per_s": robot.force_distribution.force_lambda_per_s,
        "cop_lambda_per_s": robot.force_distribution.cop_lambda_per_s,
        "admittance_gain": control.admittance_gain, "ffdc_gain": control.ffdc_gain,
        "wbc_period_s": control.wbc_period_s,
    }  # fmt: skip


def with_parameters(robot, **values):
    """The robot with Table I values replaced: ``lambda_per_s``, ``delay_s`` (zmp_model),
    ``force_lambda_per_s``, ``cop_lambda_per_s`` (force_distribution), ``admittance_gain``,
    ``ffdc_gain`` (force_control)."""
    sections = {"zmp_model": ("lambda_per_s", "delay_s"),
                "force_distribution": ("force_lambda_per_s", "cop_lambda_per_s"),
                "force_control": ("admittance_gain", "ffdc_gain")}  # fmt: skip
    unknown = set(values) - {key for keys in sections.values() for key in keys}
    if unknown:
        raise InvalidInputError(f"not a Table I value: {sorted(unknown)}")
    changes = {}
    for section, keys in sections.items():
        mine = {key: float(values[key]) for key in keys if key in values}
        if mine:
            changes[section] = dataclasses.replace(getattr(robot, section), **mine)
    return dataclasses.replace(robot, **changes)


def guideline_start(robot):
    """Step 1 of Sec. VII-A: K_a = 0.01, K_z = 1e-4, λ = λ_f = λ_c = 40 1/s."""
    lam = GUIDELINE_LAMBDA_PER_S
    return with_parameters(
        robot, lambda_per_s=lam, force_lambda_per_s=lam, cop_lambda_per_s=lam,
        admittance_gain=GUIDELINE_ADMITTANCE_GAIN, ffdc_gain=GUIDELINE_FFDC_GAIN,
    )  # fmt: skip


def record_step_in_place(
    robot,
    duration_s: float = 20.0,
    scheme: str = "closed-loop",
    seed: int = 0,
    robot_file=None,
    progress: bool = False,
    terrain: Terrain | None = None,
) -> StepInPlaceRecord:
    """Step in place for ``duration_s`` (the command holds until 3 s before the end) on
    ``terrain`` (default flat) and record what the fits need; stops early if the robot falls
    (run_simulation's criterion)."""
    terrain = terrain or Terrain()
    spec = SimulationSpec(robot=robot, scheme=scheme, duration_s=duration_s, seed=seed,
                          robot_file=robot_file, step_in_place=True,
                          terrain=terrain)  # fmt: skip
    sim = Simulator(robot, terrain=spec.terrain, seed=seed, robot_file=robot_file)
    controller = WalkingController(robot, scheme, spec.options, robot_file)
    mapping = SensorMap(sim.joint_names, controller.joint_names)
    obs = sim.reset(seed=seed)
    controller.reset(mapping.sensors(sim.readings(obs)))
    start_z = float(obs.base.position_m[2])
    rows: dict[str, list] = {key: [] for key in _ROWS}
    fell, wall, next_report = False, time.perf_counter(), 5.0
    for _ in range(round(duration_s / controller.period_s)):
        sensors = mapping.sensors(sim.readings(obs))
        out = controller.step(sensors, spec.command_at(sensors.t_s))
        _record(rows, sensors, out)
        obs = sim.step(mapping.command(obs.command_rad, out.joint_positions_rad))
        tilt = _tilt_deg(obs.base.quat_wxyz)
        if obs.base.position_m[2] < FALL_HEIGHT_RATIO * start_z or tilt > FALL_TILT_DEG:
            fell = True
            break
        if progress and time.perf_counter() - wall > next_report:
            print(f"  step in place: t={sensors.t_s:.1f}/{duration_s:.1f} s", file=sys.stderr)
            next_report += 5.0
    sim.close()
    arrays = {key: np.array(value) for key, value in rows.items()}
    return StepInPlaceRecord(settings_of(robot, duration_s, scheme, seed, terrain),
                             controller.period_s,
                             fell=fell, **arrays)  # fmt: skip


_ROWS = ("t_s", "mode", "zmp_xy_m", "zmp_command_xy_m", "force_n", "force_reference_n",
         "cop_in_sole_xy_m", "cop_reference_in_sole_xy_m", "planned_contacts")  # fmt: skip


def _record(rows: dict[str, list], sensors, out) -> None:
    est = out.estimate
    zmp = est.zmp_xy_m if est is not None and est.zmp_xy_m is not None else np.full(2, np.nan)
    references = out.reference_wrenches
    rows["t_s"].append(sensors.t_s)
    rows["mode"].append(out.mode.value)
    rows["zmp_xy_m"].append(zmp)
    rows["zmp_command_xy_m"].append(out.zmp_command_xy_m)
    rows["force_n"].append([sensors.wrenches[f].normal_force_n for f in Foot])
    rows["force_reference_n"].append(
        [references[f].normal_force_n if f in references else 0.0 for f in Foot]
    )
    rows["cop_in_sole_xy_m"].append([sensors.wrenches[f].cop_in_sole_xy_m for f in Foot])
    rows["cop_reference_in_sole_xy_m"].append(
        [references[f].cop_in_sole_xy_m if f in references else np.full(2, np.nan) for f in Foot]
    )
    rows["planned_contacts"].append(len(references))


# ---------------------------------------------------------------------------------- fits
def transition_mask(record: StepInPlaceRecord) -> np.ndarray:
    """Step 2's window (Fig. 13): from the first walking tick to the end of the first
    single support."""
    walking = np.flatnonzero(record.walking())
    mask = np.zeros(len(record.t_s), dtype=bool)
    if not len(walking):
        return mask
    start = walking[0]
    single = np.flatnonzero(record.single_support()[start:])
    if not len(single):
        return mask
    first_single = start + single[0]
    after = np.flatnonzero(~record.single_support()[first_single:])
    end = first_single + (after[0] if len(after) else len(record.t_s) - first_single)
    mask[start:end] = True
    return mask


def fit_record(record: StepInPlaceRecord, delay_ticks: int | None = None) -> dict:
    """Steps 2-7 on one run: {"delay", "zmp_walking", "lambda" (+ per axis), "force_lambda",
    "force_free_delay", "cop_lambda", "vibration"}; fits as FirstOrderFit dicts.
    ``delay_ticks`` fixes δ_d instead of step 2's fit."""
    period = record.period_s
    grid = range(MAX_DELAY_TICKS + 1)
    zmp, command = record.zmp_xy_m, record.zmp_command_xy_m
    result = {"delay": fit_first_order(zmp, command, period, transition_mask(record), grid)}
    d = result["delay"].delay_ticks if delay_ticks is None else delay_ticks
    fixed = (d,)
    single, double = record.single_support(), record.double_support()
    result["zmp_walking"] = fit_first_order(zmp, command, period, record.walking(), grid)
    result["lambda"] = fit_first_order(zmp, command, period, single, fixed)
    for axis, name in enumerate("xy"):
        result[f"lambda_{name}"] = fit_first_order(zmp[:, axis], command[:, axis], period,
                                                   single, fixed)  # fmt: skip
    forces, references = record.force_n, record.force_reference_n
    result["force_lambda"] = fit_first_order(forces, references, period, double, fixed)
    result["force_free_delay"] = fit_first_order(forces, references, period, double, grid)
    cops = record.cop_in_sole_xy_m.reshape(len(record.t_s), 4)
    cop_refs = record.cop_reference_in_sole_xy_m.reshape(len(record.t_s), 4)
    cop_mask = np.repeat(record.cop_mask(), 2, axis=1)
    result["cop_lambda"] = fit_first_order(cops, cop_refs, period, cop_mask, fixed)
    result = {key: fit.as_dict() for key, fit in result.items()}
    result["vibration"] = {
        "single_support_cop_jitter_m": jitter(record.support_cop_in_sole(), single),
        "double_support_force_difference_jitter_n": jitter(forces[:, 0] - forces[:, 1], double),
    }
    return result


def evaluate_record(record: StepInPlaceRecord, values: dict) -> dict:
    """How the given Table I values predict a run (no fitting): RMS and R² of the ZMP in
    single support, the forces in double support, the CoPs in double support."""
    period, d = record.period_s, round(values["delay_s"] / record.period_s)
    cops = record.cop_in_sole_xy_m.reshape(len(record.t_s), 4)
    cop_refs = record.cop_reference_in_sole_xy_m.reshape(len(record.t_s), 4)
    cases = {
        "zmp_single_support": (record.zmp_xy_m, record.zmp_command_xy_m, values["lambda_per_s"],
                               record.single_support()),
        "force_double_support": (record.force_n, record.force_reference_n,
                                 values["force_lambda_per_s"], record.double_support()),
        "cop_double_support": (cops, cop_refs, values["cop_lambda_per_s"],
                               np.repeat(record.cop_mask(), 2, axis=1)),
    }  # fmt: skip
    return {
        name: dataclasses.asdict(evaluate_first_order(y, r, lam, d, period, mask))
        for name, (y, r, lam, mask) in cases.items()
    }


def identified_values(fits: dict, start=None) -> dict:
    """The Table I values of a fit_record result; K_a and K_z are those of the ``start``
    robot's run (default: the guideline's step 1)."""
    control = start.force_control if start is not None else None
    return {
        "lambda_per_s": fits["lambda"]["lambda_per_s"],
        "delay_s": fits["lambda"]["delay_s"],
        "force_lambda_per_s": fits["force_lambda"]["lambda_per_s"],
        "cop_lambda_per_s": fits["cop_lambda"]["lambda_per_s"],
        "admittance_gain": GUIDELINE_ADMITTANCE_GAIN
        if control is None
        else control.admittance_gain,
        "ffdc_gain": GUIDELINE_FFDC_GAIN if control is None else control.ffdc_gain,
    }


# ------------------------------------------------------------------------- the procedure
def agrees(values: dict, refit: dict, tolerance: float = REFIT_TOLERANCE) -> bool:
    """Step 8: the refit λ and λ_f of a run are within ``tolerance`` (relative) of the values
    the run used."""
    keys = ("lambda_per_s", "force_lambda_per_s")
    return all(abs(refit[k] - values[k]) <= tolerance * values[k] for k in keys)


def _verify(robot, values: dict, max_refits: int, run) -> tuple[list[dict], list, dict]:
    """Step 8: verification runs with ``values``, each refit (δ_d kept) replacing them
    until they agree (:func:`agrees`) or ``max_refits`` refits were run: (rounds as JSON,
    the runs, the values of the last run)."""
    rounds, runs = [], []
    while True:
        record = run(with_parameters(robot, **values))
        check = fit_record(record, delay_ticks=round(values["delay_s"] / record.period_s))
        refit = {**values, **{k: v for k, v in identified_values(check).items()
                              if k in ("lambda_per_s", "force_lambda_per_s",
                                       "cop_lambda_per_s")}}  # fmt: skip
        converged = agrees(values, refit)
        rounds.append({"settings": record.settings, "fell": record.fell, "values": values,
                       "prediction": evaluate_record(record, values), "fits": check,
                       "refit": refit, "agrees": converged})  # fmt: skip
        runs.append(record)
        if converged or record.fell or len(rounds) > max_refits:
            return rounds, runs, values
        values = refit


def identify(
    robot,
    duration_s: float = 20.0,
    robot_file=None,
    progress: bool = False,
    max_attempts: int = 3,
    terrain: Terrain | None = None,
    start=None,
    max_refits: int = 3,
) -> tuple[dict, list[list[StepInPlaceRecord]]]:
    """Steps 1-8 (module docstring) on ``terrain`` (default flat; the paper re-identified λ
    and K_z for its compliant mattress, Sec. VII-D): the identification result (JSON-ready)
    and, per attempt, its runs (the identification run first, then the verification runs).

    Each attempt: a run from the ``start`` robot's Table I values (default: step 1's,
    :func:`guideline_start`; K_a of the attempt, K_z of ``start``), the fits of steps 2-7,
    then step 8's verification runs, refined up to ``max_refits`` times (0: one
    verification run, the values of the identification run). Step 4: if a run falls or the
    support sole vibrates (CoP jitter above VIBRATION_LIMIT_M), K_a doubles and the attempt
    repeats, up to ``max_attempts``."""
    start = guideline_start(robot) if start is None else start
    gain = start.force_control.admittance_gain
    result: dict = {"robot": robot.name, "terrain": dict((terrain or Terrain()).__dict__),
                    "attempts": []}  # fmt: skip
    runs: list[list[StepInPlaceRecord]] = []

    def run(robot_of_run) -> StepInPlaceRecord:
        return record_step_in_place(robot_of_run, duration_s, robot_file=robot_file,
                                    progress=progress, terrain=terrain)  # fmt: skip

    for _ in range(max_attempts):
        first_robot = with_parameters(start, admittance_gain=gain)
        first = run(first_robot)
        fits = fit_record(first)
        identified = identified_values(fits, first_robot)
        rounds, checks, values = _verify(robot, identified, max_refits, run)
        jitters = [fits["vibration"]["single_support_cop_jitter_m"]]
        jitters += [r["fits"]["vibration"]["single_support_cop_jitter_m"] for r in rounds]
        vibration = max(jitters)
        fell = first.fell or any(r["fell"] for r in rounds)
        accepted = not fell and vibration <= VIBRATION_LIMIT_M
        result["attempts"].append({
            "admittance_gain": gain, "identified": values, "accepted": accepted,
            "converged": rounds[-1]["agrees"], "first_fit": identified,
            "identification_run": {"settings": first.settings, "fell": first.fell,
                                   "fits": fits},
            "verification_runs": rounds, "verification_run": rounds[-1],
        })  # fmt: skip
        runs.append([first, *checks])
        if progress:
            state = "accepted" if accepted else "vibrates or falls: K_a doubles"
            print(f"  K_a={gain:g}: lambda={identified['lambda_per_s']:.1f}/s, delay="
                  f"{values['delay_s']:.3f} s, refined in {len(rounds)} run(s) to lambda="
                  f"{values['lambda_per_s']:.1f}/s (converged: {rounds[-1]['agrees']}), "
                  f"CoP jitter {1e3 * vibration:.2f} mm: {state}", file=sys.stderr)  # fmt: skip
        if accepted:
            break
        gain *= 2.0
    last = result["attempts"][-1]
    result["identified"] = last["identified"]
    result["accepted"] = last["accepted"]
    result["converged"] = last["converged"]
    return result, runs


def _source_fits(attempt: dict) -> dict:
    """The fits the attempt's values come from: the identification run's, or the refit of
    the verification run before the last (step 8)."""
    rounds = attempt.get("verification_runs", [])
    return rounds[-2]["fits"] if len(rounds) > 1 else attempt["identification_run"]["fits"]


def yaml_snippet(result: dict) -> str:
    """The identified values as the robot file's sections, with how each was measured."""
    v = result["identified"]
    attempt = result["attempts"][-1]
    fits = _source_fits(attempt)
    vibration = attempt["identification_run"]["fits"]["vibration"]
    delay_ticks = attempt["identification_run"]["fits"]["delay"]["delay_ticks"]

    def quality(name: str, scale: float, unit: str) -> str:
        f = fits[name]
        return f"RMS {scale * f['rms']:.1f} {unit}, R2 {f['r_squared']:.3f}"

    return "\n".join([
        "    zmp_model:",
        f"      lambda_per_s: {v['lambda_per_s']:.1f}  # (19) vs the measured ZMP in single "
        f"support ({quality('lambda', 1e3, 'mm')})",
        f"      delay_s: {v['delay_s']:.3f}  # Fig. 13: best delay at the transition into "
        f"walking, {delay_ticks} control periods",
        "    force_distribution:",
        f"      force_lambda_per_s: {v['force_lambda_per_s']:.1f}  # (55) vs the measured Fz "
        f"in double support ({quality('force_lambda', 1.0, 'N')})",
        f"      cop_lambda_per_s: {v['cop_lambda_per_s']:.1f}  # (53) vs the measured CoPs "
        f"in double support ({quality('cop_lambda', 1e3, 'mm')})",
        "    force_control:",
        f"      ffdc_gain: {v['ffdc_gain']:g}  # K_z of the runs, kept (f_L - f_R jitter "
        f"{vibration['double_support_force_difference_jitter_n']:.0f} N in double support)",
        f"      admittance_gain: {v['admittance_gain']:g}  # step 4: doubled until the "
        f"support sole's CoP jitter < 1 mm ({1e3 * vibration['single_support_cop_jitter_m']:.2f}"
        f" mm)",
    ])  # fmt: skip
