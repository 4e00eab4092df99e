"""When an IS-MPC update is due: the one rule of every loop and node.

The pendulum layer (feasibility, IS-MPC, force distribution; Sec. III-V) runs every Δt, the
whole-body layer every δ (Sec. VII). An update runs at the first whole-body tick, then at the
first tick at or after each multiple of Δt from it: every Δt/δ ticks when δ divides Δt;
otherwise (HRP-2KAI: Δt = 50 ms, δ = 4 ms) the interval alternates between the two nearest
multiples of δ while the MPC's model assumes Δt, a small bounded mismatch. Ticks that come
more than Δt apart (a free-running controller that missed sensor ticks) skip the multiples
they passed: the next update stays on the grid and comes once, not as a burst.
"""

from __future__ import annotations

import math

TOLERANCE_S = 1e-9
"""A tick this close before a multiple of Δt is at it [s] (times are sums of floats)."""


class UpdateClock:
    """The update times t⁰ on the grid t_first + k Δt (``period_s`` = Δt [s])."""

    def __init__(self, period_s: float):
        if not period_s > 0.0:
            raise ValueError(f"the update period must be > 0 s, got {period_s}")
        self.period_s = period_s
        self.next_s = -math.inf
        """The next grid time [s] (−inf: before the first update)."""

    def due(self, t_s: float) -> bool:
        """An update is due at the tick ``t_s`` [s]."""
        return t_s >= self.next_s - TOLERANCE_S

    def tick(self, t_s: float) -> bool:
        """Whether an update runs at the tick ``t_s`` [s]; if it does, the next grid time
        after ``t_s`` becomes due."""
        if not self.due(t_s):
            return False
        base = t_s if math.isinf(self.next_s) else self.next_s
        self.next_s = base + self.period_s
        while self.next_s <= t_s + TOLERANCE_S:  # ticks missed for longer than Δt
            self.next_s += self.period_s
        return True
