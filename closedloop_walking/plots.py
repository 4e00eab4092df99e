"""Plots of walking runs, in the style of the paper's Fig. 11 (measured DCM and ZMP with the
ZMP reference, per axis) and Fig. 16 (footsteps, top view). PNG files, no screen needed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.core.support_polygon import rectangle_corners

_DCM_ZMP_CURVES = (
    ("dcm_xy_m", {"color": "tab:red", "lw": 1.4, "label": "DCM (measured)"}),
    ("zmp_xy_m", {"color": "tab:blue", "lw": 1.4, "label": "ZMP (measured)"}),
    ("zmp_command_xy_m", {"color": "tab:green", "lw": 1.0, "ls": "--",
                          "label": "ZMP reference sent"}),
    ("zmp_centre_xy_m", {"color": "0.5", "lw": 0.8, "ls": ":", "label": "ZMP rectangle centre"}),
)  # fmt: skip
"""Series key and style of each curve of :func:`plot_dcm_zmp`."""
_PATHS = (
    ("com_xy_m", {"color": "k", "lw": 1.0, "label": "CoM"}),
    ("dcm_xy_m", {"color": "tab:red", "lw": 1.0, "label": "DCM"}),
    ("zmp_xy_m", {"color": "tab:blue", "lw": 0.8, "label": "ZMP"}),
)
"""Series key and style of each path of :func:`plot_soles`."""


def plot_dcm_zmp(series: dict[str, np.ndarray], title: str, path: Path) -> Path:
    """Fig. 11 style: x and y of the measured DCM, measured ZMP, the ZMP reference sent and
    the MPC's reference, with the ZMP rectangle's bounds along each world axis. A curve
    whose series is absent (a run recorded without it) is left out."""
    return plot_dcm_zmp_columns({"": series}, title, path)


def plot_dcm_zmp_columns(runs: dict[str, dict[str, np.ndarray]], title: str, path: Path) -> Path:
    """:func:`plot_dcm_zmp` of several runs side by side (one column each, titled by its
    key), as Fig. 11 (a) and (b) compare two schemes; the axes are shared."""
    fig = Figure(figsize=(10 if len(runs) == 1 else 6 * len(runs), 6.5), layout="constrained")
    axes = fig.subplots(2, len(runs), sharex=True, sharey="row", squeeze=False)
    for column, (name, series) in enumerate(runs.items()):
        t = series["t_s"]
        for a, (ax, axis) in enumerate(zip(axes[:, column], ("x", "y"), strict=True)):
            for key, style in _DCM_ZMP_CURVES:
                if key in series:
                    ax.plot(t, series[key][:, a], **style)
            ax.grid(alpha=0.3)
            if column == 0:
                ax.set_ylabel(f"{axis} [m]")
        axes[0, column].set_title(name)
        axes[-1, column].set_xlabel("time [s]")
    axes[0, 0].legend(loc="upper left", fontsize=8, ncols=2)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return path


def plot_footsteps(
    series: dict[str, np.ndarray],
    plan: FootstepPlan,
    sole_length_m: float,
    sole_width_m: float,
    title: str,
    path: Path,
) -> Path:
    """Fig. 16 style: the soles where the plan put them, with the CoM, DCM and ZMP paths."""
    soles = [(plan.stance.left, "left"), (plan.stance.right, "right")] + [
        (s.pose, s.foot.value) for s in plan.steps
    ]
    return plot_soles(series, soles, sole_length_m, sole_width_m, title, path)


def plot_soles(
    series: dict[str, np.ndarray],
    soles: list[tuple],
    sole_length_m: float,
    sole_width_m: float,
    title: str,
    path: Path,
) -> Path:
    """Fig. 16 style: the soles (``(SolePose, "left"|"right")`` pairs), with the CoM, DCM and
    ZMP paths of ``series`` (top view); a path whose series is absent is left out."""
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax = fig.subplots()
    for pose, foot in soles:
        corners = rectangle_corners(pose.xy, pose.yaw_rad, sole_length_m, sole_width_m)
        colour = "tab:orange" if foot == "left" else "tab:purple"
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec=colour, lw=1.0))
    for key, style in _PATHS:
        if key in series:
            ax.plot(*series[key].T, **style)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title + " (orange: left soles, purple: right soles)")
    fig.savefig(path, dpi=110)
    return path


def plot_terrain_sweep(table: dict, title: str, path: Path) -> Path:
    """Per obstacle height: the fraction of seeded floors walked (green) and not fallen
    (grey), from ``terrain_sweep.sweep_table``."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    heights = list(table)
    x = np.arange(len(heights))
    seeds = np.array([table[h]["seeds"] for h in heights], dtype=float)
    standing = np.array([table[h]["not_fallen"] for h in heights]) / seeds
    walked = np.array([table[h]["walked"] for h in heights]) / seeds
    ax.bar(x, standing, 0.6, color="0.8", label="did not fall")
    bars = ax.bar(x, walked, 0.6, color="tab:green", label="walked (criteria met)")
    for bar, h in zip(bars, heights, strict=True):
        label = f"{table[h]['walked']}/{table[h]['seeds']}"
        ax.annotate(label, (bar.get_x() + bar.get_width() / 2, 1.0), ha="center", va="bottom")
    ax.set_xticks(x, [f"{100 * float(h):g}" for h in heights])
    ax.set_xlabel("tallest obstacle [cm]")
    ax.set_ylabel("fraction of seeded floors")
    ax.set_ylim(0.0, 1.25)
    ax.set_title(title)
    ax.legend(loc="upper center", ncol=2, fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=110)
    return path


