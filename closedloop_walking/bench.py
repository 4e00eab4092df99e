"""Benchmarks: median and p95 time of one component update over a recorded walking episode.

``mpc``: one IS-MPC update (vector updates + solve, constant blocks already built, warm
started), replayed on the inputs recorded from a closed-loop pendulum walk.
``force_distribution``: one double-support update of (57)-(59) on the same walk.
``feasibility``: one update of the Sec. IV solver on the same walk with the DCM moved 3-6 cm
in a random direction (timed when the four QPs run); the feasible fast path apart.
``physics``: one MuJoCo step of the robot standing, and the Simulator's own rate.
``wbc``: one whole-body QP tick while stepping in place (:mod:`closedloop_walking.wbc_bench`).
``graph``: the walk's real-time factor in process and over DDS (lockstep).
``realtime``: the split graph running free at 1× wall clock: ticks on time, sensor-to-command
and IS-MPC answer latencies (:mod:`closedloop_walking.realtime_bench`).
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from closedloop_walking.core.ismpc import IsMpc
from closedloop_walking.core.schemes import PendulumController
from closedloop_walking.core.zmp_dynamics import ZmpModel
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode

COMPONENTS = (
    "mpc", "force_distribution", "feasibility", "physics", "wbc", "graph", "realtime", "video",
)  # fmt: skip


def record_mpc_inputs(robot, duration_s: float = 20.0) -> list[tuple]:
    """(state, plan) of every IS-MPC update of a closed-loop walk at 0.2 m/s."""
    controller = PendulumController("closed-loop", robot)
    recorded: list[tuple] = []
    solve = controller.mpc.solve

    def recording_solve(state, plan, external_force=None):
        recorded.append((state, plan))
        return solve(state, plan, external_force)

    controller.mpc.solve = recording_solve
    spec = EpisodeSpec(robot=robot, scheme="closed-loop", vx_mps=0.2, duration_s=duration_s)
    episode = run_episode(spec, controller=controller)
    if episode.summary["fell"]:
        raise RuntimeError("the recorded benchmark walk fell; the benchmark would be meaningless")
    return recorded


def bench_mpc(robot, repeat: int = 3) -> dict:
    """Replay the recorded updates ``repeat`` times through a fresh IS-MPC."""
    inputs = record_mpc_inputs(robot)
    model = ZmpModel(robot.zmp_model.lambda_per_s, robot.zmp_model.delay_s)
    mpc = IsMpc(robot.mpc, robot.omega_per_s, model, robot.feet, robot.steps)
    samples = []
    for _ in range(repeat):
        for state, plan in inputs:
            start = time.perf_counter()
            mpc.solve(state, plan)
            samples.append(1e3 * (time.perf_counter() - start))
    return timings("mpc", robot, samples) | {
        "qp_size": {"variables": mpc.n_var, "equalities": 2, "inequalities": 2 * mpc.n + 2 * mpc.m},
    }


def bench_force_distribution(robot, repeat: int = 3) -> dict:
    """Replay a recorded walk: each IS-MPC update (not timed) feeds one force-distribution
    update (timed, double support only; single support has no QP), state carried across Δt."""
    from closedloop_walking.core.force_distribution import (
        ContactPhase,
        ForceDistribution,
        ForceDistributionInput,
        planned_zmp_samples,
    )
    from closedloop_walking.core.force_distribution_models import ContactModelState

    model = ZmpModel(robot.zmp_model.lambda_per_s, robot.zmp_model.delay_s)
    mpc = IsMpc(robot.mpc, robot.omega_per_s, model, robot.feet, robot.steps)
    distribution = ForceDistribution(robot)
    inputs = []
    for state, plan in record_mpc_inputs(robot):
        solution = mpc.solve(state, plan)
        zmp = planned_zmp_samples(
            state.zmp_xy_m, state.zmp_command_xy_m, solution.inputs_xy_m, model,
            robot.mpc.dt_s, distribution.zmp_samples,
        )  # fmt: skip
        phase = ContactPhase.from_plan(solution.plan, state.t_s)
        inputs.append((state.t_s, phase, zmp, solution.zmp_reference_xy_m))
    samples = []
    for _ in range(repeat):
        model_state = ContactModelState.standing(robot.body.mass_kg)
        for t_s, phase, zmp, reference in inputs:
            request = ForceDistributionInput(
                t_s, phase, zmp, reference, model_state, robot.body.mass_kg
            )
            start = time.perf_counter()
            result = distribution.solve(request)
            elapsed_ms = 1e3 * (time.perf_counter() - start)
            model_state = result.next_state
            if result.double_support:
                samples.append(elapsed_ms)
    n = distribution.n
    return timings("force_distribution", robot, samples) | {
        "qp_size": {"variables": 4 * n, "equalities": 0, "inequalities": 4 * n},
    }


def bench_feasibility(robot, repeat: int = 3, push_m: tuple[float, float] = (0.03, 0.06)) -> dict:
    """Replay the recorded walk through the feasibility solver: timed with the measured DCM
    (feasible: no QP) and with the DCM moved 3-6 cm in a seeded random direction (timed
    when the four BCD QPs run, i.e. when the plan had to change)."""
    from closedloop_walking.core.feasibility import FeasibilitySolver

    solver = FeasibilitySolver(robot.omega_per_s, robot.feet, robot.steps)
    rng = np.random.default_rng(0)
    inputs = []
    for state, plan in record_mpc_inputs(robot):
        if plan.is_standing_plan or state.t_s >= plan.end_s:
            continue
        dcm = state.com_xy_m + state.com_velocity_xy_mps / robot.omega_per_s
        angle = rng.uniform(0.0, 2.0 * np.pi)
        pushed = dcm + rng.uniform(*push_m) * np.array([np.cos(angle), np.sin(angle)])
        inputs.append((state.t_s, plan, dcm, pushed))
    pushed_ms, feasible_ms = [], []
    for _ in range(repeat):
        for t_s, plan, dcm, pushed in inputs:
            for point, samples, changes in ((dcm, feasible_ms, False), (pushed, pushed_ms, True)):
                start = time.perf_counter()
                result = solver.solve(plan, t_s, point)
                elapsed_ms = 1e3 * (time.perf_counter() - start)
                if result.changed == changes:
                    samples.append(elapsed_ms)
    return timings("feasibility", robot, pushed_ms) | {
        "feasible_input_median_ms": float(np.median(feasible_ms)),
        "feasible_input_samples": len(feasible_ms),
    }


def bench_physics(robot, seconds: float = 10.0, block: int = 100) -> dict:
    """Time ``mj_step`` in blocks of ``block`` steps over ``seconds`` of standing, then the
    Simulator's own step over the same duration."""
    import mujoco

    from sim_bridge.simulator import Simulator

    sim = Simulator(robot, physics_dt_s=0.001)
    model, data = sim.model, sim.data
    samples = []
    for _ in range(round(seconds * 1000 / block)):
        start = time.perf_counter()
        for _ in range(block):
            mujoco.mj_step(model, data)
        samples.append(1e3 * (time.perf_counter() - start) / block)
    sim.reset()
    ticks = round(seconds * 1e9 / sim.control_period_ns)
    start = time.perf_counter()
    for _ in range(ticks):
        sim.step()
    simulator_steps_per_s = ticks * sim.steps_per_control / (time.perf_counter() - start)
    steps_per_s = 1e3 / float(np.median(samples))
    return timings("physics", robot, samples) | {
        "physics_dt_s": 0.001,
        "physics_steps_per_s": steps_per_s,
        "real_time_factor": steps_per_s * 0.001,
        "simulator_steps_per_s": simulator_steps_per_s,
        "simulator_real_time_factor": simulator_steps_per_s * 0.001,
        "warnings": sim.warnings(),
    }


