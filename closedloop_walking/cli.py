"""The ``closedloop-walking`` command line: pendulum experiments and benchmarks.

Subcommands: ``toy`` (Sec. III-A), ``lipm`` (one pendulum walk), ``lipm-sweep`` (largest
survived push per scheme, direction and gait phase), ``feasibility-plot`` (Fig. 6), ``bench``
(component timings), ``sim-check`` (a MuJoCo humanoid standing under PD), ``simulate`` (the
humanoid closed loop), ``identify`` (Sec. VII-A in simulation), ``push-sweep`` (the
humanoid's largest survived push per scheme, direction and gait phase), ``cadence-sweep``
(Sec. VI-B: shorter and shorter steps until each scheme falls), ``tune-stabilizer`` (the
baselines' stabilizer gains by coordinate search), ``terrain-sweep`` (how many seeded uneven
floors it walks, per obstacle height), ``bringup`` (the node graph as processes over DDS),
``plot``, ``summary`` and ``video`` (the plots, the summary and the MP4 of ``simulate`` from a
recorded bag), ``demo`` (what ``make run`` runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from closedloop_walking.bench import COMPONENTS
from closedloop_walking.core.config import ConfigError, available_robots, load_robot_config
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.pendulum.plant import Push, SensorNoise

TERRAIN_HELP = "flat, uneven[:H_m], bumpy[:H_m[,L_m]], slope[:DEG] or soft[:K[,B]]"


def _push(text: str) -> Push:
    """``T:FX,FY:DUR`` → a push of (FX, FY) [N] from T [s] for DUR [s]."""
    try:
        start, force, duration = text.split(":")
        fx, fy = (float(v) for v in force.split(","))
        return Push(float(start), float(duration), fx, fy)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"push {text!r}: expected T:FX,FY:DUR ({exc})") from exc


def _noise(text: str) -> SensorNoise:
    """``ZMP`` or ``COM,COM_VEL,ZMP`` standard deviations [m], [m/s], [m]."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"noise {text!r}: {exc}") from exc
    if len(values) == 1:
        return SensorNoise(zmp_m=values[0])
    if len(values) == 3:
        return SensorNoise(com_m=values[0], com_velocity_mps=values[1], zmp_m=values[2])
    raise argparse.ArgumentTypeError(f"noise {text!r}: give ZMP or COM,COM_VEL,ZMP")


def _tune_push(text: str) -> tuple[str, float]:
    """``DIRECTION:IMPULSE`` → (walking push direction, impulse [N s])."""
    direction, _, impulse = text.rpartition(":")
    try:
        return direction, float(impulse)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"push {text!r}: expected DIRECTION:IMPULSE") from exc


def _grid_values(text: str) -> tuple[str, tuple[float, ...]]:
    """``NAME=V1,V2`` → (gain name, its grid values)."""
    name, _, values = text.partition("=")
    try:
        return name, tuple(float(v) for v in values.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"grid {text!r}: expected NAME=V1,V2,...") from exc


def _phases(text: str) -> tuple[float, ...]:
    """``0,0.25`` → (0.0, 0.25): gait-cycle phases."""
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"phases {text!r}: expected numbers") from exc


SCHEMES_HELP = f"all (default), or comma-separated schemes of {', '.join(SCHEMES)}"


def _schemes(text: str) -> tuple[str, ...]:
    """``all`` or comma-separated names of SCHEMES."""
    names = SCHEMES if text == "all" else tuple(n.strip() for n in text.split(","))
    unknown = [n for n in names if n not in SCHEMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown schemes {unknown}: expected {SCHEMES}")
    return names


def _robot(args):
    return load_robot_config(args.robot_config or args.robot)


def _with_model(robot, lambda_per_s: float | None, delay_s: float | None):
    """The robot with its ZMP model (19) overridden."""
    if lambda_per_s is None and delay_s is None:
        return robot
    model = dataclasses.replace(
        robot.zmp_model,
        lambda_per_s=robot.zmp_model.lambda_per_s if lambda_per_s is None else lambda_per_s,
        delay_s=robot.zmp_model.delay_s if delay_s is None else delay_s,
    )
    return dataclasses.replace(robot, zmp_model=model)


def _write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, default=float) + "\n")


# ---------------------------------------------------------------------------------- toy
def cmd_toy(args) -> int:
    from closedloop_walking.pendulum.toy import write_toy

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = write_toy(out)
    for name, case in result.items():
        state = "diverged" if case["diverged"] else "bounded"
        print(f"{name:18s} final DCM - ZMP = {case['final_dcm_minus_zmp_m']:+.3e} m  ({state})")
    print(f"wrote {out / 'toy.json'} and the Fig. 2/3 plots in {out}")
    return 0


# --------------------------------------------------------------------------------- lipm
def _walk_spec(robot, args, scheme: str, pushes=()):
    from closedloop_walking.pendulum.episode import EpisodeSpec

    standing = getattr(args, "standing", False)
    return EpisodeSpec(
        robot=robot,
        scheme=scheme,
        vx_mps=0.0 if standing else args.vx,
        vy_mps=0.0 if standing else args.vy,
        wz_radps=0.0 if standing else args.wz,
        duration_s=args.duration,
        pushes=tuple(pushes),
        plant_lambda_per_s=args.plant_lambda,
        plant_delay_s=args.plant_delay,
        noise=args.noise,
        seed=args.seed,
        adapt=getattr(args, "adapt", False),
        recovery=standing,
        pushes_known=getattr(args, "known_pushes", False),
        force_distribution=getattr(args, "force_distribution", False),
        planner=getattr(args, "planner", False),
    )


def run_and_write(spec, out: Path, label: str = "") -> dict:
    """Run one pendulum episode; write summary.json, series.npz and the two plots."""
    from closedloop_walking.pendulum.episode import run_episode
    from closedloop_walking.plots import plot_dcm_zmp, plot_footsteps

    robot = spec.robot
    episode = run_episode(spec, progress=True)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "summary.json", episode.summary)
    np.savez_compressed(out / "series.npz", **episode.series)
    title = f"{robot.name}, {spec.scheme}{label}"
    plot_dcm_zmp(episode.series, title, out / "dcm_zmp.png")
    plot_footsteps(
        episode.series,
        episode.plan,
        robot.feet.sole_length_m,
        robot.feet.sole_width_m,
        title,
        out / "footsteps.png",
    )
    return episode.summary


