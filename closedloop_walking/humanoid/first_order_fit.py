"""Fitting the first-order-with-delay response of the force-control models (Sec. VII-A).

The ZMP model (19), the per-foot CoP model (53) and the vertical force model (55) share one
form, ẋ = −λ (x − x_r(t − δ_d)). On a robot the reference is sent once per control period δ
and held over it (zero-order hold); with δ_d = d δ a whole number of periods, the model is
exactly, at the control ticks t_k = k δ,

    x[k+1] = a x[k] + (1 − a) x_r[k − d],   a = e^{−λ δ}   (19) sampled.

A fit is by *output error*: over each segment (a run of consecutive ticks where the fit
applies, e.g. one single support) the model starts from the measured value at the
segment's first tick and runs on the references alone; the squared error to the measurement
over the rest of the segment is minimised — a grid over d (whole periods) × a 1-D search
over log λ. Several channels (axes, feet) may share one (λ, d).

Arrays: ``(N,)`` or ``(N, m)`` (ticks × channels); any unit, the same for measurement and
reference; λ [1/s], δ [s].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter

from closedloop_walking.core.errors import InvalidInputError

LAMBDA_RANGE_PER_S = (0.5, 2000.0)
_GRID_POINTS = 41


@dataclass(frozen=True)
class FirstOrderFit:
    """(λ, δ_d) of the best fit and its quality on the fitted samples: RMS residual (the
    measurement's unit), R² = 1 − Σ residual² / Σ (measured − its mean)² (per channel
    means). ``rms_by_delay``: the best RMS at each delay of the grid (``delays_ticks``)."""

    lambda_per_s: float
    delay_ticks: int
    delay_s: float
    rms: float
    r_squared: float
    samples: int
    delays_ticks: tuple[int, ...]
    rms_by_delay: tuple[float, ...]
    lambda_by_delay_per_s: tuple[float, ...]

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class FitQuality:
    rms: float
    r_squared: float
    samples: int


def _as_channels(measured, reference, mask) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    y = np.asarray(measured, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    r = np.asarray(reference, dtype=float).reshape(y.shape)
    m = np.ones(y.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    m = np.broadcast_to(m[:, None] if m.ndim == 1 else m, y.shape)
    if y.ndim != 2 or len(y) < 2:
        raise InvalidInputError(f"need (N,) or (N, m) samples with N >= 2 (got {y.shape})")
    return y, r, m


def delayed(reference: np.ndarray, delay_ticks: int) -> np.ndarray:
    """u[k] = x_r[k − d], with x_r[0] before the first tick."""
    if delay_ticks < 0:
        raise InvalidInputError(f"delay must be >= 0 ticks (got {delay_ticks})")
    index = np.maximum(np.arange(len(reference)) - delay_ticks, 0)
    return reference[index]


def segments(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True in a 1-D mask."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def first_order_response(
    measured, reference, lambda_per_s: float, delay_ticks: int, period_s: float, mask=None
) -> np.ndarray:
    """The modelled x of (19)/(53)/(55) sampled (module docstring), restarted from the
    measurement at the first tick of each segment of ``mask``; NaN outside the mask."""
    y, r, m = _as_channels(measured, reference, mask)
    a = math.exp(-lambda_per_s * period_s)
    u = delayed(r, delay_ticks)
    out = np.full(y.shape, np.nan)
    for c in range(y.shape[1]):
        for start, end in segments(m[:, c]):
            x0 = y[start, c]
            out[start, c] = x0
            driven = lfilter([1.0 - a], [1.0, -a], u[start : end - 1, c])
            out[start + 1 : end, c] = driven + x0 * a ** np.arange(1, end - start)
    return out if np.ndim(measured) == 2 else out[:, 0]


def usable_mask(measured, reference, mask, max_delay_ticks: int) -> np.ndarray:
    """The mask restricted to finite measurements whose references, up to
    ``max_delay_ticks`` back, are finite: every delay of a grid then fits the same samples."""
    y, r, m = _as_channels(measured, reference, mask)
    ok = m & np.isfinite(y)
    for d in range(max_delay_ticks + 1):
        ok &= np.isfinite(delayed(r, d))
    return ok


def _fitted_samples(mask: np.ndarray) -> np.ndarray:
    """The samples a fit is scored on: the mask without each segment's first tick (where
    the model equals the measurement by construction)."""
    scored = mask.copy()
    for c in range(mask.shape[1]):
        for start, _ in segments(mask[:, c]):
            scored[start, c] = False
    return scored


def fit_quality(measured, modelled, mask) -> FitQuality:
    """RMS and R² of ``modelled`` on the scored samples of ``mask`` (see FirstOrderFit)."""
    y, model, m = _as_channels(measured, modelled, mask)
    scored = _fitted_samples(m) & np.isfinite(model)
    n = int(scored.sum())
    if n == 0:
        return FitQuality(math.nan, math.nan, 0)
    residual = np.where(scored, model - y, 0.0)
    means = np.array([y[scored[:, c], c].mean() if scored[:, c].any() else 0.0
                      for c in range(y.shape[1])])  # fmt: skip
    spread = np.where(scored, y - means, 0.0)
    total = float(np.sum(spread**2))
    ss = float(np.sum(residual**2))
    return FitQuality(math.sqrt(ss / n), 1.0 - ss / total if total > 0 else math.nan, n)


def _best_lambda(y, r, m, delay_ticks, period_s, bounds) -> tuple[float, float]:
    """(λ, RMS) minimising the output error at one delay: a log grid, then a bounded search
    between the grid neighbours of its best point."""

    def rms(log_lambda: float) -> float:
        model = first_order_response(y, r, math.exp(log_lambda), delay_ticks, period_s, m)
        quality = fit_quality(y, model, m)
        return quality.rms if quality.samples else math.inf

    grid = np.linspace(math.log(bounds[0]), math.log(bounds[1]), _GRID_POINTS)
    costs = [rms(g) for g in grid]
    i = int(np.argmin(costs))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    best = minimize_scalar(rms, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    if best.fun <= costs[i]:
        return math.exp(best.x), float(best.fun)
    return math.exp(grid[i]), float(costs[i])


def fit_first_order(
    measured,
    reference,
    period_s: float,
    mask=None,
    delays_ticks=range(0, 11),
    lambda_range_per_s: tuple[float, float] = LAMBDA_RANGE_PER_S,
) -> FirstOrderFit:
    """Best (λ, d) of the sampled model (module docstring) over ``delays_ticks`` × λ in
    ``lambda_range_per_s``. InvalidInputError if no sample can be fitted."""
    delays = tuple(int(d) for d in delays_ticks)
    if not delays or min(delays) < 0 or not period_s > 0.0:
        raise InvalidInputError(f"need delays >= 0 and a period > 0 (got {delays}, {period_s})")
    y, r, m = _as_channels(measured, reference, mask)
    m = usable_mask(y, r, m, max(delays))
    if not _fitted_samples(m).any():
        raise InvalidInputError("no samples to fit: every segment is a single tick or empty")
    results = [_best_lambda(y, r, m, d, period_s, lambda_range_per_s) for d in delays]
    k = int(np.argmin([rms for _, rms in results]))
    lam, d = results[k][0], delays[k]
    quality = fit_quality(y, first_order_response(y, r, lam, d, period_s, m), m)
    return FirstOrderFit(
        lambda_per_s=lam, delay_ticks=d, delay_s=d * period_s, rms=quality.rms,
        r_squared=quality.r_squared, samples=quality.samples, delays_ticks=delays,
        rms_by_delay=tuple(rms for _, rms in results),
        lambda_by_delay_per_s=tuple(lam for lam, _ in results),
    )  # fmt: skip


def evaluate_first_order(
    measured, reference, lambda_per_s: float, delay_ticks: int, period_s: float, mask=None
) -> FitQuality:
    """How well given (λ, d) predict a run (no fitting), on the same samples a fit uses."""
    y, r, m = _as_channels(measured, reference, mask)
    m = usable_mask(y, r, m, delay_ticks)
    model = first_order_response(y, r, lambda_per_s, delay_ticks, period_s, m)
    return fit_quality(y, model, m)


def jitter(values, mask, window_ticks: int = 5) -> float:
    """RMS of the signal minus its centred moving average over ``window_ticks`` on the mask
    (vibration, Sec. VII-A steps 4 and 6), in the signal's unit; NaN without samples."""
    y, _, m = _as_channels(values, values, mask)
    kernel = np.ones(window_ticks) / window_ticks
    deviations = []
    for c in range(y.shape[1]):
        for start, end in segments(m[:, c] & np.isfinite(y[:, c])):
            if end - start > window_ticks:
                seg = y[start:end, c]
                smooth = np.convolve(seg, kernel, mode="valid")
                half = window_ticks // 2
                deviations.append(seg[half : half + len(smooth)] - smooth)
    if not deviations:
        return math.nan
    return float(np.sqrt(np.mean(np.concatenate(deviations) ** 2)))