def bench_graph(robot, repeat: int = 3, duration_s: float = 10.0) -> dict:
    """Real-time factor of the walk (0.2 m/s, ``duration_s`` of sim time) in process and over
    DDS (bringup, split and single-node graphs), the three alternated ``repeat`` times on the
    same machine; ``median_ms``: the split graph's wall time per control tick."""
    import io

    from closedloop_walking.bringup import BringupSpec, run_bringup
    from closedloop_walking.core.config import robot_config_path
    from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation

    params_file = robot_config_path(robot.name)
    factors: dict[str, list[float]] = {"in_process": [], "dds_split": [], "dds_single": []}
    for _ in range(repeat):
        spec = SimulationSpec(robot=robot, vx_mps=0.2, duration_s=duration_s)
        factors["in_process"].append(run_simulation(spec).summary["real_time_factor"])
        for graph in ("split", "single"):
            bringup = BringupSpec(robot, params_file, duration_s, 0.2, graph=graph)
            code, summary = run_bringup(bringup, out=io.StringIO())
            if code != 0:
                raise RuntimeError(f"bringup --graph {graph} failed: {summary.get('died')}")
            factors[f"dds_{graph}"].append(summary["real_time_factor"])
    tick_s = robot.force_control.wbc_period_s
    result = timings("graph", robot, [1e3 * tick_s / f for f in factors["dds_split"]])
    result |= {
        "real_time_factors": factors,
        "real_time_factor_medians": {k: float(np.median(v)) for k, v in factors.items()},
        "duration_s": duration_s,
    }
    return result


