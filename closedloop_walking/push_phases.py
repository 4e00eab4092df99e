"""Push thresholds over the phases of a gait cycle (Sec. VI-B), shared by the pendulum sweep
(:mod:`closedloop_walking.pendulum.sweep`) and the humanoid one
(:mod:`closedloop_walking.humanoid.sweep`), so that both push at the same phase.

Gait cycle: two steps of the unpushed walk, from the middle of its third single support to
the middle of its fifth (``CYCLE_SINGLE_SUPPORTS``); each foot swings once. Phase φ in
[0, 1) is the push start t_0 + φ (t_1 − t_0), rounded to whole milliseconds (the physics
step of both plants); ``N`` phases are φ = k / N, k = 0 … N − 1. Phase 0 is the middle of the
third single support, 0.5 the middle of the fourth; with nominal timings the two double
supports start at (1 − r) / 4 and (3 − r) / 4 and last r / 2 each, r the double support's
share of a step (JVRC-1: 0.2 s of 0.9 s, from phases 0.19 and 0.69 for 0.11).

Directions of the push force (world frame, horizontal; the walk heads +x):

- walking: ``lateral-swing``, along ±y towards the side of the swing foot (the foot in the
  air, or during a double support the one that lifts off next: the next step can catch the
  push), ``lateral-stance``, the opposite side (towards the support foot), and ``forward``
  (+x);
- standing: ``forward`` (+x), ``backward`` (−x), ``left`` (+y) and ``right`` (−y).

Each phase's threshold is found by bisection on the impulse [N s] of a 0.1 s push; the
summary of a direction is the median and the minimum over the phases.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot

PUSH_DURATION_S = 0.1
"""Length of every push [s] (Sec. VI-B)."""
CYCLE_SINGLE_SUPPORTS = (3, 5)
"""The gait cycle runs from the middle of the third single support to that of the fifth."""
WALKING_DIRECTIONS = ("lateral-swing", "lateral-stance", "forward")
STANDING_DIRECTIONS = ("forward", "backward", "left", "right")
_FIXED_DIRECTIONS_XY = {
    "forward": (1.0, 0.0),
    "backward": (-1.0, 0.0),
    "left": (0.0, 1.0),
    "right": (0.0, -1.0),
}
_PHASE_TIME_DECIMALS = 3
"""Push starts are rounded to this many decimals of a second (whole milliseconds)."""


@dataclass(frozen=True)
class SingleSupport:
    """One single support of a walk: [start_s, end_s) [s] and the foot in the air."""

    start_s: float
    end_s: float
    swing_foot: Foot


@dataclass(frozen=True)
class Bisection:
    """The largest survived impulse, the smallest failed one (None: the upper bound was
    survived) [N s], and every trial (impulse, survived) in order."""

    survived_ns: float
    failed_ns: float | None
    trials: tuple[tuple[float, bool], ...] = field(default=())


@dataclass(frozen=True)
class PushInstant:
    """When a push starts and where it points: its phase φ (None: standing), start [s] and
    the unit direction of its force (world, horizontal)."""

    phase: float | None
    start_s: float
    direction_xy: tuple[float, float]

    @property
    def label(self) -> str:
        """``φ=0.250 t=3.100 s`` (``t=2.000 s`` standing), for progress lines."""
        where = "" if self.phase is None else f"φ={self.phase:.3f} "
        return f"{where}t={self.start_s:.3f} s"

    def force_xy_n(self, impulse_ns: float) -> tuple[float, float]:
        """The force [N] of a push of ``impulse_ns`` [N s] over PUSH_DURATION_S."""
        force = impulse_ns / PUSH_DURATION_S
        return force * self.direction_xy[0], force * self.direction_xy[1]


@dataclass(frozen=True)
class PhaseThreshold:
    """The bisection of one push instant."""

    instant: PushInstant
    bisection: Bisection

    def line(self) -> str:
        """``φ=0.250 t=3.100 s: survived 12.50 N s (failed 13.75)``, for progress lines."""
        b = self.bisection
        failed = "-" if b.failed_ns is None else f"{b.failed_ns:.2f}"
        return f"{self.instant.label}: survived {b.survived_ns:.2f} N s (failed {failed})"

    def as_dict(self) -> dict:
        b, at = self.bisection, self.instant
        return {
            "phase": at.phase,
            "push_start_s": at.start_s,
            "direction_xy": list(at.direction_xy),
            "impulse_Ns": b.survived_ns,
            "failed_Ns": b.failed_ns,
            "trials": [{"impulse_Ns": i, "survived": ok} for i, ok in b.trials],
        }


def check_direction(direction: str, walking: bool) -> None:
    """InvalidInputError unless ``direction`` is one of the module docstring's names."""
    names = WALKING_DIRECTIONS if walking else STANDING_DIRECTIONS
    if direction not in names:
        what = "walking" if walking else "standing"
        raise InvalidInputError(f"push direction {direction!r} {what}: expected one of {names}")


def phase_fractions(n_phases: int) -> tuple[float, ...]:
    """φ = k / N, k = 0 … N − 1: N phases spread evenly over one cycle."""
    if isinstance(n_phases, bool) or not isinstance(n_phases, int) or n_phases < 1:
        raise InvalidInputError(f"phases: expected an integer >= 1, got {n_phases!r}")
    return tuple(k / n_phases for k in range(n_phases))


