"""Real-time benchmark: the split graph running free on the wall clock, as on a robot.

``bench_realtime`` runs ``bringup --realtime`` (JVRC-1 by default: 20 s at 0.2 m/s, the bridge
at 1× real time, every controller node on its newest inputs) and reports what a robot's
driver would see: the share of whole-body ticks whose command came before the driver stepped
past them (``tick_on_time_ratio``), the sensor-to-command latency (wall time from a tick's
sensors out to the command stamped with it in, ``latency_ms``), and the IS-MPC's answer
latency (wall time from a pendulum state sent to the last of its update's answers in,
``mpc_latency_ms``); with the walk's outcome, the machine's load average before and after
(the figures are the machine's as much as the code's: the machine may be shared) and each
process's CPU time. It writes ``bench.json`` and ``latency_histogram.png``.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np

from closedloop_walking.bench import timings

HISTOGRAM_FILE = "latency_histogram.png"


def bench_realtime(
    robot, out_dir: Path, duration_s: float = 20.0, vx_mps: float = 0.2,
    real_time_factor: float = 1.0, latency_compensation: str = "predict",
    latency_s: float = 0.02,
) -> dict:  # fmt: skip
    """The real-time run and its figures (module docstring); ``out_dir`` gets the
    measurement files and the histogram."""
    from closedloop_walking.bringup import (
        BRIDGE_LATENCY_FILE,
        WBC_LATENCY_FILE,
        BringupSpec,
        run_bringup,
    )
    from closedloop_walking.core.config import robot_config_path

    out_dir.mkdir(parents=True, exist_ok=True)
    spec = BringupSpec(
        robot, robot_config_path(robot.name), duration_s, vx_mps, realtime=True,
        real_time_factor=real_time_factor, latency_compensation=latency_compensation,
        latency_s=latency_s, measurements=out_dir,
    )  # fmt: skip
    load_before = os.getloadavg()
    code, summary = run_bringup(spec, out=io.StringIO())
    load_after = os.getloadavg()
    if code != 0:
        raise RuntimeError(f"bringup --realtime failed: {summary.get('died')}")
    bridge = json.loads((out_dir / BRIDGE_LATENCY_FILE).read_text(encoding="utf-8"))
    wbc = json.loads((out_dir / WBC_LATENCY_FILE).read_text(encoding="utf-8"))
    latency, mpc = np.array(bridge["latency_ms"]), np.array(wbc["answer_latency_ms"])
    ticks = bridge["ticks_on_time"] + bridge["ticks_late"]
    result = timings("realtime", robot, list(latency)) | {
        "tick_on_time_ratio": bridge["ticks_on_time"] / ticks if ticks else None,
        "ticks": ticks,
        "latency_ms": _quantiles(latency),
        "mpc_latency_ms": _quantiles(mpc),
        "mpc_applied_after_ms": _quantiles(np.array(wbc["applied_after_ms"])),
        "updates": {key: wbc[key] for key in ("updates", "late_answers", "missing_answers",
                                              "held_updates")},  # fmt: skip
        "walk": {key: summary.get(key) for key in ("fell", "fell_at_s", "distance_m",
                                                   "final_error_m", "max_base_tilt_deg")},
        "real_time_factor": real_time_factor,
        "latency_compensation": {"method": latency_compensation, "latency_s": latency_s},
        "duration_s": duration_s,
        "load_average": {"before": list(load_before), "after": list(load_after)},
        "cpu_s": summary.get("cpu_s", {}),
        "histogram": HISTOGRAM_FILE,
    }  # fmt: skip
    write_histogram(latency, mpc, result, out_dir / HISTOGRAM_FILE)
    return result


def _quantiles(samples: np.ndarray) -> dict[str, float | None]:
    if not len(samples):
        return {"median": None, "p99": None, "samples": 0}
    return {"median": float(np.median(samples)), "p99": float(np.percentile(samples, 99)),
            "samples": len(samples)}  # fmt: skip


def write_histogram(latency_ms: np.ndarray, mpc_ms: np.ndarray, result: dict, path: Path):
    """The two latencies' histograms, side by side, with their median and p99."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 3.8), layout="constrained")
    panels = figure.subplots(1, 2)
    load = result["load_average"]["before"][0]
    for axes, samples, what, period_ms in (
        (panels[0], latency_ms, "sensor-to-command latency (wall) [ms]", 5.0),
        (panels[1], mpc_ms, "IS-MPC answer latency (wall) [ms]", 50.0),
    ):
        if len(samples):
            axes.hist(samples, bins=60, color="tab:blue")
            for q, style in ((50, "-"), (99, "--")):
                value = np.percentile(samples, q)
                axes.axvline(value, color="k", linestyle=style, label=f"p{q} {value:.2f} ms")
            axes.axvline(period_ms, color="tab:red", label=f"period {period_ms:g} ms")
            axes.legend()
        axes.set_xlabel(what)
        axes.set_ylabel("count")
    ratio = result["tick_on_time_ratio"]
    figure.suptitle(
        f"{result['robot']} real time ({result['real_time_factor']:g}x): "
        f"{100 * ratio:.2f} % of ticks on time, load average {load:.2f}"
        if ratio is not None else f"{result['robot']} real time: no tick measured"
    )  # fmt: skip
    figure.savefig(path, dpi=110)