def _print_summary(s: dict) -> None:
    mpc = s["mpc_ms"]
    timing = f"MPC {mpc['median']:.2f} ms median, {mpc['p95']:.2f} p95" if mpc["samples"] else ""
    print(
        f"{s['scheme']:28s} fell={str(s['fell']):5s} steps={s['steps']:2d} "
        f"max ZMP violation={1e3 * s['max_zmp_violation_m']:6.1f} mm "
        f"max DCM error={1e3 * s['max_dcm_error_m']:6.1f} mm  {timing}"
    )


def cmd_lipm(args) -> int:
    robot = _with_model(_robot(args), args.model_lambda, args.model_delay)
    out = Path(args.out)
    summary = run_and_write(_walk_spec(robot, args, args.scheme, args.push or ()), out)
    _print_summary(summary)
    print(f"wrote {out / 'summary.json'}, {out / 'dcm_zmp.png'}, {out / 'footsteps.png'}")
    return 0


# --------------------------------------------------------------------------- lipm-sweep
def cmd_sweep(args) -> int:
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.pendulum.sweep import SweepSetup, sweep
    from closedloop_walking.push_phases import WALKING_DIRECTIONS

    robot = _with_model(_robot(args), args.model_lambda, args.model_delay)
    try:
        setup = SweepSetup(robot=robot, vx_mps=args.vx, plant_lambda_per_s=args.plant_lambda,
                           plant_delay_s=args.plant_delay, iterations=args.iterations,
                           max_impulse_ns=args.max_impulse, adapt=args.adapt,
                           scan_step_ns=args.scan_step or None)  # fmt: skip
        directions = _directions(args.direction, WALKING_DIRECTIONS)
        schemes = args.scheme
        table = sweep(setup, schemes, directions, args.phases, args.jobs, progress=True)
    except InvalidInputError as error:
        print(f"closedloop-walking lipm-sweep: {error}", file=sys.stderr)
        return 2
    lam = args.plant_lambda or robot.zmp_model.lambda_per_s
    delay = robot.zmp_model.delay_s if args.plant_delay is None else args.plant_delay
    title = (f"{robot.name} pendulum, {args.vx:g} m/s, plant λ={lam:g}/s δ={1e3 * delay:g} ms: "
             f"0.1 s push at {args.phases} phases")  # fmt: skip
    _write_threshold_table(table, title, Path(args.out))
    return 0


def _directions(text: str, allowed: tuple[str, ...]) -> tuple[str, ...]:
    """``all`` or a comma-separated list of push directions (checked by the sweep)."""
    return allowed if text == "all" else tuple(d.strip() for d in text.split(","))


def _write_threshold_table(table: dict, title: str, out: Path) -> None:
    """``sweep.json`` and ``sweep.png`` of a phase sweep under ``out``, and its table."""
    from closedloop_walking.plots import plot_push_phases

    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "sweep.json", table)
    plot_push_phases(table, title, out / "sweep.png")
    print(f"\n{title}\n{'direction':15s} {'scheme':28s} median   minimum (largest survived)")
    for direction, rows in table.items():
        for scheme, row in rows.items():
            print(f"{direction:15s} {scheme:28s} {row['median_Ns']:6.2f}   {row['min_Ns']:6.2f} "
                  f"N s over {len(row['per_phase'])} phases")  # fmt: skip
    print(f"wrote {out / 'sweep.json'} and {out / 'sweep.png'}")


# ---------------------------------------------------------------------- feasibility-plot
def cmd_feasibility_plot(args) -> int:
    from closedloop_walking.pendulum.fig6 import write_fig6

    out = Path(args.out)
    data = write_fig6(_robot(args), out)
    for label, region in data.items():
        (cx, cy), (hx, hy) = region["centre_xy_m"], region["half_size_m"]
        print(f"{label:34s} DCM x in [{cx - hx:+.3f}, {cx + hx:+.3f}] m, "
              f"y in [{cy - hy:+.3f}, {cy + hy:+.3f}] m")  # fmt: skip
    print(f"wrote {out / 'fig6.png'} and {out / 'fig6.json'}")
    return 0


# -------------------------------------------------------------------------------- bench
def cmd_bench(args) -> int:
    from closedloop_walking.bench import run_bench

    realtime = {
        "real_time_factor": args.real_time_factor,
        "latency_compensation": args.latency_compensation,
        "latency_s": args.latency,
    }
    result = run_bench(args.component, _robot(args), Path(args.out), realtime)
    print(
        f"{result['component']} on {result['robot']}: median {result['median_ms']:.3f} ms, "
        f"p95 {result['p95_ms']:.3f} ms over {result['samples']} updates"
    )
    if "physics_steps_per_s" in result:
        print(
            f"{result['physics_steps_per_s']:.0f} physics steps/s "
            f"({result['real_time_factor']:.1f}x real time at 1 ms); Simulator.step: "
            f"{result['simulator_steps_per_s']:.0f} steps/s "
            f"({result['simulator_real_time_factor']:.1f}x)"
        )
    if "render_fraction_median" in result:
        print(
            f"video {result['width']}x{result['height']} at {result['fps']} fps: rendering "
            f"{100 * result['render_fraction_median']:.0f} % of the run's wall time (median)"
        )
    if "tick_on_time_ratio" in result:
        ratio, load = result["tick_on_time_ratio"], result["load_average"]["before"][0]
        print(f"ticks on time {ratio:.4f}; sensor-to-command latency p99 "
              f"{result['latency_ms']['p99']:.2f} ms; IS-MPC answer latency median "
              f"{result['mpc_latency_ms']['median']:.2f} ms, p99 "
              f"{result['mpc_latency_ms']['p99']:.2f} ms; load average {load:.2f}")  # fmt: skip
    if "real_time_factor_medians" in result:
        medians = result["real_time_factor_medians"]
        print("real-time factor (median): " + ", ".join(f"{k} {v:.2f}" for k, v in medians.items()))
    print(f"wrote {Path(args.out) / 'bench.json'}")
    return 0


