"""One pendulum walking episode: plant + controller of a scheme, with its metrics.

The controller runs at the robot's whole-body period δ (the MPC every Δt); the plant at
1 ms. Everything is seeded and driven by integer tick counts, so an episode is
reproducible bit for bit.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from closedloop_walking.core.external_forces import known_disturbance
from closedloop_walking.core.footstep_planner import VelocityCommand
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.ismpc import ExternalForce
from closedloop_walking.core.schemes import PendulumController, PendulumMeasurement
from closedloop_walking.core.support_polygon import distance_outside_polygon, support_polygon
from closedloop_walking.core.walking import WalkingLayer
from closedloop_walking.core.zmp_constraints import rectangle_violation, zmp_rectangle_half_size
from closedloop_walking.pendulum.feet import FootReferences
from closedloop_walking.pendulum.gait import stance_at, velocity_plan
from closedloop_walking.pendulum.plant import PendulumPlant, PlantParams, Push, SensorNoise

PHYSICS_DT_S = 0.001
FALL_COM_OUTSIDE_SUPPORT_M = 0.25  # CoM this far outside the soles: the pendulum is lost


@dataclass(frozen=True)
class EpisodeSpec:
    """What to run. ``plant_lambda_per_s`` / ``plant_delay_s`` default to the robot's model."""

    robot: object  # RobotConfig
    scheme: str = "closed-loop"
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    wz_radps: float = 0.0
    duration_s: float = 10.0
    pushes: tuple[Push, ...] = ()
    plant_lambda_per_s: float | None = None
    plant_delay_s: float | None = None
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = 0
    start_s: float = 0.5
    n_steps: int | None = None  # default: as many as fit, then stop standing before the end
    single_support_s: float | None = None
    double_support_s: float | None = None
    pushes_known: bool = False  # the closed-loop IS-MPC is told the pushes, (39)-(40)
    recovery: bool = False  # step when standing becomes infeasible (Sec. IV-E)
    adapt: bool = False  # re-plan step positions and timings every Δt (Sec. IV)
    # per-foot references in double support (Sec. V-A); the plant's ZMP is then the
    # force-weighted CoP of its two modelled feet (56)
    force_distribution: bool = False
    # re-plan the footsteps every Δt with the velocity-command planner (the command holds
    # until ``stop_s``, default 3 s before the end, then zero) instead of a fixed plan
    planner: bool = False
    stop_s: float | None = None
    recovery_margin_m: float = 0.0  # trigger this far inside the standing region [m]

    def plan(self) -> FootstepPlan:
        """The reference footstep plan of the episode (walk, then stop standing)."""
        r = self.robot
        ss = self.single_support_s or r.steps.nominal_single_support_s
        ds = self.double_support_s or r.steps.nominal_double_support_s
        stance = stance_at(0.0, 0.0, 0.0, r.steps.lateral_offset_m)
        moving = any(abs(v) > 0.0 for v in (self.vx_mps, self.vy_mps, self.wz_radps))
        n = self.n_steps
        if n is None:
            n = (
                max(int((self.duration_s - self.start_s - 2.0) // (ss + ds)) - 1, 0)
                if moving
                else 0
            )
        return velocity_plan(
            stance,
            self.start_s,
            self.vx_mps,
            self.vy_mps,
            self.wz_radps,
            n,
            ss,
            ds,
            r.steps.lateral_offset_m,
        )


@dataclass
class Episode:
    """Result: ``summary`` (JSON-able) and ``series`` (arrays over control ticks)."""

    summary: dict
    series: dict[str, np.ndarray]
    plan: FootstepPlan


def run_episode(
    spec: EpisodeSpec, progress: bool = False, controller: PendulumController | None = None
) -> Episode:
    """Run the episode; stops early if the pendulum falls. ``controller`` defaults to a new
    one for ``spec.scheme`` (pass one to instrument it)."""
    robot = spec.robot
    controller = controller or PendulumController(spec.scheme, robot, adapt=spec.adapt)
    period = controller.period
    physics_per_tick = round(period / PHYSICS_DT_S)
    if abs(physics_per_tick * PHYSICS_DT_S - period) > 1e-12:
        raise ValueError(f"δ={period} s is not a multiple of the plant's {PHYSICS_DT_S} s")
    fd_config = robot.force_distribution
    plant = PendulumPlant(
        PlantParams(
            omega_per_s=robot.omega_per_s,
            mass_kg=robot.body.mass_kg,
            zmp_lambda_per_s=spec.plant_lambda_per_s or robot.zmp_model.lambda_per_s,
            zmp_delay_s=robot.zmp_model.delay_s
            if spec.plant_delay_s is None
            else spec.plant_delay_s,
            sole_length_m=robot.feet.sole_length_m,
            sole_width_m=robot.feet.sole_width_m,
            physics_dt_s=PHYSICS_DT_S,
            noise=spec.noise,
            seed=spec.seed,
            cop_lambda_per_s=fd_config.cop_lambda_per_s if spec.force_distribution else None,
            force_lambda_per_s=fd_config.force_lambda_per_s if spec.force_distribution else None,
        ),
        com_xy_m=np.zeros(2),
        zmp_xy_m=np.zeros(2),
        pushes=spec.pushes,
    )
    layer = WalkingLayer(
        robot, spec.plan(), spec.scheme, adapt=spec.adapt, recovery=spec.recovery,
        recovery_margin_m=spec.recovery_margin_m, force_distribution=spec.force_distribution,
        planner=spec.planner, controller=controller,
    )  # fmt: skip
    stop_s = spec.duration_s - 3.0 if spec.stop_s is None else spec.stop_s
    plan = layer.plan
    foot_references = None
    recoveries: list[dict] = []
    half_zmp = zmp_rectangle_half_size(robot.feet.zmp_rect_x_m, robot.feet.zmp_rect_y_m)
    n_ticks = round(spec.duration_s / period)
    rows: dict[str, list] = {k: [] for k in _SERIES}
    mpc_ms: list[float] = []
    failures: list[str] = []
    relaxed = 0  # updates solved with (36) relaxed (IsMpc._relaxed)
    dcm_errors: list[float] = []
    predicted_dcm = None
    fell = False
    touchdowns, previous_contacts = 0, 2
    wall_start = time.perf_counter()
    next_report = 5.0
    for tick in range(n_ticks):
        t = tick * period
        measured = plant.measure()
        m = PendulumMeasurement(
            t, measured.com_xy_m, measured.com_velocity_xy_mps, measured.zmp_xy_m
        )
        runs_mpc = controller.clock.due(t)
        start = time.perf_counter()
        known = _known_push(spec, t, robot) if spec.pushes_known and runs_mpc else None
        moving = t < stop_s
        command = VelocityCommand(
            spec.vx_mps if moving else 0.0, spec.vy_mps if moving else 0.0,
            spec.wz_radps if moving else 0.0,
        )  # fmt: skip
        out = layer.step(m, command, known)
        if out.recovery is not None:
            recoveries.append(
                {
                    "t_s": t,
                    "support": out.recovery.support.value,
                    "frontal": bool(out.recovery.frontal),
                    "feasible": bool(out.recovery.result.feasible),
                }
            )
        if out.updated and out.solution is not None and layer.distribution is not None:
            foot_references = _foot_references(out.feet)
        elapsed = time.perf_counter() - start
        plan = out.plan
        if out.solution is not None:
            mpc_ms.append(1e3 * elapsed)
            relaxed += out.solution.stability_slack is not None
            if predicted_dcm is not None:
                dcm_errors.append(float(np.linalg.norm(plant.state().dcm_xy_m - predicted_dcm)))
            nxt = out.solution.next_state
            predicted_dcm = nxt[0] + nxt[1] / robot.omega_per_s
        elif runs_mpc and out.error:
            failures.append(f"t={t:.3f} s: {out.error}")
            predicted_dcm = None
        truth = plant.state()
        w, yaw, growth = plan.zmp_rectangles(np.array([t]))
        centre = w @ plan.points_xy()
        half = np.maximum(half_zmp + growth, 0.25 * half_zmp)
        contacts = [c.pose for c in plan.contacts_at(t)]
        touchdowns += previous_contacts == 1 and len(contacts) == 2
        previous_contacts = len(contacts)
        polygon = support_polygon(contacts, robot.feet.sole_length_m, robot.feet.sole_width_m)
        outside = 0.0
        for _ in range(physics_per_tick):
            now = plan.contacts_at(plant.t_s)
            plant.step(
                out.zmp_command_xy_m, [c.pose for c in now], [c.foot for c in now],
                foot_references,
            )  # fmt: skip
            outside = max(outside, plant.last_zmp_outside_support_m)
        _record(
            rows,
            t,
            truth,
            m,
            out,
            centre[0],
            yaw[0],
            rectangle_violation(truth.zmp_xy_m[None], centre, yaw, half)[0],
            outside,
            controller,
            robot.omega_per_s,
        )
        if distance_outside_polygon(truth.com_xy_m, polygon) > FALL_COM_OUTSIDE_SUPPORT_M:
            fell = True
            break
        if progress and time.perf_counter() - wall_start > next_report:
            print(f"  {spec.scheme}: t={t:.1f}/{spec.duration_s:.1f} s", file=sys.stderr)
            next_report += 5.0
    series = {k: np.array(v) for k, v in rows.items()}
    final = plant.state()
    target = plan.final_stance().midpoint_xy if plan.ends_standing else plan.points_xy()[-1]
    summary = {
        "scheme": spec.scheme,
        "robot": robot.name,
        "fell": fell,
        "duration_s": float(series["t_s"][-1] + period) if len(series["t_s"]) else 0.0,
        "max_zmp_violation_m": float(series["zmp_violation_m"].max(initial=0.0)),
        "max_zmp_outside_sole_m": float(series["zmp_outside_sole_m"].max(initial=0.0)),
        "max_dcm_error_m": float(max(dcm_errors, default=0.0)),
        "steps": touchdowns,
        "mpc_ms": _stats(mpc_ms),
        "mpc_failures": len(failures),
        "first_failure": failures[0] if failures else None,
        "relaxed_updates": relaxed,
        "final_com_xy_m": final.com_xy_m.tolist(),
        "final_dcm_xy_m": final.dcm_xy_m.tolist(),
        "commanded_final_xy_m": np.asarray(target).tolist(),
        "plant_lambda_per_s": plant.params.zmp_lambda_per_s,
        "plant_delay_s": plant.params.zmp_delay_s,
        "model_lambda_per_s": controller.mpc.model.lambda_per_s,
        "model_delay_s": controller.mpc.model.delay_s,
        "pushes": [p.__dict__ for p in spec.pushes],
        "seed": spec.seed,
        "recoveries": recoveries,
        "adapt": spec.adapt,
        "force_distribution": spec.force_distribution,
    }
    return Episode(summary=summary, series=series, plan=plan)


_SERIES = (
    "t_s",
    "com_xy_m",
    "dcm_xy_m",
    "zmp_xy_m",
    "zmp_measured_xy_m",
    "zmp_command_xy_m",
    "mpc_reference_xy_m",
    "zmp_centre_xy_m",
    "zmp_yaw_rad",
    "zmp_violation_m",
    "zmp_outside_sole_m",
    "mode",
)


def _record(rows, t, truth, m, out, centre, yaw, violation, outside, controller, omega) -> None:
    sol = controller.solution
    rows["t_s"].append(t)
    rows["com_xy_m"].append(truth.com_xy_m)
    rows["dcm_xy_m"].append(truth.dcm_xy_m)
    rows["zmp_xy_m"].append(truth.zmp_xy_m)
    rows["zmp_measured_xy_m"].append(m.zmp_xy_m)
    rows["zmp_command_xy_m"].append(out.zmp_command_xy_m)
    rows["mpc_reference_xy_m"].append(
        sol.references_xy_m[0] if sol is not None else out.zmp_command_xy_m
    )
    rows["zmp_centre_xy_m"].append(centre)
    rows["zmp_yaw_rad"].append(yaw)
    rows["zmp_violation_m"].append(violation)
    rows["zmp_outside_sole_m"].append(outside)
    rows["mode"].append(out.mode.value)


def _foot_references(feet) -> FootReferences | None:
    """The plant's per-foot references from the force distribution of this update (Sec.
    V-A): None in single support, where the ZMP reference goes to the support foot."""
    if feet is None:
        return None
    left, right = feet.left, feet.right
    return FootReferences(
        left.cop_reference_xy_m[0], right.cop_reference_xy_m[0],
        float(left.force_reference_n[0]), float(right.force_reference_n[0]),
    )  # fmt: skip


def _known_push(spec: EpisodeSpec, t_s: float, robot) -> ExternalForce | None:
    """The pushes acting at ``t_s``, for the rest of their duration, as (40) sees them."""
    for push in spec.pushes:
        remaining = push.start_s + push.duration_s - t_s
        if push.start_s <= t_s + 1e-9 and remaining > robot.zmp_model.delay_s:
            force = np.array([push.force_x_n, push.force_y_n, 0.0])
            point = np.array([0.0, 0.0, robot.body.com_height_m])  # at the CoM, (8)
            return known_disturbance(
                robot.body.mass_kg, robot.body.com_height_m, point, force, remaining
            )
    return None


def _stats(samples_ms: list[float]) -> dict:
    if not samples_ms:
        return {"median": None, "p95": None, "samples": 0}
    a = np.array(samples_ms)
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "samples": len(a)}
