"""The identification figure: measured vs modelled ZMP in single support (19), the
Fig. 13-style delay plot at the transition into walking, the fit error against δ_d, and the
vertical forces in double support (55). One PNG, no screen needed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from closedloop_walking.humanoid.first_order_fit import first_order_response, usable_mask
from closedloop_walking.humanoid.identify import StepInPlaceRecord, transition_mask

_SHOWN_S = 4.0  # seconds of walking shown in the time panels


def _window(record: StepInPlaceRecord, mask: np.ndarray, margin_s: float) -> slice:
    ticks = np.flatnonzero(mask)
    margin = round(margin_s / record.period_s)
    if not len(ticks):
        return slice(0, len(record.t_s))
    return slice(max(ticks[0] - margin, 0), min(ticks[-1] + margin, len(record.t_s)))


def _model(measured, reference, fit: dict, period_s: float, mask) -> np.ndarray:
    mask = usable_mask(measured, reference, mask, fit["delay_ticks"])
    return first_order_response(measured, reference, fit["lambda_per_s"], fit["delay_ticks"],
                                period_s, mask)  # fmt: skip


def _shade(ax, t: np.ndarray, mask: np.ndarray) -> None:
    ax.fill_between(t, 0, 1, where=mask, transform=ax.get_xaxis_transform(), color="0.9",
                    step="post", label="single support")  # fmt: skip


def plot_identification(record: StepInPlaceRecord, fits: dict, title: str, path: Path) -> Path:
    """Four panels of one identification run and its fits (``fit_record``'s result)."""
    fig = Figure(figsize=(11, 11), layout="constrained")
    zmp_ax, delay_ax, cost_ax, force_ax = fig.subplots(4, 1)
    period, t = record.period_s, record.t_s
    walking = np.flatnonzero(record.walking())
    begin = walking[0] if len(walking) else 0
    shown = slice(begin, begin + round(_SHOWN_S / period))
    single = record.single_support()
    modelled = _model(record.zmp_xy_m[:, 1], record.zmp_command_xy_m[:, 1], fits["lambda"],
                      period, single)  # fmt: skip
    _shade(zmp_ax, t[shown], single[shown])
    zmp_ax.step(t[shown], record.zmp_command_xy_m[shown, 1], where="post", color="tab:green",
                lw=1.0, label="ZMP command sent")  # fmt: skip
    zmp_ax.plot(t[shown], record.zmp_xy_m[shown, 1], color="tab:blue", label="measured (F/T)")
    lam = fits["lambda"]
    zmp_ax.plot(t[shown], modelled[shown], color="tab:red", ls="--",
                label=f"model (19): λ={lam['lambda_per_s']:.1f}/s, δ_d={lam['delay_s']:.3f} s "
                f"(R² {lam['r_squared']:.3f})")  # fmt: skip
    zmp_ax.set_ylabel("ZMP y [m]")
    zmp_ax.set_title("single support: model restarted from the measurement at each lift-off")

    transition = transition_mask(record)
    near = _window(record, transition, 0.1)
    delay = fits["delay"]
    delay_ax.step(t[near], record.zmp_command_xy_m[near, 1], where="post", color="tab:green",
                  label="ZMP command sent")  # fmt: skip
    delay_ax.plot(t[near], record.zmp_xy_m[near, 1], ".-", ms=3, color="tab:blue",
                  label="measured (F/T)")  # fmt: skip
    later = min(delay["delay_ticks"] + 5, max(delay["delays_ticks"]))
    for ticks, style in ((delay["delay_ticks"], "--"), (later, ":")):
        lam_at = delay["lambda_by_delay_per_s"][delay["delays_ticks"].index(ticks)]
        fit = {"lambda_per_s": lam_at, "delay_ticks": ticks}
        model = _model(record.zmp_xy_m[:, 1], record.zmp_command_xy_m[:, 1], fit, period,
                       transition)  # fmt: skip
        delay_ax.plot(
            t[near],
            model[near],
            ls=style,
            color="tab:red",
            label=f"model, δ_d={ticks * period:.3f} s, λ={fit['lambda_per_s']:.0f}/s",
        )
    delay_ax.set_ylabel("ZMP y [m]")
    delay_ax.set_title("transition into walking (Fig. 13 style): delay of the measured ZMP")

    curves = (("delay", "tab:red", "transition (step 2)"),
              ("zmp_walking", "tab:blue", "whole walk"),
              ("force_free_delay", "tab:purple", "vertical forces (N)"))  # fmt: skip
    for name, color, label in curves:
        f = fits[name]
        rms = np.array(f["rms_by_delay"])
        cost_ax.plot(1e3 * period * np.array(f["delays_ticks"]), rms / rms.min(), "o-",
                     color=color, label=f"{label}: best {1e3 * f['delay_s']:.0f} ms")  # fmt: skip
    cost_ax.set_xlabel("δ_d [ms]")
    cost_ax.set_ylabel("RMS / best RMS")
    cost_ax.set_title("output-error fit against the delay (best λ at each δ_d)")

    double = record.double_support()
    force_fit = fits["force_lambda"]
    model = _model(record.force_n, record.force_reference_n, force_fit, period, double)
    for foot, color in ((0, "tab:blue"), (1, "tab:orange")):
        name = ("left", "right")[foot]
        force_ax.plot(t[shown], record.force_n[shown, foot], color=color, label=f"{name} f_z")
        force_ax.step(t[shown], record.force_reference_n[shown, foot], where="post",
                      color=color, lw=0.8, alpha=0.6, label=f"{name} reference")  # fmt: skip
        force_ax.plot(t[shown], model[shown, foot], "--", color="k", lw=0.9,
                      label="model (55)" if foot == 0 else None)  # fmt: skip
    force_ax.set_ylabel("vertical force [N]")
    force_ax.set_xlabel("time [s]")
    force_ax.set_title(f"double support: λ_f={force_fit['lambda_per_s']:.1f}/s "
                       f"(R² {force_fit['r_squared']:.3f})")  # fmt: skip
    for ax in (zmp_ax, delay_ax, cost_ax, force_ax):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best", ncols=2)
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    return path