# ---------------------------------------------------------------------------- sim-check
def cmd_sim_check(args) -> int:
    """5 s of PD holding half-sitting in MuJoCo; writes sim_check.json."""
    from closedloop_walking.core.errors import InvalidInputError
    from sim_bridge.disturbances import Push
    from sim_bridge.robot_builder import ModelBuildError
    from sim_bridge.sim_check import run_sim_check, write_sim_check
    from sim_bridge.simulator import Simulator
    from sim_bridge.terrain import Terrain

    try:
        pushes = [Push.parse(text) for text in args.push or []]
        pushes += [Push.parse(text, impulse=True) for text in args.impulse or []]
        sim = Simulator(
            _robot(args), Terrain.parse(args.terrain), seed=args.seed, robot_file=args.robot_file
        )
        result = run_sim_check(sim, duration_s=args.duration, pushes=tuple(pushes))
    except (ModelBuildError, InvalidInputError) as error:
        print(f"closedloop-walking sim-check: {error}", file=sys.stderr)
        return 2
    path = write_sim_check(result, Path(args.out))
    print(
        f"{result['robot']} on {result['terrain']} ground, {result['duration_s']:g} s: mass "
        f"{result['mass_kg']:.2f} kg, sum Fz {result['sum_fz_N']:.1f} N "
        f"(expected {result['expected_fz_N']:.1f} N), tilt {result['tilt_deg']:.2f} deg, CoP "
        f"error {result['cop_error_mm']:.2g} mm, {result['physics_steps_per_s']:.0f} physics "
        f"steps/s ({result['real_time_factor']:.1f}x real time), warnings "
        f"{result['warnings'] or 'none'}"
    )
    print(f"wrote {path}")
    return 0


# ----------------------------------------------------------------------------- simulate
def cmd_simulate(args) -> int:
    """The humanoid closed loop in MuJoCo, in one process; summary, series and plots."""
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.core.walking_controller import ControllerOptions
    from closedloop_walking.humanoid.report import summary_line, write_run
    from closedloop_walking.humanoid.simulate import SimPush, SimulationSpec, run_simulation
    from closedloop_walking.humanoid.video import VideoSpec, ViewerUnavailableError
    from sim_bridge.gl_backend import GlBackendError
    from sim_bridge.robot_builder import ModelBuildError
    from sim_bridge.terrain import Terrain

    robot = _robot(args)
    try:
        spec = SimulationSpec(
            robot=robot, scheme=args.scheme, vx_mps=args.vx, vy_mps=args.vy, wz_radps=args.wz,
            duration_s=args.duration, stop_s=args.stop,
            pushes=tuple(SimPush.parse(text) for text in args.push or []),
            terrain=Terrain.parse(args.terrain), seed=args.seed,
            options=ControllerOptions(adapt=args.adapt, recovery=args.recovery,
                                      force_distribution=args.force_distribution),
            robot_file=args.robot_file, step_in_place=args.step_in_place,
        )  # fmt: skip
        video = VideoSpec(Path(args.video)) if args.video else None
        result = run_simulation(spec, progress=True, video=video, viewer=args.viewer)
    except (ModelBuildError, InvalidInputError, GlBackendError, ViewerUnavailableError) as error:
        print(f"closedloop-walking simulate: {error}", file=sys.stderr)
        return 2
    paths = write_run(result, robot, Path(args.out))
    if "video" in result.summary:
        entry = result.summary["video"]
        paths["video"] = entry["path"]
        print(f"video: {entry['frames']} frames at {entry['fps']} fps, rendering "
              f"{100 * entry['render_fraction']:.0f} % of the run's wall time")  # fmt: skip
    print(summary_line(result.summary))
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


# ----------------------------------------------------------------------------- identify
def cmd_identify(args) -> int:
    """Sec. VII-A on step-in-place runs: identification.json and the identification plots."""
    from closedloop_walking.humanoid.identify import (
        guideline_start,
        identify,
        with_parameters,
        yaml_snippet,
    )
    from closedloop_walking.humanoid.identify_plot import plot_identification
    from sim_bridge.terrain import Terrain

    robot = _robot(args)
    start = robot if args.start == "robot" else guideline_start(robot)
    if args.ffdc_gain is not None:
        start = with_parameters(start, ffdc_gain=args.ffdc_gain)
    result, runs = identify(robot, duration_s=args.duration, robot_file=args.robot_file,
                            progress=True, terrain=Terrain.parse(args.terrain), start=start,
                            max_attempts=args.max_attempts,
                            max_refits=args.max_refits)  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "identification.json", result)
    plots = []
    for i, attempt in enumerate(result["attempts"]):
        name = "identification.png" if i == len(result["attempts"]) - 1 else f"attempt{i}.png"
        title = f"{robot.name}: step in place on {args.terrain}, K_a={attempt['admittance_gain']:g}"
        fits = attempt["identification_run"]["fits"]
        plots.append(plot_identification(runs[i][0], fits, title, out / name))
    last = result["attempts"][-1]["verification_runs"][-1]
    title = f"{robot.name}: last verification run (step 8), the values it ran with refitted"
    plots.append(plot_identification(runs[-1][-1], last["fits"], title, out / "verification.png"))
    print(yaml_snippet(result))
    if not result["accepted"]:
        print("the last attempt still vibrates or falls: see identification.json")
    elif not result["converged"]:
        print("step 8 did not converge within --max-refits: see identification.json")
    print(f"wrote {out / 'identification.json'} and {', '.join(str(p) for p in plots)}")
    return 0


# --------------------------------------------------------------------------- push-sweep
def cmd_push_sweep(args) -> int:
    """Largest survived 0.1 s push per scheme, direction and gait phase, humanoid in MuJoCo;
    sweep.json and a plot."""
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.sweep import CHECKPOINT_NAME, PushSweepSetup, sweep

    robot = _robot(args)
    schemes = args.scheme
    try:
        setup = PushSweepSetup(robot=robot, mode=args.mode, phases=args.phases, vx_mps=args.vx,
                               max_impulse_ns=args.max_impulse, iterations=args.iterations,
                               scan_step_ns=args.scan_step or None, adapt=args.adapt,
                               robot_file=args.robot_file)  # fmt: skip
        directions = _directions(args.direction, setup.directions)
        table = sweep(setup, schemes, directions, jobs=args.jobs, progress=True,
                      checkpoint=Path(args.out) / CHECKPOINT_NAME, resume=args.resume)  # fmt: skip
    except InvalidInputError as error:
        print(f"closedloop-walking push-sweep: {error}", file=sys.stderr)
        return 2
    where = f"{args.phases} phases, {args.vx:g} m/s" if setup.walking else "at 2 s"
    title = f"{robot.name} in MuJoCo, {args.mode}: 0.1 s push ({where})"
    _write_threshold_table(table, title, Path(args.out))
    return 0


