"""Feasibility region and step position/timing solver of Sec. IV (Theorem 1, (41)-(52)).

The public names of its parts, in one place:
:mod:`~closedloop_walking.core.feasibility_region` (the region (41)-(47) and its
rectangles), :mod:`~closedloop_walking.core.feasibility_chain` (the pieces of O(t) and the
free phase ends with their bounds (43), (45)-(49)),
:mod:`~closedloop_walking.core.feasibility_solver` (the block coordinate descent (51)-(52)
and its line searches), with :mod:`~closedloop_walking.core.feasibility_iterate` (its
data), :mod:`~closedloop_walking.core.feasibility_plan` (its output plan and checks) and
:mod:`~closedloop_walking.core.feasibility_types` (its tuning, error and result).
"""

from closedloop_walking.core.feasibility_region import (
    FeasibilityRegion,
    double_support_rectangle,
    hull_rectangle_half_size,
    inscribed_half_size,
    mu_from_timings,
    timings_from_mu,
)
from closedloop_walking.core.feasibility_solver import FeasibilitySolver
from closedloop_walking.core.feasibility_types import (
    ActiveConstraints,
    FeasibilityError,
    FeasibilityParams,
    FeasibilityResult,
    steps_for_lagged_zmp,
)

__all__ = [
    "ActiveConstraints",
    "FeasibilityError",
    "FeasibilityParams",
    "FeasibilityRegion",
    "FeasibilityResult",
    "FeasibilitySolver",
    "double_support_rectangle",
    "hull_rectangle_half_size",
    "inscribed_half_size",
    "mu_from_timings",
    "steps_for_lagged_zmp",
    "timings_from_mu",
]
