"""Push robustness of the humanoid in MuJoCo: per scheme, the largest survived push (Sec. VI-B).

A push of 0.1 s on the base body, by bisection on its impulse [N s] between 0 and
``max_impulse_ns``:

- ``walking``: walking forward at 0.15 m/s, the push starts in the middle of the third
  single support of the scheme's own unpushed run (so every scheme is pushed at the same
  phase of its gait); a lateral push points to the side of the swinging foot (the next
  step can catch it: from the support foot towards the CoM), a forward push along +x
  (world; the robot starts facing +x and walks straight). Survived: did not fall and ends
  within 0.5 m of where the velocity command leads;
- ``standing``: standing still (recovery steps allowed, Sec. IV-E), the push starts at 2 s,
  lateral along +y, forward along +x. Survived: did not fall (base above 60 % of its start
  height and tilted less than 30° throughout, so upright at the end).

Bisection: the unpushed run must survive (otherwise 0), then each step halves the bracket
[survived, failed]; the result is the largest impulse that was survived.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.simulate import SimPush, SimulationSpec, run_simulation

PUSH_DURATION_S = 0.1
PUSHED_SINGLE_SUPPORT = 3  # the third single support of the walk
STANDING_PUSH_S = 2.0
DIRECTIONS = ("lateral", "forward")
PHASES = ("walking", "standing")


@dataclass(frozen=True)
class PushSweepSetup:
    """What is held fixed while the impulse varies."""

    robot: object  # RobotConfig
    direction: str = "lateral"
    phase: str = "walking"
    vx_mps: float = 0.15
    walking_duration_s: float = 10.0  # the command holds until 3 s before the end
    standing_duration_s: float = 6.0
    max_impulse_ns: float = 60.0
    iterations: int = 8
    final_error_limit_m: float = 0.5
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS or self.phase not in PHASES:
            raise InvalidInputError(
                f"direction must be one of {DIRECTIONS} and phase one of {PHASES} "
                f"(got {self.direction!r}, {self.phase!r})"
            )
        if not (self.max_impulse_ns > 0.0 and self.iterations >= 0):
            raise InvalidInputError("max_impulse_ns must be > 0 and iterations >= 0")

    def spec(self, scheme: str, pushes: tuple[SimPush, ...] = ()) -> SimulationSpec:
        walking = self.phase == "walking"
        return SimulationSpec(
            robot=self.robot, scheme=scheme, vx_mps=self.vx_mps if walking else 0.0,
            duration_s=self.walking_duration_s if walking else self.standing_duration_s,
            pushes=pushes, robot_file=self.robot_file,
        )  # fmt: skip


@dataclass(frozen=True)
class PushTiming:
    """When the push starts [s] and the unit direction of its force (world, horizontal)."""

    start_s: float
    direction_xy: tuple[float, float]

    def push(self, impulse_ns: float) -> SimPush:
        force = impulse_ns / PUSH_DURATION_S
        fx, fy = (force * v for v in self.direction_xy)
        return SimPush(self.start_s, (fx, fy, 0.0), PUSH_DURATION_S)


@dataclass(frozen=True)
class Bisection:
    """The largest survived impulse, the smallest failed one (None: the upper bound was
    survived) [N s], and every trial (impulse, survived) in order."""

    survived_ns: float
    failed_ns: float | None
    trials: tuple[tuple[float, bool], ...] = field(default=())


def bisect_impulse(
    survives: Callable[[float], bool],
    max_impulse_ns: float,
    iterations: int,
    report: Callable[[float, bool], None] | None = None,
) -> Bisection:
    """Bisection of a survival test that is monotone in the impulse (module docstring)."""
    trials: list[tuple[float, bool]] = []

    def trial(impulse: float) -> bool:
        ok = bool(survives(impulse))
        trials.append((impulse, ok))
        if report is not None:
            report(impulse, ok)
        return ok

    if not trial(0.0):
        return Bisection(0.0, 0.0, tuple(trials))
    if trial(max_impulse_ns):
        return Bisection(max_impulse_ns, None, tuple(trials))
    lo, hi = 0.0, max_impulse_ns
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if trial(mid) else (lo, mid)
    return Bisection(lo, hi, tuple(trials))


def survived(setup: PushSweepSetup, summary: dict) -> bool:
    """The survival criterion of the module docstring on a run's summary."""
    if summary["fell"]:
        return False
    return setup.phase == "standing" or summary["final_error_m"] < setup.final_error_limit_m