def gait_cycle(single_supports: Sequence[SingleSupport]) -> tuple[float, float]:
    """(t_0, t_1) [s]: the middles of the single supports ``CYCLE_SINGLE_SUPPORTS`` (counted
    from 1); InvalidInputError if the walk has fewer."""
    first, last = CYCLE_SINGLE_SUPPORTS
    if len(single_supports) < last:
        raise InvalidInputError(
            f"the unpushed walk has {len(single_supports)} single supports, fewer than the "
            f"{last} that span its gait cycle"
        )
    a, b = single_supports[first - 1], single_supports[last - 1]
    return 0.5 * (a.start_s + a.end_s), 0.5 * (b.start_s + b.end_s)


def check_phase(phase: float) -> None:
    """InvalidInputError unless ``phase`` φ lies in [0, 1) of a gait cycle."""
    if not 0.0 <= phase < 1.0:
        raise InvalidInputError(f"phase must lie in [0, 1), got {phase}")


def phase_time(cycle_s: tuple[float, float], phase: float) -> float:
    """t_0 + φ (t_1 − t_0) [s], rounded to whole milliseconds."""
    check_phase(phase)
    t0, t1 = cycle_s
    return round(t0 + phase * (t1 - t0), _PHASE_TIME_DECIMALS)


def swing_foot_at(single_supports: Sequence[SingleSupport], t_s: float) -> Foot:
    """The foot in the air at ``t_s`` [s], or the next to lift off (the swing foot of the
    first single support that ends after ``t_s``)."""
    for support in single_supports:
        if t_s < support.end_s:
            return support.swing_foot
    raise InvalidInputError(f"no single support ends after t = {t_s:g} s")


def walking_direction_xy(direction: str, swing_foot: Foot) -> tuple[float, float]:
    """The unit force direction (world) of a walking push (module docstring)."""
    check_direction(direction, walking=True)
    if direction == "forward":
        return 1.0, 0.0
    towards_swing = 1.0 if swing_foot is Foot.LEFT else -1.0
    return 0.0, towards_swing if direction == "lateral-swing" else -towards_swing


def standing_direction_xy(direction: str) -> tuple[float, float]:
    """The unit force direction (world) of a standing push (module docstring)."""
    check_direction(direction, walking=False)
    return _FIXED_DIRECTIONS_XY[direction]


def bisect_impulse(
    survives: Callable[[float], bool],
    max_impulse_ns: float,
    iterations: int,
    report: Callable[[float, bool], None] | None = None,
    scan_step_ns: float | None = None,
) -> Bisection:
    """The largest survived impulse [N s] by bisection: the unpushed run must survive
    (otherwise 0); then the bracket [survived, failed] is found, and each of ``iterations``
    steps halves it. The bracket: without ``scan_step_ns``, [0, ``max_impulse_ns``] (the
    upper bound tried first), which assumes survival monotone in the impulse; with it, from
    below: s, 2s, … until the first failure (or the upper bound), so that the result brackets
    the *first* failure even where a larger push survives above a smaller one that falls
    (measured on JVRC-1: 12-17.5 N s fall, 20 N s survives at the same instant). A failure
    between two scan points that both survive is not seen."""
    if not (max_impulse_ns > 0.0 and iterations >= 0):
        raise InvalidInputError(
            f"bisection: max_impulse_ns must be > 0 and iterations >= 0 "
            f"(got {max_impulse_ns}, {iterations})"
        )
    if scan_step_ns is not None and not 0.0 < scan_step_ns:
        raise InvalidInputError(f"bisection: scan_step_ns must be > 0, got {scan_step_ns}")
    trials: list[tuple[float, bool]] = []

    def trial(impulse: float) -> bool:
        ok = bool(survives(impulse))
        trials.append((impulse, ok))
        if report is not None:
            report(impulse, ok)
        return ok

    if not trial(0.0):
        return Bisection(0.0, 0.0, tuple(trials))
    lo, hi = 0.0, max_impulse_ns
    if scan_step_ns is not None:
        k = 1
        while k * scan_step_ns < max_impulse_ns and trial(k * scan_step_ns):
            lo, k = k * scan_step_ns, k + 1
        hi = min(k * scan_step_ns, max_impulse_ns)
    if hi == max_impulse_ns and trial(max_impulse_ns):
        return Bisection(max_impulse_ns, None, tuple(trials))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if trial(mid) else (lo, mid)
    return Bisection(lo, hi, tuple(trials))


def threshold_summary(thresholds: Sequence[PhaseThreshold]) -> dict:
    """JSON-ready ``{"median_Ns", "min_Ns", "per_phase": [...]}`` of one scheme and one
    direction, over its phases (in phase order); an empty sequence (the scheme fell
    unpushed, so no phase was pushed) has median and minimum 0."""
    impulses = [t.bisection.survived_ns for t in thresholds]
    return {
        "median_Ns": float(np.median(impulses)) if impulses else 0.0,
        "min_Ns": float(min(impulses)) if impulses else 0.0,
        "per_phase": [t.as_dict() for t in sorted(thresholds, key=lambda t: t.instant.start_s)],
    }


def threshold_table(
    entries: Sequence[tuple[str, str, PhaseThreshold]],
    schemes: Sequence[str],
    directions: Sequence[str],
) -> dict:
    """``{direction: {scheme: threshold_summary(...)}}`` of ``(scheme, direction,
    threshold)`` entries; a scheme without entries in a direction (fell unpushed) has the
    empty summary."""
    return {
        direction: {
            scheme: threshold_summary([t for s, d, t in entries if s == scheme and d == direction])
            for scheme in schemes
        }
        for direction in directions
    }