_SCHEME_COLOURS = dict(zip(SCHEMES, ("tab:green", "tab:orange", "tab:red"), strict=True))
"""The colour of each scheme in sweep plots."""


def plot_push_phases(table: dict, title: str, path: Path) -> Path:
    """The largest survived impulse [N s] per push phase, one panel per direction and one
    curve per scheme, its median dashed (``{direction: {scheme: threshold_summary}}`` of
    :mod:`closedloop_walking.push_phases`); pushes at one instant each (standing) are
    grouped bars, one group per direction."""
    rows = [row for schemes in table.values() for row in schemes.values()]
    if all(p["phase"] is None for row in rows for p in row["per_phase"]):
        return _plot_push_bars(table, title, path)
    directions = list(table)
    fig = Figure(figsize=(4.2 * len(directions), 4), layout="constrained")
    axes = fig.subplots(1, len(directions), sharey=True, squeeze=False)[0]
    for ax, direction in zip(axes, directions, strict=True):
        for scheme, row in table[direction].items():
            colour = _SCHEME_COLOURS.get(scheme, "0.4")
            phases = [p["phase"] for p in row["per_phase"]]
            impulses = [p["impulse_Ns"] for p in row["per_phase"]]
            label = f"{scheme} (median {row['median_Ns']:.1f}, min {row['min_Ns']:.1f})"
            ax.plot(phases, impulses, "o-", color=colour, label=label)
            ax.axhline(row["median_Ns"], color=colour, ls="--", lw=0.8)
        ax.set_xlim(-0.02, 1.0)
        ax.set_xlabel("push phase (fraction of the gait cycle)")
        ax.set_title(direction)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize=7)
    axes[0].set_ylabel("largest survived impulse [N s]")
    axes[0].set_ylim(bottom=0.0)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return path


def _plot_push_bars(table: dict, title: str, path: Path) -> Path:
    """One group of bars per direction, one bar per scheme, labelled with its impulse."""
    schemes = list(dict.fromkeys(s for rows in table.values() for s in rows))
    fig = Figure(figsize=(2 + 1.6 * len(table), 4), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(schemes)
    for i, scheme in enumerate(schemes):
        x = [k + (i - (len(schemes) - 1) / 2) * width for k in range(len(table))]
        values = [rows.get(scheme, {"median_Ns": 0.0})["median_Ns"] for rows in table.values()]
        bars = ax.bar(x, values, width, color=_SCHEME_COLOURS.get(scheme, "0.4"), label=scheme)
        for bar, v in zip(bars, values, strict=True):
            ax.annotate(f"{v:.1f}", (bar.get_x() + bar.get_width() / 2, v), ha="center",
                        va="bottom", fontsize=8)  # fmt: skip
    ax.set_xticks(range(len(table)), list(table))
    ax.set_ylabel("largest survived impulse [N s]")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncols=len(schemes), fontsize=8)
    fig.savefig(path, dpi=110)
    return path