def push_timing(setup: PushSweepSetup, series: dict[str, np.ndarray]) -> PushTiming:
    """The push instant and direction from the unpushed run's series (module docstring);
    InvalidInputError if a walk has fewer than three single supports."""
    if setup.phase == "standing":
        return PushTiming(
            STANDING_PUSH_S, (0.0, 1.0) if setup.direction == "lateral" else (1.0, 0.0)
        )
    single = np.concatenate(([False], series["support"] == 1, [False]))
    edges = np.flatnonzero(np.diff(single.astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    if len(starts) < PUSHED_SINGLE_SUPPORT:
        raise InvalidInputError(f"the unpushed walk has {len(starts)} single supports, fewer "
                                f"than {PUSHED_SINGLE_SUPPORT}")  # fmt: skip
    first, last = starts[PUSHED_SINGLE_SUPPORT - 1], ends[PUSHED_SINGLE_SUPPORT - 1] - 1
    middle = (first + last) // 2
    start_s = round(float(series["t_s"][middle]), 3)  # a whole number of physics steps (1 ms)
    if setup.direction == "forward":
        return PushTiming(start_s, (1.0, 0.0))
    # the ZMP is on the support foot: the swing foot is on the CoM's side of it
    side = np.sign(series["com_xy_m"][middle, 1] - series["zmp_xy_m"][middle, 1])
    return PushTiming(start_s, (0.0, float(side) or 1.0))


@dataclass(frozen=True)
class SchemeSweep:
    scheme: str
    timing: PushTiming | None
    bisection: Bisection
    unpushed: dict  # the unpushed run's summary


def sweep_scheme(setup: PushSweepSetup, scheme: str, progress: bool = False) -> SchemeSweep:
    """The bisection for one scheme; the unpushed run is also the reference of the timing."""
    reference = run_simulation(setup.spec(scheme))
    if not survived(setup, reference.summary):
        if progress:
            print(f"  {scheme}: fails unpushed ({_outcome(reference.summary)})", file=sys.stderr)
        return SchemeSweep(scheme, None, Bisection(0.0, 0.0, ((0.0, False),)), reference.summary)
    timing = push_timing(setup, reference.series)

    def survives(impulse: float) -> bool:
        if impulse == 0.0:
            return True
        return survived(setup, run_simulation(setup.spec(scheme, (timing.push(impulse),))).summary)

    def report(impulse: float, ok: bool) -> None:
        if progress:
            print(f"  {scheme}: {impulse:6.2f} N s at t={timing.start_s:.2f} s: "
                  f"{'survived' if ok else 'failed'}", file=sys.stderr)  # fmt: skip

    bisection = bisect_impulse(survives, setup.max_impulse_ns, setup.iterations, report)
    return SchemeSweep(scheme, timing, bisection, reference.summary)


def _outcome(summary: dict) -> str:
    return (f"fell={summary['fell']}, final error {summary['final_error_m']:.2f} m, "
            f"{summary['steps_completed']} steps")  # fmt: skip


def sweep_details(results: list[SchemeSweep]) -> dict:
    """JSON-ready: per scheme the push, every trial and the unpushed run's outcome."""
    return {
        r.scheme: {
            "impulse_ns": r.bisection.survived_ns,
            "failed_ns": r.bisection.failed_ns,
            "push_start_s": None if r.timing is None else r.timing.start_s,
            "push_direction_xy": None if r.timing is None else list(r.timing.direction_xy),
            "trials": [{"impulse_ns": i, "survived": ok} for i, ok in r.bisection.trials],
            "unpushed": {
                key: r.unpushed[key]
                for key in ("fell", "final_error_m", "steps_completed", "max_base_tilt_deg")
            },
        }  # fmt: skip
        for r in results
    }
