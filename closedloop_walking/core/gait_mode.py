"""What the robot is doing: the gait mode of the plan being executed, one rule for every loop.

``standing``: no step left to make, or the plan not started yet; ``recovery``: the steps a
standing recovery planned after a push (Sec. IV-E), until they are done; ``stopping``: the
velocity command is zero and the planner closes the gait with the feet side by side;
``walking``: steps planned and a non-zero command (or a fixed plan, with no planner).

The footstep reference stage decides the last two at its updates (:class:`GaitIntent`); the
mode of any tick follows from them and the plan being executed
(:func:`gait_mode`), so the in-process layer and the whole-body node, which receives the
intent with the plan, say the same.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from closedloop_walking.core.footsteps import FootstepPlan


class Mode(enum.Enum):
    STANDING = "standing"
    WALKING = "walking"
    STOPPING = "stopping"
    RECOVERY = "recovery"


@dataclass(frozen=True)
class GaitIntent:
    """What the reference stage decided at its last update besides the plan: a standing
    recovery's steps are made until ``recovering_until_s`` [s] (−inf: none), and
    ``stopping``: a planner follows a zero command (it closes the gait)."""

    recovering_until_s: float = -math.inf
    stopping: bool = False

    def recovering(self, t_s: float) -> bool:
        """The recovery's steps are being made at ``t_s`` [s] (the planner waits)."""
        return t_s < self.recovering_until_s


def gait_mode(plan: FootstepPlan, t_s: float, intent: GaitIntent = GaitIntent()) -> Mode:
    """The mode (module docstring) of the executed ``plan`` at ``t_s`` [s]."""
    if not plan.steps or t_s >= plan.end_s or (plan.starts_from_stance and t_s < plan.start_s):
        return Mode.STANDING
    if intent.recovering(t_s):
        return Mode.RECOVERY
    if intent.stopping:
        return Mode.STOPPING
    return Mode.WALKING
