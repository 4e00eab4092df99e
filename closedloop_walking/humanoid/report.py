"""What a humanoid run writes: ``summary.json``, ``series.npz`` and the two plots.

The same code serves a run in process (:mod:`~closedloop_walking.humanoid.simulate`) and a
run rebuilt from a recorded bag (:mod:`~closedloop_walking.humanoid.bag_report`), whose
summary and series lack what the bag does not carry (absent keys are shown as ``-``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from closedloop_walking.humanoid.simulate import SimulationResult
from closedloop_walking.plots import plot_dcm_zmp, plot_soles


def write_run(result: SimulationResult, robot, out_dir: Path) -> dict[str, Path]:
    """Write the run under ``out_dir``; returns the paths by kind."""
    paths = {
        "summary": write_summary(result.summary, out_dir),
        "series": write_series(result.series, out_dir),
    }
    return paths | write_plots(result, robot, out_dir)


def write_summary(summary: dict, out_dir: Path) -> Path:
    """``summary.json`` under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def write_series(series: dict[str, np.ndarray], out_dir: Path) -> Path:
    """``series.npz`` (every series, compressed) under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "series.npz"
    np.savez_compressed(path, **series)
    return path


def write_plots(result: SimulationResult, robot, out_dir: Path) -> dict[str, Path]:
    """``dcm_zmp.png`` (Fig. 11 style) and ``footsteps.png`` (Fig. 16 style) of the run under
    ``out_dir``; returns the paths by kind."""
    out_dir.mkdir(parents=True, exist_ok=True)
    title = run_title(result.summary)
    paths = {"dcm_zmp": out_dir / "dcm_zmp.png", "footsteps": out_dir / "footsteps.png"}
    plot_dcm_zmp(result.series, title, paths["dcm_zmp"])
    plot_soles(result.series, result.soles, robot.feet.sole_length_m, robot.feet.sole_width_m,
               title, paths["footsteps"])  # fmt: skip
    return paths


def run_title(summary: dict) -> str:
    """The plots' title: robot, scheme (when known), distance, fell or walked, duration."""
    outcome = "FELL" if summary["fell"] else "walked"
    return (
        f"{_who(summary)}: {summary['distance_m']:.2f} m, {outcome} ({summary['duration_s']:.1f} s)"
    )


def _who(summary: dict) -> str:
    """``robot scheme``, or the robot alone when the scheme is not known (a bag)."""
    return " ".join(str(summary[k]) for k in ("robot", "scheme") if summary.get(k) is not None)


def summary_line(summary: dict) -> str:
    """One line for the terminal; ``-`` for what the summary lacks."""
    t = summary.get("timings_ms", {})

    def median(key: str) -> str:
        value = t.get(key, {}).get("median")
        return "-" if value is None else f"{value:.2f}"

    factor = summary.get("real_time_factor")
    return (
        f"{_who(summary)}: {'FELL' if summary['fell'] else 'ok'}, "
        f"{summary['duration_s']:.1f} s, {summary['distance_m']:.2f} m "
        f"(final error {summary['final_error_m']:.2f} m), {summary['steps_completed']} steps, "
        f"max tilt {summary['max_base_tilt_deg']:.1f} deg, ZMP outside support "
        f"{1e3 * summary['max_zmp_outside_support_m']:.1f} mm, median ms: feasibility "
        f"{median('feasibility')}, MPC {median('mpc')}, force distribution "
        f"{median('force_distribution')}, WBC {median('wbc')}; real-time factor "
        f"{'-' if factor is None else f'{factor:.2f}'}"
    )