# ------------------------------------------------------------------------ cadence-sweep
def cmd_cadence_sweep(args) -> int:
    """Sec. VI-B: steps shortened rung by rung until each scheme falls; cadence.json and the
    Fig. 11-style plots at the shortest steps every scheme walks."""
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.cadence import (
        CadenceSetup,
        cadence_table,
        last_common_rung,
        sweep_cadence,
    )
    from closedloop_walking.plots import plot_dcm_zmp_columns

    robot = _robot(args)
    schemes = args.scheme
    try:
        setup = CadenceSetup(robot=robot, vx_mps=args.vx, duration_s=args.duration,
                             ratio=args.ratio, min_factor=args.min_factor,
                             start_factor=args.start_factor,
                             robot_file=args.robot_file)  # fmt: skip
        ladders = sweep_cadence(setup, schemes, jobs=args.jobs, progress=True)
    except InvalidInputError as error:
        print(f"closedloop-walking cadence-sweep: {error}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = cadence_table(ladders)
    _write_json(out / "cadence.json", table)
    print(f"\n{robot.name} in MuJoCo, flat, no adaptation, {args.vx:g} m/s for {args.duration:g} s")
    for scheme, row in table.items():
        shortest, failed = (("-" if v is None else f"{v:.3f} s") for v in
                            (row["shortest_step_s"], row["failed_step_s"]))  # fmt: skip
        print(f"{scheme:28s} shortest step walked {shortest:>8s}, failed at {failed}")
    written = [out / "cadence.json"]
    common = last_common_rung(ladders)
    if common is None:
        print("no cadence that every scheme walks: no Fig. 11 plot")
    else:
        rung = next(iter(common.values()))
        title = (f"{robot.name}: steps of {rung.step_s:.3f} s (double support "
                 f"{rung.double_support_s:.3f} s), the shortest every scheme walks")  # fmt: skip
        runs = {scheme: r.series for scheme, r in common.items()}
        written.append(plot_dcm_zmp_columns(runs, title, out / "cadence_dcm_zmp.png"))
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


# ---------------------------------------------------------------------- tune-stabilizer
def cmd_tune_stabilizer(args) -> int:
    """The DCM stabilizer's gains by coordinate search (humanoid.tune); tune.json and a
    ready-to-paste stabilizer.yaml with its provenance."""
    import datetime
    import time

    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.tune import (
        DEFAULT_PUSHES,
        TuneSetup,
        describe,
        grid_edges,
        grid_with,
        tune,
        yaml_block,
    )

    robot = _robot(args)
    wall_start = time.perf_counter()
    try:
        setup = TuneSetup(robot=robot, scheme=args.scheme, vx_mps=args.vx,
                          duration_s=args.duration, pushes=tuple(args.push or DEFAULT_PUSHES),
                          phases=args.push_phases, max_dcm_rms_m=args.max_dcm_rms,
                          robot_file=args.robot_file)  # fmt: skip
        grid = grid_with(dict(args.grid or ()))
        result, records = tune(setup, budget=args.budget, grid=grid, jobs=args.jobs,
                               progress=True)  # fmt: skip
    except InvalidInputError as error:
        print(f"closedloop-walking tune-stabilizer: {error}", file=sys.stderr)
        return 2
    wall_s = time.perf_counter() - wall_start
    best = next(r for r in records if r["gains"] == result.best)
    command = "closedloop-walking " + " ".join(getattr(args, "argv", None) or sys.argv[1:])
    provenance = {
        "command": command,
        "date": datetime.date.today().isoformat(),
        "search": f"coordinate search, {len(records)} evaluations, passes: {result.passes}, "
        f"{'converged' if result.converged else 'budget spent before converging'}, "
        f"{wall_s:.0f} s; at the grid's edge: {', '.join(grid_edges(result.best, grid)) or 'none'}",
        "score": describe(best),
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "tune.json", {
        "robot": robot.name, "scheme": args.scheme, "grid": grid,
        "start": records[0]["gains"], "best": best, "passes": result.passes,
        "converged": result.converged, "at_grid_edge": grid_edges(result.best, grid),
        "wall_time_s": wall_s, "provenance": provenance,
        "setup": {"vx_mps": setup.vx_mps, "duration_s": setup.duration_s,
                  "pushes": [list(p) for p in setup.pushes], "phases": list(setup.phases),
                  "max_dcm_rms_m": setup.max_dcm_rms_m},
        "evaluations": records,
    })  # fmt: skip
    block = yaml_block(args.scheme, result.best, provenance)
    (out / "stabilizer.yaml").write_text(block)
    print(f"\nbest of {len(records)} evaluations ({wall_s:.0f} s): {describe(best)}\n{block}")
    print(f"wrote {out / 'tune.json'} and {out / 'stabilizer.yaml'}")
    return 0


# ------------------------------------------------------------------------ terrain-sweep
def cmd_terrain_sweep(args) -> int:
    """Seeded uneven floors walked per obstacle height; terrain_sweep.json and a plot."""
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.terrain_sweep import (
        TerrainSweepSetup,
        sweep_table,
        sweep_terrain,
    )
    from closedloop_walking.plots import plot_terrain_sweep

    robot = _robot(args)
    try:
        heights = tuple(float(h) for h in args.heights.split(","))
        setup = TerrainSweepSetup(
            robot=robot, heights_m=heights, kind=args.kind,
            seeds=tuple(range(args.seed_start, args.seed_start + args.seeds)),
            scheme=args.scheme, vx_mps=args.vx, duration_s=args.duration,
            robot_file=args.robot_file,
        )  # fmt: skip
        runs = sweep_terrain(setup, jobs=args.jobs, progress=True)
    except ValueError as error:  # InvalidInputError is one; so is a malformed --heights
        what = error if isinstance(error, InvalidInputError) else f"--heights: {error}"
        print(f"closedloop-walking terrain-sweep: {what}", file=sys.stderr)
        return 2
    table = sweep_table(runs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _write_json(out / "terrain_sweep.json", table)
    title = (f"{robot.name} in MuJoCo, {args.scheme}, {args.kind} ground: {args.vx} m/s for "
             f"{args.duration:g} s")  # fmt: skip
    plot_terrain_sweep(table, title, out / "terrain_sweep.png")
    print(f"\n{title}\n{'tallest obstacle':18s} walked  not fallen  mean fall time")
    for height, row in table.items():
        fall = "-" if row["mean_fall_time_s"] is None else f"{row['mean_fall_time_s']:.1f} s"
        print(f"{100 * float(height):6.1f} cm {row['walked']:7d}/{row['seeds']:<3d}"
              f"{row['not_fallen']:7d}/{row['seeds']:<3d}  {fall:>12s}")  # fmt: skip
    print(f"wrote {out / 'terrain_sweep.json'} and {out / 'terrain_sweep.png'}")
    if args.video_failures:
        from closedloop_walking.humanoid.video import failure_videos

        failed = [(f"{args.kind}_{1000 * r.height_m:g}mm_seed{r.seed}",
                   setup.spec(r.height_m, r.seed)) for r in runs if not r.walked]  # fmt: skip
        print(f"videos of the {len(failed)} floors not walked -> {out / 'failure_videos'}")
        for entry in failure_videos(failed, out / "failure_videos"):
            outcome = f"fell at {entry['duration_s']:.2f} s" if entry["fell"] else "did not fall"
            print(f"  {entry['video']}: {outcome}")
    return 0


# ------------------------------------------------------------------------------ bringup
def cmd_bringup(args) -> int:
    """The node graph as separate processes over DDS (closedloop_walking.bringup)."""
    from closedloop_walking.bringup import BringupSpec, run_bringup, write_summary
    from closedloop_walking.core.config import robot_config_path
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.simulate import SimPush
    from sim_bridge.terrain import Terrain

    params_file = Path(args.robot_config) if args.robot_config else robot_config_path(args.robot)
    try:
        terrain = Terrain.parse(args.terrain)
    except InvalidInputError as error:
        print(f"closedloop-walking bringup: {error}", file=sys.stderr)
        return 2
    record = Path(args.record).resolve() if args.record else None
    if record is not None and record.exists():
        print(f"closedloop-walking bringup: {record} exists", file=sys.stderr)
        return 2
    spec = BringupSpec(
        robot=load_robot_config(str(params_file)), params_file=params_file.resolve(),
        duration_s=args.duration, vx_mps=args.vx, vy_mps=args.vy, wz_radps=args.wz,
        stop_s=args.stop, terrain=terrain, seed=args.seed, scheme=args.scheme,
        adapt=args.adapt, recovery=args.recovery, force_distribution=args.force_distribution,
        step_in_place=args.step_in_place, robot_file=args.robot_file, record=record,
        graph=args.graph, respawn=tuple(args.respawn), external_command=args.external_cmd_vel,
        namespace=args.namespace, external_bridge=args.external_bridge, run_id=args.run_id,
        realtime=args.realtime, real_time_factor=args.real_time_factor,
        latency_compensation=args.latency_compensation, latency_s=args.latency,
        measurements=Path(args.out).resolve() if args.out and args.realtime else None,
        pushes=tuple(SimPush.parse(text) for text in args.push or []),
    )  # fmt: skip
    if spec.measurements is not None:
        spec.measurements.mkdir(parents=True, exist_ok=True)
    try:
        code, summary = run_bringup(spec)
    except ValueError as error:  # a combination the graph cannot run
        print(f"closedloop-walking bringup: {error}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else record
    if out is not None:
        print(f"wrote {write_summary(summary, out)}")
    print(json.dumps({k: summary.get(k) for k in _BRINGUP_LINE}, default=float))
    return code  # a failure: bringup's last line on stderr said why


_BRINGUP_LINE = ("robot", "fell", "duration_s", "distance_m", "final_base_xy", "final_error_m",
                 "max_base_tilt_deg", "real_time_factor", "exit_code", "failure")  # fmt: skip


# ------------------------------------------------------------------------ plot, summary
def _bag_robot(args):
    """The RobotConfig of ``--robot-config``/``--robot``; None: the one the bag names."""
    if args.robot_config or args.robot:
        return load_robot_config(args.robot_config or args.robot)
    return None


def _bag_run(args, command: str):
    """``(robot, result)`` of the bag ``args.bag``; None after a one-line error."""
    from closedloop_walking.humanoid.bag_report import BagReportError, load_bag_run

    try:
        return load_bag_run(Path(args.bag), _bag_robot(args), args.until, args.robot_file)
    except BagReportError as error:
        print(f"closedloop-walking {command}: {error}", file=sys.stderr)
        return None


def cmd_plot(args) -> int:
    """The plots of ``simulate`` from a recorded bag, and the series they show."""
    from closedloop_walking.humanoid.report import summary_line, write_plots, write_series

    run = _bag_run(args, "plot")
    if run is None:
        return 1
    robot, result = run
    out = Path(args.out)
    paths = write_plots(result, robot, out) | {"series": write_series(result.series, out)}
    print(summary_line(result.summary))
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def cmd_summary(args) -> int:
    """The summary of ``simulate`` from a recorded bag: one line, then the JSON (or
    ``summary.json`` under ``--out``)."""
    from closedloop_walking.humanoid.report import summary_line, write_summary

    run = _bag_run(args, "summary")
    if run is None:
        return 1
    summary = run[1].summary
    print(summary_line(summary))
    if args.out:
        print(f"wrote {write_summary(summary, Path(args.out))}")
    else:
        print(json.dumps(summary, indent=2))
    return 0


def cmd_video(args) -> int:
    """The MP4 of a recorded bag, through the renderer of ``simulate --video``."""
    from closedloop_walking.core.errors import InvalidInputError
    from closedloop_walking.humanoid.bag_report import BagReportError
    from closedloop_walking.humanoid.bag_video import write_bag_video
    from closedloop_walking.humanoid.video import VideoSpec
    from sim_bridge.gl_backend import GlBackendError
    from sim_bridge.terrain import Terrain

    try:
        entry = write_bag_video(args.bag, VideoSpec(Path(args.out)), _bag_robot(args),
                                args.robot_file,
                                Terrain.parse(args.terrain), args.seed, args.until)  # fmt: skip
    except (BagReportError, InvalidInputError, GlBackendError) as error:
        print(f"closedloop-walking video: {error}", file=sys.stderr)
        return 1
    print(f"wrote {entry['path']}: {entry['frames']} frames at {entry['fps']} fps from "
          f"{entry['ticks']} ticks{' (fell)' if entry['fell'] else ''}")  # fmt: skip
    return 0


# --------------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    """The toy example of Sec. III-A, the scheme comparison of Sec. VI-B, JVRC-1 walking in
    process and over DDS (bringup, recorded)."""
    from closedloop_walking.pendulum.sweep import SweepSetup

    out = Path(args.out)
    print(f"== Sec. III-A toy example -> {out / 'toy'}")
    cmd_toy(argparse.Namespace(out=str(out / "toy")))
    robot = load_robot_config(args.robot)
    setup = SweepSetup(robot=robot, direction="lateral-swing")
    print(
        f"\n== Sec. VI-B: {robot.name} pendulum walking at {setup.vx_mps} m/s, plant λ="
        f"{robot.zmp_model.lambda_per_s:g}/s δ={1e3 * robot.zmp_model.delay_s:g} ms, lateral "
        f"push of {args.push_impulse:g} N s over 0.1 s in single support of step 3"
    )
    for scheme in SCHEMES:
        summary = run_and_write(setup.spec(scheme, args.push_impulse), out / scheme, " (demo)")
        _print_summary(summary)
    from closedloop_walking.humanoid.report import summary_line, write_run
    from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
    from closedloop_walking.humanoid.video import VideoSpec

    humanoid = load_robot_config("jvrc1")
    print(f"\n== JVRC-1 in MuJoCo, closed loop, 0.2 m/s for 12 s -> {out / 'humanoid'}")
    video = VideoSpec(out / "humanoid" / "walk.mp4")
    result = run_simulation(
        SimulationSpec(robot=humanoid, vx_mps=0.2, duration_s=12.0), progress=True, video=video
    )
    write_run(result, humanoid, out / "humanoid")
    print(summary_line(result.summary))
    bag = (out / "bringup_bag").resolve()
    print(f"\n== JVRC-1 over DDS (bringup: bridge, five controller nodes, recorder), 10 s -> {bag}")
    code = _demo_bringup(bag)
    print(f"\nwrote summaries and plots under {out}/<scheme>/, {out}/toy/, {out}/humanoid/ "
          f"(and its video walk.mp4) and {out}/bringup_plots/, and the MCAP bag {bag}")  # fmt: skip
    print("largest survived push per scheme: closedloop-walking lipm-sweep --robot rhps1 --out DIR")
    return code


def _demo_bringup(bag: Path) -> int:
    """The node graph walking JVRC-1 at 0.2 m/s for 10 s of sim time, recorded."""
    import shutil

    from closedloop_walking.bringup import BringupSpec, run_bringup, write_summary
    from closedloop_walking.core.config import robot_config_path

    if bag.exists():
        shutil.rmtree(bag)  # the demo's own output of an earlier run
    params = robot_config_path("jvrc1").resolve()
    spec = BringupSpec(robot=load_robot_config(str(params)), params_file=params,
                       duration_s=10.0, vx_mps=0.2, record=bag)  # fmt: skip
    code, summary = run_bringup(spec)
    write_summary(summary, bag)
    print(json.dumps({k: summary.get(k) for k in _BRINGUP_LINE}, default=float))
    if code == 0:  # the plots and summary of `simulate`, from the bag
        plots = bag.parent / "bringup_plots"
        for command in ("plot", "summary"):
            cmd = {"plot": cmd_plot, "summary": cmd_summary}[command]
            cmd(argparse.Namespace(bag=str(bag), out=str(plots), robot=None, robot_config=None,
                                   robot_file=None, until=None))  # fmt: skip
    return code


# --------------------------------------------------------------------------------- main
def _add_robot(p: argparse.ArgumentParser, default: str = "jvrc1") -> None:
    p.add_argument("--robot", default=default, help=f"robot name ({', '.join(available_robots())})")
    p.add_argument("--robot-config", help="path to a robot YAML (overrides --robot)")


def _add_robot_file(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-file", help="URDF or MJCF model file (replaces the YAML's model.file)")


def _add_walk(p: argparse.ArgumentParser, duration: float = 20.0) -> None:
    p.add_argument("--vx", type=float, default=0.2, help="forward velocity [m/s]")
    p.add_argument("--vy", type=float, default=0.0, help="lateral velocity [m/s]")
    p.add_argument("--wz", type=float, default=0.0, help="yaw rate [rad/s]")
    p.add_argument("--duration", type=float, default=duration, help="episode length [s]")
    p.add_argument("--plant-lambda", type=float, help="plant ZMP rate λ [1/s] (default: model)")
    p.add_argument("--plant-delay", type=float, help="plant ZMP delay [s] (default: model)")
    p.add_argument("--noise", type=_noise, default=SensorNoise(), help="ZMP or COM,VEL,ZMP std")
    p.add_argument("--seed", type=int, default=0)


DEFAULT_VX_MPS = 0.2
"""``simulate`` and ``bringup`` walk forward at this speed [m/s] unless told another motion."""


def _default_forward_velocity(args: argparse.Namespace) -> None:
    """Set a humanoid walk's unset ``--vx``: 0 when another motion is asked (``--vy``,
    ``--wz``, ``--step-in-place``), else :data:`DEFAULT_VX_MPS`."""
    if hasattr(args, "step_in_place") and args.vx is None:
        other_motion = args.step_in_place or args.vy != 0.0 or args.wz != 0.0
        args.vx = 0.0 if other_motion else DEFAULT_VX_MPS


def _add_realtime_options(p: argparse.ArgumentParser, when: str) -> None:
    """The real-time graph's rate and latency compensation (``bringup``, ``bench``)."""
    p.add_argument("--real-time-factor", type=float, default=1.0,
                   help=f"{when}: sim seconds per wall second of the bridge")  # fmt: skip
    p.add_argument(
        "--latency-compensation",
        choices=("predict", "delay", "none"),
        default="predict",
        help=f"{when}: the IS-MPC answer's latency compensated by predicting the state sent "
        "(predict, default), through the ZMP delay of its model (delay, the paper's), or not",
    )
    p.add_argument("--latency", type=float, default=0.02,
                   help=f"{when}: the answer latency the compensation assumes [s]")  # fmt: skip


def _add_humanoid_walk(p: argparse.ArgumentParser, duration_help: str) -> None:
    """The options a humanoid walk shares between ``simulate`` and ``bringup``."""
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--scheme", choices=SCHEMES, default="closed-loop")
    p.add_argument("--vx", type=float, help=f"forward velocity command [m/s] (default "
                   f"{DEFAULT_VX_MPS:g}; 0 with --vy, --wz or --step-in-place)")  # fmt: skip
    p.add_argument("--vy", type=float, default=0.0, help="lateral velocity command [m/s]")
    p.add_argument("--wz", type=float, default=0.0, help="yaw rate command [rad/s]")
    p.add_argument("--duration", type=float, default=10.0, help=duration_help)
    p.add_argument("--stop", type=float, help="command zero from this time [s] (default: 3 s "
                   "before the end)")  # fmt: skip
    p.add_argument("--terrain", default="flat",
                   help=TERRAIN_HELP)  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="terrain seed")
    p.add_argument("--step-in-place", action="store_true",
                   help="keep stepping while the command holds, even at zero velocity")  # fmt: skip
    for name, text in (("adapt", "step position/timing adaptation (Sec. IV)"),
                       ("recovery", "standing step recovery (Sec. IV-E)"),
                       ("force-distribution", "force distribution (Sec. V-A)")):  # fmt: skip
        p.add_argument(f"--{name}", action=argparse.BooleanOptionalAction, default=True,
                       help=text)  # fmt: skip


def _add_bag(p: argparse.ArgumentParser) -> None:
    """The bag and its robot, for ``plot``, ``summary`` and ``video``."""
    p.add_argument("bag", help="the bag directory (rosbag2, MCAP), e.g. of bringup --record")
    p.add_argument("--robot", help="robot name (default: the one the bag's /diagnostics name)")
    p.add_argument("--robot-config", help="path to a robot YAML (overrides --robot)")
    _add_robot_file(p)
    p.add_argument(
        "--until", type=float, help="end of the rows, sim time [s] (default: the bag's end)"
    )


def _add_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model-lambda", type=float, help="override the YAML's λ [1/s]")
    p.add_argument("--model-delay", type=float, help="override the YAML's δ_d [s]")


def _add_adapt(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--adapt",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="re-plan step positions and timings every Δt (Sec. IV)",
    )


def _add_push_sweep(p: argparse.ArgumentParser, default: str, names: str) -> None:
    """The options the pendulum and the humanoid push sweeps share."""
    p.add_argument("--direction", default=default,
                   help=f"all, or comma-separated push directions ({names})")  # fmt: skip
    p.add_argument("--phases", type=int, default=8,
                   help="push phases spread over one gait cycle (walking)")  # fmt: skip
    p.add_argument("--iterations", type=int, default=5, help="bisection steps")
    p.add_argument("--max-impulse", type=float, default=60.0, help="upper bound [N s]")
    p.add_argument("--scan-step", type=float, default=5.0,
                   help="find the first failure from below in these steps [N s] (0: bisect "
                   "[0, max] at once, which assumes survival monotone in the impulse)")  # fmt: skip
    p.add_argument("--jobs", type=int, default=2, help="processes")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="closedloop-walking", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("toy", help="Sec. III-A toy example: the four cases of Fig. 2 and 3")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_toy)

    p = sub.add_parser("lipm", help="one pendulum walk with a scheme of Sec. VI-B")
    p.add_argument("--scheme", choices=SCHEMES, default="closed-loop")
    _add_robot(p)
    _add_walk(p)
    _add_model(p)
    p.add_argument("--push", type=_push, action="append", help="T:FX,FY:DUR (repeatable)")
    p.add_argument(
        "--standing",
        action="store_true",
        help="stand (no walk) and take recovery steps when needed (Sec. IV-E)",
    )
    p.add_argument(
        "--planner",
        action="store_true",
        help="re-plan footsteps every Δt from the velocity command (stops 3 s before the end)",
    )
    p.add_argument(
        "--force-distribution",
        action="store_true",
        help="per-foot references in double support (Sec. V-A); feet modelled in the plant",
    )
    p.add_argument(
        "--known-pushes",
        action="store_true",
        help="tell the closed-loop IS-MPC about the pushes, (40)",
    )
    _add_adapt(p)
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_lipm)

    p = sub.add_parser("lipm-sweep", help="pendulum: largest survived push per scheme and phase")
    _add_robot(p)
    p.add_argument("--scheme", type=_schemes, default=SCHEMES, help=SCHEMES_HELP)
    _add_model(p)
    p.add_argument("--vx", type=float, default=0.15, help="forward velocity [m/s]")
    p.add_argument("--plant-lambda", type=float)
    p.add_argument("--plant-delay", type=float)
    _add_push_sweep(p, "all", "lateral-swing, lateral-stance, forward")
    _add_adapt(p)
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("feasibility-plot", help="Fig. 6: feasibility regions of three plans")
    _add_robot(p)
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_feasibility_plot)

    p = sub.add_parser("bench", help="component timings (median, p95)")
    p.add_argument("--component", choices=COMPONENTS, default="mpc")
    _add_robot(p)
    p.add_argument("--out", required=True)
    _add_realtime_options(p, "--component realtime")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("sim-check", help="MuJoCo: 5 s standing in half-sitting under PD")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--terrain", default="flat", help=TERRAIN_HELP)
    p.add_argument("--duration", type=float, default=5.0, help="standing time [s]")
    p.add_argument("--seed", type=int, default=0, help="terrain seed (uneven ground)")
    p.add_argument("--push", action="append", help="BODY:T:FX,FY,FZ[,TX,TY,TZ]:DUR [N, N m, s]")
    p.add_argument("--impulse", action="append", help="BODY:T:JX,JY,JZ[,...]:DUR [N s, s]")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_sim_check)

    p = sub.add_parser("simulate", help="humanoid walking in MuJoCo, in one process (no DDS)")
    _add_humanoid_walk(p, "run length [s]")
    p.add_argument(
        "--push",
        action="append",
        help="T:FX,FY,FZ:DUR[:BODY] force [N] at the body's CoM (default: base)",
    )
    p.add_argument("--video", metavar="FILE.mp4",
                   help="write an MP4 of the run (640x480, 30 fps, headless)")  # fmt: skip
    p.add_argument("--viewer", action="store_true",
                   help="open MuJoCo's viewer on the run (needs a display)")  # fmt: skip
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("identify", help="Sec. VII-A: fit λ, δ_d, λ_f, λ_c from stepping in place")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--duration", type=float, default=20.0, help="length of each run [s]")
    p.add_argument(
        "--terrain",
        default="flat",
        help=f"ground to identify on: {TERRAIN_HELP}",
    )
    p.add_argument(
        "--start",
        choices=("guideline", "robot"),
        default="guideline",
        help="Table I values of the first run: the guideline's step 1 (K_a 0.01, "
        "K_z 1e-4, lambdas 40 1/s) or the robot file's",
    )
    p.add_argument(
        "--ffdc-gain",
        type=float,
        help="K_z of the runs (guideline step 6: "
        "raise it where the ZMP does not complete its transfer in double support)",
    )
    p.add_argument(
        "--max-attempts",
        type=int,
        default=3,
        help="step 4: attempts, K_a doubling after each rejected one",
    )
    p.add_argument(
        "--max-refits",
        type=int,
        default=3,
        help="step 8: verification runs refitted and rerun until their values agree within "
        "10 %% (0: the identification run's values, one verification run)",
    )
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("push-sweep", help="humanoid: largest survived push per scheme and phase")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--scheme", type=_schemes, default=SCHEMES, help=SCHEMES_HELP)
    p.add_argument("--mode", "--phase", dest="mode", choices=("walking", "standing"),
                   default="walking", help="push while walking or standing")  # fmt: skip
    p.add_argument("--vx", type=float, default=0.15, help="forward velocity walking [m/s]")
    _add_push_sweep(p, "all", "walking: lateral-swing, lateral-stance, forward; standing: "
                    "forward, backward, left, right")  # fmt: skip
    p.add_argument("--adapt", action=argparse.BooleanOptionalAction, default=True,
                   help="step adaptation (Sec. IV; off by default on lipm-sweep)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help="reuse the finished bisections of OUT/bisections.jsonl")  # fmt: skip
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_push_sweep)

    p = sub.add_parser("cadence-sweep", help="humanoid: shorter and shorter steps (Sec. VI-B)")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--scheme", type=_schemes, default=SCHEMES, help=SCHEMES_HELP)
    p.add_argument("--vx", type=float, default=0.15, help="forward velocity [m/s]")
    p.add_argument("--duration", type=float, default=10.0, help="walk length of each rung [s]")
    p.add_argument("--ratio", type=float, default=0.9,
                   help="each rung scales the nominal steps by this")  # fmt: skip
    p.add_argument("--min-factor", type=float,
                   help="lowest scale (default: while the double support >= Δt)")  # fmt: skip
    p.add_argument("--start-factor", type=float, default=1.0,
                   help="first scale of the nominal steps (to refine near an edge)")  # fmt: skip
    p.add_argument("--jobs", type=int, default=2, help="processes (one scheme each)")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_cadence_sweep)

    p = sub.add_parser("tune-stabilizer", help="humanoid: search the DCM stabilizer's gains")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--scheme", default="dcm-closed-loop-stabilizer",
                   help="dcm-closed-loop-stabilizer or open-loop-stabilizer")  # fmt: skip
    p.add_argument("--budget", type=int, default=20, help="evaluations (two walks each)")
    p.add_argument("--vx", type=float, default=0.15, help="forward velocity [m/s]")
    p.add_argument("--duration", type=float, default=10.0, help="length of each walk [s]")
    p.add_argument("--push", type=_tune_push, action="append",
                   help="DIRECTION:IMPULSE, a walking push [N s] of the score (repeatable; "
                   "default lateral-swing:14 and forward:25)")  # fmt: skip
    p.add_argument("--push-phases", type=_phases, default=(0.0, 0.25),
                   help="comma-separated gait-cycle phases in [0, 1) of every push")  # fmt: skip
    p.add_argument("--max-dcm-rms", type=float, default=0.01,
                   help="bound on the nominal walk's DCM tracking RMS [m]")  # fmt: skip
    p.add_argument("--grid", type=_grid_values, action="append",
                   help="NAME=V1,V2,...: the grid values of one gain (repeatable; one value "
                   "holds the gain there)")  # fmt: skip
    p.add_argument("--jobs", type=int, default=2, help="processes (one evaluation each)")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_tune_stabilizer)

    p = sub.add_parser("terrain-sweep", help="humanoid: seeded uneven floors walked per height")
    _add_robot(p)
    _add_robot_file(p)
    p.add_argument("--scheme", choices=SCHEMES, default="closed-loop")
    p.add_argument("--kind", choices=("uneven", "bumpy"), default="uneven",
                   help="sharp-edged boxes or a smooth height field")  # fmt: skip
    p.add_argument("--heights", default="0.005,0.01,0.015,0.02,0.03",
                   help="tallest obstacle of each floor [m], comma separated")  # fmt: skip
    p.add_argument("--seeds", type=int, default=7, help="floors per height")
    p.add_argument("--seed-start", type=int, default=0, help="first seed")
    p.add_argument("--vx", type=float, default=0.2, help="forward velocity [m/s]")
    p.add_argument("--duration", type=float, default=20.0, help="walk length [s]")
    p.add_argument("--jobs", type=int, default=2, help="processes")
    p.add_argument("--video-failures", action="store_true",
                   help="rerun each floor not walked, with a video")  # fmt: skip
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_terrain_sweep)

    p = sub.add_parser("bringup", help="the node graph as separate processes over DDS")
    _add_humanoid_walk(p, "run length, sim time [s]")
    p.add_argument("--record", help="record an MCAP bag into this directory (must not exist)")
    p.add_argument("--out", help="directory of summary.json (default: the bag directory)")
    p.add_argument(
        "--graph",
        choices=("split", "single"),
        default="split",
        help="split: one node per component (default); single: one controller node",
    )
    p.add_argument(
        "--respawn",
        action="append",
        default=[],
        metavar="NODE",
        help="restart this node if it dies during the walk (repeatable)",
    )
    p.add_argument(
        "--namespace",
        default="/",
        help="ROS namespace of every node of the run (default /): robots in one domain",
    )
    p.add_argument(
        "--external-bridge",
        action="store_true",
        help="start no simulator: wait for a sim_bridge_node of --run-id started elsewhere",
    )
    p.add_argument("--run-id", help="the run id (default: random; the external bridge's)")
    p.add_argument(
        "--external-cmd-vel",
        action="store_true",
        help="follow /cmd_vel (teleop_keyboard or any Twist publisher) instead of --vx/--vy/--wz",
    )
    p.add_argument(
        "--realtime",
        action="store_true",
        help="nothing waits: the bridge runs free on the wall clock, every node on its newest "
        "inputs (split graph)",
    )
    _add_realtime_options(p, "--realtime")
    p.add_argument("--push", action="append", metavar="T:FX,FY,FZ:DUR[:BODY]",
                   help="a push [s, N, s] on BODY (default: the base; repeatable)")  # fmt: skip
    p.set_defaults(func=cmd_bringup)

    p = sub.add_parser("plot", help="the plots of `simulate` from a recorded bag")
    _add_bag(p)
    p.add_argument("--out", required=True, help="directory of the plots and series.npz")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("summary", help="the summary of `simulate` from a recorded bag")
    _add_bag(p)
    p.add_argument("--out", help="directory of summary.json (default: print it)")
    p.set_defaults(func=cmd_summary)

    p = sub.add_parser("video", help="the MP4 of a recorded bag (the renderer of simulate)")
    _add_bag(p)
    p.add_argument("--out", required=True, metavar="FILE.mp4", help="the video to write")
    p.add_argument("--terrain", default="flat", help=f"the floor drawn: {TERRAIN_HELP}")
    p.add_argument("--seed", type=int, default=0, help="terrain seed")
    p.set_defaults(func=cmd_video)

    p = sub.add_parser(
        "demo", help="what `make run` runs: toy example, pendulum comparison, JVRC-1 walking"
    )
    p.add_argument("--robot", default="rhps1", help="robot YAML for the comparison")
    p.add_argument("--push-impulse", type=float, default=10.0, help="lateral push [N s]")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # the provenance of results
    _default_forward_velocity(args)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"closedloop-walking: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("closedloop-walking: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        gl = sys.modules.get("sim_bridge.gl_backend")  # loaded with sim_bridge, never before
        if gl is not None and isinstance(exc, gl.GlBackendError):
            print(f"closedloop-walking: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
