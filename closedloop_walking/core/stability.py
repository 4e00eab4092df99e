"""The stability condition (4) and its form for the delayed first-order ZMP model,
(32)-(37), with truncated, periodic and anticipative tails, and under an external force of
known duration, (39)-(40).

(4): the CoM stays bounded iff x_u(t⁰) = ω ∫_{t⁰}^∞ x_z(τ) e^{−ω(τ−t⁰)} dτ.

With the ZMP of (21)-(23), every such integral over a window of time is linear in the
measured ZMP x_z^0, the command already sent x_z^*, and the MPC inputs u^k. This module
computes those linear weights in closed form; the IS-MPC uses them as its equality
constraint. Per axis; positions [m], times [s] measured from t⁰, rates [1/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.zmp_dynamics import ZmpModel

TAILS = ("truncated", "periodic", "anticipative")


def _exp_integral(
    rate_per_s: float, lo_s: np.ndarray | float, hi_s: np.ndarray | float
) -> np.ndarray:
    """∫_lo^hi e^{−r s} ds elementwise; 0 where lo ≥ hi or r = ∞ (hi may be ∞)."""
    lo = np.asarray(lo_s, dtype=float)
    hi = np.asarray(hi_s, dtype=float)
    if math.isinf(rate_per_s):
        return np.zeros(np.broadcast(lo, hi).shape)
    upper = np.where(np.isinf(hi), 0.0, np.exp(-rate_per_s * np.where(np.isinf(hi), 0.0, hi)))
    return np.where(lo < hi, (np.exp(-rate_per_s * lo) - upper) / rate_per_s, 0.0)


def stable_dcm_piecewise_constant(
    zmp_m: np.ndarray, dt_s: float, omega_per_s: float, final_zmp_m: float | None = None
) -> np.ndarray:
    """(4) for a ZMP held at ``zmp_m[k]`` over [kΔt, (k+1)Δt], then at ``final_zmp_m``
    (default: the last value) forever. Returns the stable DCM at t = kΔt, k = 0..N [m].
    """
    z = np.asarray(zmp_m, dtype=float).tolist()  # in floats: the same IEEE operations
    decay = math.exp(-omega_per_s * dt_s)
    dcm = z[-1] if final_zmp_m is None else float(final_zmp_m)
    out = [dcm]
    for zmp in reversed(z):
        dcm = zmp + decay * (dcm - zmp)
        out.append(dcm)
    return np.array(out[::-1])


@dataclass(frozen=True)
class LinearTerm:
    """``zmp0 · x_z^0 + command · x_z^* + inputs · U + constant``, a scalar per axis [m]."""

    zmp0: float
    command: float
    inputs: np.ndarray
    constant: float = 0.0

    def __call__(self, zmp0_m: float, command_m: float, inputs_m: np.ndarray) -> float:
        return float(
            self.zmp0 * zmp0_m + self.command * command_m + self.inputs @ inputs_m + self.constant
        )

    def __add__(self, other: LinearTerm) -> LinearTerm:
        return LinearTerm(
            self.zmp0 + other.zmp0,
            self.command + other.command,
            self.inputs + other.inputs,
            self.constant + other.constant,
        )

    def scaled(self, factor: float) -> LinearTerm:
        return LinearTerm(
            factor * self.zmp0, factor * self.command, factor * self.inputs, factor * self.constant
        )


class StabilityCondition:
    """Closed-form weights of the stability integral for the delayed ZMP model.

    ``omega_per_s`` ω of (1), ``zmp_model`` λ and δ_d of (19), ``dt_s`` Δt and
    ``n_inputs`` C of the IS-MPC.
    """

    def __init__(self, omega_per_s: float, zmp_model: ZmpModel, dt_s: float, n_inputs: int):
        if zmp_model.delay_s >= dt_s:
            raise ValueError(
                f"the ZMP delay must be shorter than Δt (δ_d={zmp_model.delay_s}, Δt={dt_s})"
            )
        self.omega = omega_per_s
        self.lam = zmp_model.lambda_per_s
        self.delay = zmp_model.delay_s
        self.dt = dt_s
        self.n_inputs = n_inputs

    # --------------------------------------------------------------- building block
    def _input_weights(self, k: np.ndarray, lo_s: float, hi_s: float) -> np.ndarray:
        """ω ∫_lo^hi u-step response of input k, times e^{−ω s}: the (35) summands."""
        w, lam = self.omega, self.lam
        start = self.delay + self.dt * np.asarray(k, dtype=float)  # s_k = δ_d + kΔt
        lo = np.maximum(lo_s, start)
        step = w * _exp_integral(w, lo, hi_s)
        if math.isinf(lam):
            return step
        relax = w * np.exp(-w * start) * _exp_integral(lam + w, lo - start, hi_s - start)
        return np.where(lo < hi_s, step - relax, 0.0)

    def window(self, start_s: float, end_s: float) -> LinearTerm:
        """ω ∫_{t⁰+start}^{t⁰+end} x_z(τ) e^{−ω(τ−t⁰)} dτ as a :class:`LinearTerm`.

        Inputs beyond the horizon are zero here (truncated); see :meth:`tail_weights`.
        """
        w, lam, d = self.omega, self.lam, self.delay
        zmp0 = command = 0.0
        # [0, δ_d]: x_z = x_z^* + (x_z^0 − x_z^*) e^{−λ s}, (21)
        lo, hi = max(start_s, 0.0), min(end_s, d)
        if lo < hi:
            e_w = float(_exp_integral(w, lo, hi))
            e_lw = float(_exp_integral(lam + w, lo, hi))
            zmp0 += w * e_lw
            command += w * (e_w - e_lw)
        # [δ_d, ∞): x_z = x̄_z^0 + Σ u^k (1 − e^{−λ(s − s_k)}), (23)
        lo = max(start_s, d)
        e_w = float(_exp_integral(w, lo, end_s))
        # x̄_z^0 = keep·x_z^0 + (1 − keep)·x_z^*, (22); no delay: x̄_z^0 = x_z^0
        keep = 1.0 if d == 0.0 else (0.0 if math.isinf(lam) else math.exp(-lam * d))
        zmp0 += w * e_w * keep
        command += w * e_w * (1.0 - keep)
        inputs = self._input_weights(np.arange(self.n_inputs), lo, end_s)
        return LinearTerm(zmp0, command, inputs)

    # --------------------------------------------------------------- (32)-(37)
    def delayed_part(self, zmp0_m: float, command_m: float) -> float:
        """x̄_φ of (34): the uncontrollable contribution of [t⁰, t⁰ + δ_d]."""
        return self.window(0.0, self.delay)(zmp0_m, command_m, np.zeros(self.n_inputs))

    def condition(self, tail: str = "truncated") -> LinearTerm:
        """Right-hand side of (4) as a function of (x_z^0, x_z^*, U): (36), or (37) when
        ``tail == "periodic"``. For "anticipative" add :meth:`tail_weights` · ũ (x̃_φ)."""
        if tail not in TAILS:
            raise ValueError(f"unknown tail {tail!r}; expected one of {TAILS}")
        term = self.window(0.0, math.inf)
        if tail == "periodic":
            # (37): inputs repeat every C samples, a geometric series of period CΔt
            period = 1.0 / (1.0 - math.exp(-self.omega * self.n_inputs * self.dt))
            term = LinearTerm(term.zmp0, term.command, term.inputs * period)
        return term

    def tail_weights(self, n_tail: int) -> np.ndarray:
        """Weights of the tail inputs ũ^k, k = C..C+n−1, in x̃_φ of (35)."""
        k = self.n_inputs + np.arange(n_tail)
        return self._input_weights(k, self.delay, math.inf)

    # --------------------------------------------------------------- (39)-(40)
    def under_external_force(self, kappa: float, offset_m: float, duration_s: float) -> LinearTerm:
        """(40): the stable DCM when the pendulum sees κ x_z − Δx'_c for ``duration_s``
        (δ_p > δ_d, (39)) and x_z afterwards; inputs beyond the horizon are zero."""
        if not duration_s > self.delay:
            raise ValueError(f"(39) needs δ_p > δ_d (δ_p={duration_s}, δ_d={self.delay})")
        w = self.omega
        during = self.window(0.0, duration_s).scaled(kappa)
        offset = LinearTerm(
            0.0, 0.0, np.zeros(self.n_inputs), -offset_m * (1.0 - math.exp(-w * duration_s))
        )
        after = self.window(duration_s, math.inf)
        return during + offset + after
