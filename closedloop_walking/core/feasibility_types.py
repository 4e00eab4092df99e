"""The feasibility solver's tuning, error and result, and the tolerances its parts
share (Sec. IV)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.feasibility_region import FeasibilityRegion
from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.zmp_dynamics import ZmpModel

_MIN_REMAINING_S = 1e-6  # the current phase ends after t⁰, so the new plan keeps its phase
_TOL_M = 1e-5  # region and slack tolerance [m] (the timings QP linearizes the DS pieces)
_TOL_S = 1e-9  # duration tolerance [s]
_KIN_TOL_M = 1e-6  # kinematic tolerance [m] (the QPs meet their bounds within 1e-7)
_ACTIVE_TOL = 1e-6  # a bound counts as active within this [m] or [s]
_PHASES = ("double_support", "single_support", "step")


class FeasibilityError(InvalidInputError):
    """A plan, bound or state that the feasibility solver refuses (Sec. IV)."""


@dataclass(frozen=True)
class FeasibilityParams:
    """Tuning of the feasibility solver (not printed in the paper; defaults documented).

    ``n_ds``: N_ds, ZMP positions per double support (43); 4 puts them Δt = 0.05 s apart in
    the nominal 0.2 s double support. ``slack_weight_per_m2``: w_s >> 1 of (51).
    ``slack_linear_weight_per_m``: w_1 of a term w_1 Σ s, s >= 0, added to it (not in the
    paper): with w_s ‖s‖² alone an active row keeps a slack λ / (2 w_s) (40 µm seen for a
    3 cm push), and the IS-MPC is then infeasible; an exact penalty makes s = 0 whenever
    the multiplier λ < w_1, so s is "non-zero only when the constraints are not
    satisfied" (Sec. IV-C).
    ``step_weight_per_m2``: K_s of (52). ``timing_weight``: weight of the μ term of (51) (1 in
    the paper). ``timing_relative_weight``: ε of a term ε (μ/μ̂ − 1)² ≈ ε (ω Δt)² added to it
    (not in the paper): a phase end 3 s ahead has e^{−2ω·3} ≈ 1e-9 of the weight of the next
    one in Σ (μ̂ − μ)², which leaves it undetermined. ``timing_steps``: steps after the
    current one whose phase times are free.
    ``square_side_m``: side of the later ZMP squares (Sec. IV-B; None: s_y/√2).
    """

    n_ds: int = 4
    slack_weight_per_m2: float = 1e6
    slack_linear_weight_per_m: float = 1e4
    step_weight_per_m2: float = 1.0
    timing_weight: float = 1.0
    timing_relative_weight: float = 1e-4
    timing_steps: int = 3
    square_side_m: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.n_ds, int) and self.n_ds >= 1):
            raise FeasibilityError(f"n_ds must be an integer >= 1 (got {self.n_ds!r})")
        if not (isinstance(self.timing_steps, int) and self.timing_steps >= 1):
            raise FeasibilityError(f"timing_steps must be an integer >= 1 ({self.timing_steps!r})")
        names = ("slack_weight_per_m2", "step_weight_per_m2", "timing_weight")
        names += ("slack_linear_weight_per_m",)
        for name in names + ("timing_relative_weight",):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise FeasibilityError(f"{name} must be finite and > 0 (got {value})")
        side = self.square_side_m
        if side is not None and not (math.isfinite(side) and side > 0.0):
            raise FeasibilityError(f"square_side_m must be finite and > 0 (got {side})")


# ---------------------------------------------------------------------------- solver output
@dataclass(frozen=True)
class ActiveConstraints:
    """Constraints at their limits in the output plan ("slack variables s ... to retrieve the
    parameters bound with the activated constraints", Sec. IV-A).

    ``stability_rows``: rows (0: x+, 1: y−, 2: x−, 3: y+) of (44) with non-zero slack;
    ``kinematic``: (step, "x"|"y", "min"|"max") of (29) in the previous sole's frame;
    ``timing``: (step, "double_support"|"single_support"|"step", "min"|"max") of (48).
    """

    stability_rows: tuple[int, ...]
    kinematic: tuple[tuple[int, str, str], ...]
    timing: tuple[tuple[int, str, str], ...]


@dataclass(frozen=True, eq=False)
class FeasibilityResult:
    """One feasibility update at t⁰.

    ``plan`` is the input object itself when it was already feasible (``changed`` false).
    ``costs``: the exact cost (51) after each of the four QPs (empty when unchanged);
    ``step_fractions``: the part of each QP's step that was kept (1: all of it, 0: none);
    ``failed_qps``: QPs (0-3) that the solver could not solve (their block
    kept the previous point).
    ``slack_m``: per row of (44), how far the DCM stays outside ``region_after`` [m];
    ``feasible``: the DCM is inside ``region_after``; ``active``: the constraints at their
    limits, found on first access (a diagnostic the control loop does not need each Δt).
    """

    plan: FootstepPlan
    changed: bool
    feasible: bool
    region_before: FeasibilityRegion
    region_after: FeasibilityRegion
    slack_m: np.ndarray
    costs: tuple[float, ...]
    step_fractions: tuple[float, ...]
    failed_qps: tuple[int, ...] = ()
    _find_active: Callable[[], ActiveConstraints] | None = field(default=None, repr=False)

    @cached_property
    def active(self) -> ActiveConstraints:
        """Stability rows with slack, (29) and (48) bounds met within 1 µm / 1 µs."""
        if self._find_active is None:
            return ActiveConstraints((), (), ())
        return self._find_active()


def steps_for_lagged_zmp(steps, zmp_model: ZmpModel):
    """``steps`` (a StepConfig) with no double support shorter than ~2 (δ_d + 1/λ) (capped
    at the nominal one): the region (44) assumes a ZMP without lag, while the real one
    needs about that long to slide from one sole to the other (19)."""
    shortest = min(
        max(steps.double_support_min_s, 2.0 * zmp_model.response_s),
        steps.nominal_double_support_s,
    )
    return replace(steps, double_support_min_s=shortest)
