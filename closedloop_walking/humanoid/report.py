"""What a humanoid run writes: ``summary.json``, ``series.npz`` and the two plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from closedloop_walking.humanoid.simulate import SimulationResult
from closedloop_walking.plots import plot_dcm_zmp, plot_soles


def write_run(result: SimulationResult, robot, out_dir: Path) -> dict[str, Path]:
    """Write the run under ``out_dir``; returns the paths by kind."""
    out_dir.mkdir(parents=True, exist_ok=True)
    s = result.summary
    title = (f"{s['robot']} {s['scheme']}: {s['distance_m']:.2f} m, "
             f"{'FELL' if s['fell'] else 'walked'} ({s['duration_s']:.1f} s)")  # fmt: skip
    paths = {
        "summary": out_dir / "summary.json",
        "series": out_dir / "series.npz",
        "dcm_zmp": out_dir / "dcm_zmp.png",
        "footsteps": out_dir / "footsteps.png",
    }
    paths["summary"].write_text(json.dumps(s, indent=2) + "\n")
    np.savez_compressed(paths["series"], **result.series)
    plot_dcm_zmp(result.series, title, paths["dcm_zmp"])
    plot_soles(result.series, result.soles, robot.feet.sole_length_m, robot.feet.sole_width_m,
               title, paths["footsteps"])  # fmt: skip
    return paths


def summary_line(summary: dict) -> str:
    """One line for the terminal."""
    t = summary["timings_ms"]

    def median(key: str) -> str:
        value = t.get(key, {}).get("median")
        return "-" if value is None else f"{value:.2f}"

    return (
        f"{summary['robot']} {summary['scheme']}: {'FELL' if summary['fell'] else 'ok'}, "
        f"{summary['duration_s']:.1f} s, {summary['distance_m']:.2f} m "
        f"(final error {summary['final_error_m']:.2f} m), {summary['steps_completed']} steps, "
        f"max tilt {summary['max_base_tilt_deg']:.1f} deg, ZMP outside support "
        f"{1e3 * summary['max_zmp_outside_support_m']:.1f} mm, median ms: feasibility "
        f"{median('feasibility')}, MPC {median('mpc')}, force distribution "
        f"{median('force_distribution')}, WBC {median('wbc')}; real-time factor "
        f"{summary['real_time_factor']:.2f}"
    )
