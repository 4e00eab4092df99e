"""First-order foot models of the force distribution, Sec. V-A (53)-(58).

Each foot's CoP c follows its reference c_r through the first-order delayed model (53)
(rate λ_c, delay δ_d: the per-foot twin of (19)), and each vertical force f its reference
f_r through the same model with rate λ_f (55); (58) samples them every Δt and (57) splits
the weight between the soles. :class:`ContactModelState` holds the models' state at t⁰:
per foot the current CoP c^0 and the reference being applied c^* (in the sole frame),
the current force f^0 and its reference f^*.

Positions [m] in the world frame unless named ``_in_sole``; forces [N].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.config import GRAVITY_MPS2
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot


# ---------------------------------------------------------------------------- the models
def delayed_first_order_coefficients(
    lambda_per_s: float, dt_s: float, delay_s: float
) -> tuple[float, float, float]:
    """(α, β, a) of (58): x^{i+1} = α r^{i−1} + β r^i + a x^i.

    α = (e^{λδ_d} − 1) e^{−λΔt} (written e^{−λ(Δt−δ_d)} − e^{−λΔt}, which cannot overflow),
    β = 1 − e^{−λ(Δt−δ_d)}, a = e^{−λΔt}; α + β + a = 1. Requires 0 <= δ_d < Δt.
    """
    if not (0.0 <= delay_s < dt_s) or not lambda_per_s > 0.0:
        raise InvalidInputError(f"(58) needs 0 <= δ_d < Δt and λ > 0 (δ_d={delay_s}, Δt={dt_s})")
    a = math.exp(-lambda_per_s * dt_s)
    after_delay = math.exp(-lambda_per_s * (dt_s - delay_s))
    return after_delay - a, 1.0 - after_delay, a


def delayed_first_order_samples(
    x0: np.ndarray | float,
    applied_reference: np.ndarray | float,
    references: np.ndarray,
    lambda_per_s: float,
    dt_s: float,
    delay_s: float,
) -> np.ndarray:
    """(58): x^0..x^K at t^i = t⁰ + iΔt of ẋ = −λ (x − x_r(t − δ_d)), (53)/(55).

    ``x0`` is x(t⁰), ``applied_reference`` x^* (held before t⁰, so it drives [t⁰, t⁰ + δ_d)),
    ``references`` (K, ...) the r^i held over [t^i, t^{i+1}). Integrating (53) over
    [t^i, t^i + δ_d) towards r^{i−1} (r^{−1} = x^*), then over [t^i + δ_d, t^{i+1}) towards
    r^i gives x^{i+1} = r^i (1 − e^{−λ(Δt−δ_d)}) + r^{i−1} (1 − e^{−λδ_d}) e^{−λ(Δt−δ_d)}
    + x^i e^{−λΔt}, and (1 − e^{−λδ_d}) e^{−λ(Δt−δ_d)} = (e^{λδ_d} − 1) e^{−λΔt}: the
    printed (58) for both i = 1 and i >= 2, with λ_c (resp. λ_f) where it prints λ.
    """
    alpha, beta, a = delayed_first_order_coefficients(lambda_per_s, dt_s, delay_s)
    refs = np.asarray(references, dtype=float)
    out = np.empty((len(refs) + 1,) + refs.shape[1:])
    out[0] = x0
    previous = np.asarray(applied_reference, dtype=float)
    for i, r in enumerate(refs):
        out[i + 1] = alpha * previous + beta * r + a * out[i]
        previous = r
    return out


def delayed_first_order_response(
    t_since_t0_s: np.ndarray,
    x0: float,
    applied_reference: float,
    reference: float,
    lambda_per_s: float,
    delay_s: float,
) -> np.ndarray:
    """(54)/(55): x(t⁰ + t) under x^* on [t⁰, t⁰ + δ_d), then ``reference`` held.

    x̄^0 = x^* + (x^0 − x^*) e^{−λδ_d}; x(t) = x_r + (x̄^0 − x_r) e^{−λ(t − (t⁰ + δ_d))} for
    t >= t⁰ + δ_d (the paper states it over one Δt), and the response to x^* before.
    """
    t = np.atleast_1d(np.asarray(t_since_t0_s, dtype=float))
    bar0 = applied_reference + (x0 - applied_reference) * math.exp(-lambda_per_s * delay_s)
    early = applied_reference + (x0 - applied_reference) * np.exp(-lambda_per_s * t)
    late = reference + (bar0 - reference) * np.exp(-lambda_per_s * (t - delay_s))
    return np.where(t < delay_s, early, late)


def vertical_forces(
    zmp_xy_m: np.ndarray, left_xy_m: np.ndarray, right_xy_m: np.ndarray, weight_n: float
) -> tuple[np.ndarray, np.ndarray]:
    """(57): f_R = m g γ, f_L = m g (1 − γ) at each ZMP (K, 2) [N].

    γ is the projection of p_z − p_L on p_R − p_L divided by |p_R − p_L|², clipped to
    [0, 1] (Fig. 8); p_L, p_R are the sole origins. Coincident soles share the weight.
    """
    axis = np.asarray(right_xy_m, dtype=float) - left_xy_m
    length2 = float(axis @ axis)
    zmp = np.asarray(zmp_xy_m, dtype=float).reshape(-1, 2)
    if length2 < 1e-12:
        gamma = np.full(len(zmp), 0.5)
    else:
        gamma = np.minimum(np.maximum((zmp - left_xy_m) @ axis / length2, 0.0), 1.0)
    return weight_n * (1.0 - gamma), weight_n * gamma


def force_references(
    targets_n: np.ndarray,
    force0_n: float,
    applied_reference_n: float,
    coefficients: tuple[float, float, float],
    lower_n: float,
    upper_n: float,
) -> tuple[np.ndarray, np.ndarray]:
    """References f_r^0..f_r^{K−1} and modelled forces f^0..f^K that reach ``targets_n``
    (f^1..f^K desired by (57)) through (55) sampled by (58).

    (58) solved for its newest reference: f_r^i = (f^{i+1} − a f^i − α f_r^{i−1}) / β with
    f_r^{−1} = f^*, clipped to [``lower_n``, ``upper_n``]; the next step starts from the
    modelled force that the clipped reference really gives.
    """
    alpha, beta, a = coefficients
    refs = np.empty(len(targets_n))
    forces = np.empty(len(targets_n) + 1)
    forces[0] = force = float(force0_n)
    previous = float(applied_reference_n)
    for i, target in enumerate(targets_n.tolist()):
        r = min(max((target - a * force - alpha * previous) / beta, lower_n), upper_n)
        force = alpha * previous + beta * r + a * force  # (58)
        refs[i], forces[i + 1], previous = r, force, r
    return refs, forces


def references_from_samples(
    samples: np.ndarray,
    x0: np.ndarray,
    applied_reference: np.ndarray,
    inverse: np.ndarray,
    free0: np.ndarray,
    free_applied: np.ndarray,
) -> np.ndarray:
    """r^0..r^{n−1} from modelled x^1..x^n (n, ...): (58) solved for its references.

    (58) stacked is x^{1..n} = M r + m_0 x^0 + m_* x^*; ``inverse`` is M^{−1} (n, n),
    ``free0``/``free_applied`` are m_0, m_* (n,) (:class:`ForceDistribution` builds them).
    """
    free = np.multiply.outer(free0, x0) + np.multiply.outer(free_applied, applied_reference)
    return inverse @ (samples - free)


@dataclass(frozen=True)
class FootModelState:
    """One foot's state of (53)/(55) at t⁰: current CoP c^0 and applied reference c^* in the
    sole frame [m], current vertical force f^0 and applied reference f^* [N]."""

    cop_in_sole_xy_m: np.ndarray
    cop_reference_in_sole_xy_m: np.ndarray
    force_n: float
    force_reference_n: float

    @staticmethod
    def loaded(force_n: float) -> FootModelState:
        """CoP and reference at the sole origin, force and reference ``force_n``."""
        return FootModelState(np.zeros(2), np.zeros(2), force_n, force_n)


@dataclass(frozen=True)
class ContactModelState:
    """The state of both feet; ``solution.next_state`` carries it to the next Δt."""

    left: FootModelState
    right: FootModelState

    @staticmethod
    def standing(mass_kg: float) -> ContactModelState:
        """Half the weight on each foot, CoPs at the sole origins."""
        half = 0.5 * mass_kg * GRAVITY_MPS2
        return ContactModelState(FootModelState.loaded(half), FootModelState.loaded(half))

    def foot(self, foot: Foot) -> FootModelState:
        return self.left if foot is Foot.LEFT else self.right
