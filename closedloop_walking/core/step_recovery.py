"""Stepping recovery while standing, Sec. IV-E and VII-C.

Standing, the feasibility region (44) of the empty plan is a rectangle of DCM positions
that the ZMP alone can capture. When the measured DCM leaves it, the robot must step:

- the support foot is chosen from the side of the region the DCM violates: for a frontal
  violation (along the stance's x axis) the foot closest to the DCM, otherwise the foot
  furthest from it (Sec. VII-C);
- no footstep plan is predefined: the reference is to step in place (the swing foot back
  where it is, then the support foot beside it, ending standing), and the feasibility solver
  (Sec. IV) moves the steps and their timings until the DCM is inside the plan's region.

Once the recovery plan has ended standing, the robot is back to standing with an empty
plan. Positions [m] in the world frame, times [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import require_finite
from closedloop_walking.core.feasibility import FeasibilityResult, FeasibilitySolver
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, Stance

# Two feet this close to equally far from the DCM [m] are a tie, resolved to the left foot:
# a straight forward push leaves the DCM midway up to rounding (1e-15 m), whose sign must not
# pick the foot.
TIE_M = 1e-3


@dataclass(frozen=True)
class Recovery:
    """A triggered recovery: the support foot chosen, why, and the feasibility output."""

    support: Foot
    frontal: bool
    result: FeasibilityResult

    @property
    def plan(self) -> FootstepPlan:
        return self.result.plan


def choose_support_foot(
    stance: Stance, dcm_xy_m: np.ndarray, violation_m: np.ndarray
) -> tuple[Foot, bool]:
    """Support foot for a recovery step (Sec. VII-C) from the region's row violations
    (rows x+, y−, x−, y+ of (26)): frontal → the foot closest to the DCM, else the furthest.
    Returns the foot and whether the violation was frontal; distances within
    :data:`TIE_M` count as equal (the left foot is then the closest)."""
    frontal = max(violation_m[0], violation_m[2]) >= max(violation_m[1], violation_m[3])
    dcm = np.asarray(dcm_xy_m, dtype=float)
    left = np.linalg.norm(dcm - stance.left.xy)
    right = np.linalg.norm(dcm - stance.right.xy)
    closest = Foot.LEFT if left <= right + TIE_M else Foot.RIGHT
    return (closest if frontal else closest.other), frontal


class StandingRecovery:
    """Detects when standing is no longer feasible and plans recovery steps (Sec. IV-E).

    ``solver`` is the feasibility solver; ``steps`` the robot's StepConfig (nominal phase
    durations of the reference); ``margin_m`` shrinks the standing region (the paper sets
    its ZMP region "intentionally smaller" so that steps trigger before the limit).
    """

    def __init__(self, solver: FeasibilitySolver, steps, margin_m: float = 0.0):
        self.solver = solver
        self.steps = steps
        self.margin_m = margin_m

    def reference_plan(self, stance: Stance, t_s: float, support: Foot) -> FootstepPlan:
        """Step in place from ``t_s``: a double support onto ``support``, the other foot
        swings back to where it is, then ``support`` steps beside it; ends standing.

        The phases are as short as the bounds (48) allow, not the nominal ones: from the
        moment the ZMP is on the support sole the DCM diverges sideways, away from it, and
        the swing foot must land before it leaves the sole's lateral reach. With the nominal
        single support the solver only shortens it once the measured DCM is already too far
        (seen on JVRC-1 in MuJoCo: a 0.59 s single support, 0.2 m of lateral divergence)."""
        ds = self.steps.double_support_min_s
        ss = max(self.steps.single_support_min_s, self.steps.step_min_s - ds)
        swing = support.other
        t_ds0 = t_s + ds
        t_s0 = t_ds0 + ss
        t_ds1 = t_s0 + ds
        t_s1 = t_ds1 + ss
        t_ds2 = t_s1 + ds
        steps = (
            Footstep(support, stance.sole(support), t_ds0, t_s0),
            Footstep(swing, stance.sole(swing), t_ds1, t_s1),
            Footstep(support, stance.sole(support), t_ds2, t_ds2),
        )
        return FootstepPlan(stance=stance, start_s=t_s, steps=steps, ends_standing=True)

    def update(
        self,
        t_s: float,
        stance: Stance,
        dcm_xy_m: np.ndarray,
        zmp_xy_m: np.ndarray,
        omega_per_s: float,
        lag_s: float = 0.0,
    ) -> Recovery | None:
        """None while the DCM is inside the standing region (by ``margin_m``); otherwise the
        recovery plan the feasibility solver made from the step-in-place reference.

        The region (44) assumes the ZMP goes where it is asked at once; the real one follows
        (19). ``lag_s`` (about δ_d + 1/λ) accounts for it: the DCM is judged where it will be
        when the ZMP starts to move, x_z + (x_u − x_z) e^{ω lag} by (3) with the ZMP held.
        """
        dcm = require_finite("measured DCM", dcm_xy_m, (2,))
        zmp = require_finite("measured ZMP", zmp_xy_m, (2,))
        t_eff = t_s + lag_s
        dcm_eff = zmp + (dcm - zmp) * np.exp(omega_per_s * lag_s)
        region = self.solver.region(FootstepPlan.standing(stance), t_eff)
        if region.contains(dcm_eff, self.margin_m):
            return None
        support, frontal = choose_support_foot(stance, dcm_eff, region.violation_m(dcm_eff))
        reference = self.reference_plan(stance, t_s, support)
        result = self.solver.solve(reference, t_eff, dcm_eff)
        return Recovery(support=support, frontal=frontal, result=result)