def bench_video(robot, repeat: int = 2, duration_s: float = 6.0) -> dict:
    """What ``simulate --video`` (640x480, 30 fps) costs: the walk (0.2 m/s, ``duration_s``
    of sim time) without and with the video, alternated ``repeat`` times on the same
    machine. ``median_ms``: the median over the video runs of their median wall time per
    rendered frame (drawing it and handing it to ffmpeg); ``render_fractions``: the share
    of each video run's wall time spent so; ``wall_overheads``: each video run's wall time
    over the plain run before it, minus 1."""
    import tempfile

    from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
    from closedloop_walking.humanoid.video import VideoSpec

    spec = SimulationSpec(robot=robot, vx_mps=0.2, duration_s=duration_s)
    frame_ms: list[float] = []
    fractions, overheads = [], []
    with tempfile.TemporaryDirectory() as scratch:
        for i in range(repeat):
            start = time.perf_counter()
            run_simulation(spec)
            plain_s = time.perf_counter() - start
            start = time.perf_counter()
            video = VideoSpec(Path(scratch) / f"walk{i}.mp4")
            entry = run_simulation(spec, video=video).summary["video"]
            overheads.append((time.perf_counter() - start) / plain_s - 1.0)
            fractions.append(entry["render_fraction"])
            frame_ms.append(entry["frame_ms"]["median"])
    return timings("video", robot, frame_ms) | {
        "width": video.width, "height": video.height, "fps": video.fps,
        "duration_s": duration_s, "render_fractions": fractions,
        "render_fraction_median": float(np.median(fractions)),
        "wall_overheads": overheads, "gl_backend": entry["gl_backend"],
    }  # fmt: skip


def timings(component: str, robot, samples_ms: list[float]) -> dict:
    a = np.array(samples_ms)
    return {
        "component": component,
        "robot": robot.name,
        "median_ms": float(np.median(a)),
        "p95_ms": float(np.percentile(a, 95)),
        "samples": len(a),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
    }


def _bench_wbc(robot) -> dict:
    from closedloop_walking.wbc_bench import bench_wbc

    return bench_wbc(robot)


def _bench_realtime(robot, out_dir: Path, **realtime) -> dict:
    from closedloop_walking.realtime_bench import bench_realtime

    return bench_realtime(robot, out_dir, **realtime)


def run_bench(component: str, robot, out_dir: Path, realtime: dict | None = None) -> dict:
    """``component``'s figures, also written to ``out_dir``/bench.json; ``realtime``: keyword
    arguments of :func:`~closedloop_walking.realtime_bench.bench_realtime` (its rate and
    latency compensation) for the ``realtime`` component."""
    if component not in COMPONENTS:
        raise ValueError(f"unknown component {component!r}; expected one of {COMPONENTS}")
    bench = {
        "mpc": bench_mpc,
        "force_distribution": bench_force_distribution,
        "feasibility": bench_feasibility,
        "physics": bench_physics,
        "wbc": _bench_wbc,
        "graph": bench_graph,
        "realtime": lambda robot: _bench_realtime(robot, out_dir, **(realtime or {})),
        "video": bench_video,
    }[component]
    result = bench(robot)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    return result
