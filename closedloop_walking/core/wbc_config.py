"""Configuration of the whole-body QP of Sec. VII: the gains of Table IV's tasks and the
contact switching, swing and joint-limit parameters (defaults documented)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TaskGains:
    """Weight [-], stiffness K_p [1/s²] and damping K_d [1/s] of one task (Table IV);
    K_d defaults to the critical 2√K_p."""

    weight: float
    stiffness_per_s2: float
    damping_per_s: float = math.nan

    def __post_init__(self) -> None:
        if math.isnan(self.damping_per_s):
            object.__setattr__(self, "damping_per_s", 2.0 * math.sqrt(self.stiffness_per_s2))
        values = (self.weight, self.stiffness_per_s2, self.damping_per_s)
        if not all(math.isfinite(x) and x >= 0.0 for x in values) or self.weight == 0.0:
            raise ValueError(f"task gains must be finite, >= 0, weight > 0: {values}")


@dataclass(frozen=True)
class WbcConfig:
    """Table IV's tasks, and the contact switching and limit parameters."""

    com: TaskGains = TaskGains(1e4, 100.0)
    cop: TaskGains = TaskGains(1e6, 1.0, 150.0)
    swing_foot: TaskGains = TaskGains(5000.0, 200.0)
    chest: TaskGains = TaskGains(200.0, 50.0)
    posture: TaskGains = TaskGains(10.0, 1.0)
    """Table IV's low-gain posture, on the leg joints (those between the base and a sole)."""
    upper_body_posture: TaskGains = TaskGains(1000.0, 10.0)
    """Not in Table IV: the posture of every other joint (arms, waist, neck). With Table
    IV's gains on them too, the CoM task swung JVRC-1's arms into their shoulder limits
    (shoulder pitch 0.6 rad off half-sitting) and it fell after 14 s at 0.2 m/s; with these
    it walks 20 s."""
    pelvis: TaskGains = TaskGains(50.0, 50.0)
    """Not in Table IV: the pelvis upright too. With the chest task alone, on a robot whose
    chest sits above waist joints (JVRC-1), the pelvis pitched 27° forward within 4 s of
    walking, the waist bending back under the posture task's weak hold."""
    contact_stiffness_per_s2: float = 2500.0
    """K_p [1/s²] holding a support sole's x, y, yaw (and normal in single support)."""
    swing_apex_height_m: float = 0.05
    """h [m]: swing apex above the higher of lift-off and landing heights."""
    swing_max_rise_speed_mps: float = math.inf
    """[m/s]: short swings rise less (``SwingTrajectory.max_rise_speed_mps``)."""
    swing_takeoff_fraction: float = 0.0
    swing_landing_fraction: float = 0.0
    swing_plateau_fraction: float = 0.0
    """Fractions of the swing duration: take-off (the sole lifts without moving forward),
    landing (it descends above its landing spot) and apex plateau of
    :class:`~closedloop_walking.core.swing.SwingTrajectory` (0: the plain quintics). Off by
    default: on JVRC-1 (0.2 m/s) with 0.15, 0.25, 0.2 an early touchdown on a 17 mm
    obstacle landed 5-7 mm instead of 29 mm short of its planned position, but the flat
    walk's tilt rose from 1.0° to 2.7° (faster swing, the real sole lagging the control
    robot's by up to 4 cm) and the 3 cm uneven ground and 5° slope still fell (5.3 s,
    7.5 s)."""
    swing_descends_through: bool = False
    """The swing reaches its target height still descending at
    ``late_touchdown_descent_mps`` (velocity continuous into the late-touchdown descent).
    Off: with 0.15 m/s (and the phases above) JVRC-1 fell on flat ground at 13 s."""
    touchdown_force_ratio: float = 0.1
    """Touchdown when the swing sole's measured normal force exceeds this fraction of m g."""
    late_touchdown_descent_mps: float = 0.05
    """[m/s]: descent of a swing sole past its planned touchdown until contact."""
    touchdown_compliance: bool = False
    """A support sole without a reference wrench — one that touched down before the plan's
    double support — complies in roll and pitch to a CoP at its centre ((13) with τ_r = 0)
    instead of being held at its touchdown orientation. See :meth:`_contact_rows`."""
    early_touchdown_unload_s: float = 0.0
    """[s]: a sole that touches down more than this before its planned touchdown gets a
    zero reference wrench until the plan's double support, so that FFDC (14)-(16) unloads
    it (0: off). See :meth:`_contact_rows`."""
    joint_limit_approach: float = 0.2
    """ρ [-]: fraction of the distance to a joint limit the joint may cover per tick."""
    regularization: float = 1e-6
    """ε [-]: weight of ‖a‖² (keeps the Hessian positive definite)."""

    def __post_init__(self) -> None:
        positive = (self.contact_stiffness_per_s2, self.touchdown_force_ratio)
        if not all(x > 0.0 for x in positive) or not 0.0 < self.joint_limit_approach <= 1.0:
            raise ValueError("contact stiffness, touchdown ratio > 0 and 0 < ρ <= 1 required")
        if self.swing_apex_height_m < 0.0 or self.late_touchdown_descent_mps < 0.0:
            raise ValueError("swing apex height and descent speed must be >= 0")
        if not self.early_touchdown_unload_s >= 0.0:
            raise ValueError("early touchdown unloading time must be >= 0")
        phases = (self.swing_takeoff_fraction, self.swing_landing_fraction)
        if min(phases) < 0.0 or sum(phases) >= 1.0 or not 0 <= self.swing_plateau_fraction < 1:
            raise ValueError("swing take-off + landing and plateau fractions must be in [0, 1)")
