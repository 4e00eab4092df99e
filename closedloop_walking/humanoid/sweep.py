"""Push robustness of the humanoid in MuJoCo over the phases of its gait (Sec. VI-B): per
scheme and push direction, the largest survived push at each phase, its median and minimum.

A push of 0.1 s on the base body, by bisection on its impulse [N s] up to ``max_impulse_ns``
(:func:`~closedloop_walking.push_phases.bisect_impulse`), its bracket found from below in
steps of ``scan_step_ns`` (survival is not monotone in the impulse on the humanoid: the
result is the edge below the first failure):

- ``walking``: walking forward at ``vx_mps`` (0.15 m/s) for ``walking_duration_s`` (the
  command holds until 3 s before the end). The push starts at ``phases`` phases spread evenly
  over one gait cycle of the scheme's *own* unpushed walk (two steps, from the middle of its
  third single support; :mod:`closedloop_walking.push_phases`), so every scheme is pushed at
  the same phases of its gait. Directions ``lateral-swing`` (towards the swing foot's side),
  ``lateral-stance`` and ``forward``. Survived: did not fall and ends within
  ``final_error_limit_m`` (0.5 m) of where the velocity command leads;
- ``standing``: standing still for ``standing_duration_s`` (recovery steps allowed, Sec.
  IV-E), one push at 2 s (standing has no phase), ``forward``, ``backward``, ``left``,
  ``right``. Survived: did not fall (base above 60 % of its start height and tilted less
  than 30° throughout, so upright at the end).

The single supports of the unpushed walk are the ticks where the whole-body controller
holds one sole; its swing foot is the one on the CoM's side of the measured ZMP at the
single support's middle (the ZMP lies on the support sole, the CoM between the feet).

Each (scheme, direction, phase) bisection is an independent task; ``jobs`` > 1 runs them in
that many processes (:mod:`closedloop_walking.parallel`).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.walking_controller import ControllerOptions
from closedloop_walking.humanoid.simulate import SimPush, SimulationSpec, run_simulation
from closedloop_walking.parallel import run_tasks
from closedloop_walking.push_phases import (
    PUSH_DURATION_S,
    STANDING_DIRECTIONS,
    WALKING_DIRECTIONS,
    PhaseThreshold,
    PushInstant,
    SingleSupport,
    bisect_impulse,
    check_direction,
    gait_cycle,
    phase_fractions,
    phase_time,
    standing_direction_xy,
    swing_foot_at,
    threshold_table,
    walking_direction_xy,
)

STANDING_PUSH_S = 2.0
MODES = ("walking", "standing")
UNPUSHED_KEYS = ("fell", "duration_s", "final_error_m", "steps_completed", "max_base_tilt_deg")
"""The unpushed run's summary entries that ``sweep.json`` repeats per scheme."""


@dataclass(frozen=True)
class PushSweepSetup:
    """What is held fixed while the impulse varies."""

    robot: object  # RobotConfig
    mode: str = "walking"
    """``walking`` or ``standing`` (module docstring)."""
    phases: int = 8
    """Push phases over one gait cycle (walking; standing has one push instant)."""
    vx_mps: float = 0.15
    walking_duration_s: float = 10.0  # the command holds until 3 s before the end
    standing_duration_s: float = 6.0
    max_impulse_ns: float = 60.0
    iterations: int = 5
    scan_step_ns: float | None = 5.0
    """The bracket is found from below in steps of this [N s] (None: from [0, max]);
    :func:`~closedloop_walking.push_phases.bisect_impulse`."""
    final_error_limit_m: float = 0.5
    adapt: bool = True
    """Step position and timing adaptation (Sec. IV), as the controller's default; the
    pendulum sweep's default is without (compare both with the same setting)."""
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InvalidInputError(f"push sweep mode must be one of {MODES}, got {self.mode!r}")
        if not (self.max_impulse_ns > 0.0 and self.iterations >= 0):
            raise InvalidInputError("push sweep: max_impulse_ns must be > 0 and iterations >= 0")
        phase_fractions(self.phases)  # InvalidInputError unless an integer >= 1

    @property
    def walking(self) -> bool:
        return self.mode == "walking"

    @property
    def directions(self) -> tuple[str, ...]:
        """Every push direction of the mode (module docstring)."""
        return WALKING_DIRECTIONS if self.walking else STANDING_DIRECTIONS

    def spec(self, scheme: str, pushes: tuple[SimPush, ...] = ()) -> SimulationSpec:
        return SimulationSpec(
            robot=self.robot, scheme=scheme, vx_mps=self.vx_mps if self.walking else 0.0,
            duration_s=self.walking_duration_s if self.walking else self.standing_duration_s,
            pushes=pushes, options=ControllerOptions(adapt=self.adapt), robot_file=self.robot_file,
        )  # fmt: skip


def sim_push(instant: PushInstant, impulse_ns: float) -> SimPush:
    """The simulator's push of ``impulse_ns`` [N s] at ``instant``, on the base body."""
    return SimPush(instant.start_s, (*instant.force_xy_n(impulse_ns), 0.0), PUSH_DURATION_S)


def survived(setup: PushSweepSetup, summary: dict) -> bool:
    """The survival criterion of the module docstring on a run's summary."""
    if summary["fell"]:
        return False
    return not setup.walking or summary["final_error_m"] < setup.final_error_limit_m


def single_supports(series: dict[str, np.ndarray]) -> list[SingleSupport]:
    """The single supports of a run's series (``t_s``, ``support``, ``com_xy_m``,
    ``zmp_xy_m``) and their swing feet (module docstring)."""
    single = np.concatenate(([False], series["support"] == 1, [False]))
    edges = np.flatnonzero(np.diff(single.astype(np.int8)))
    t = series["t_s"]
    supports = []
    for first, end in zip(edges[::2], edges[1::2], strict=True):
        middle = (first + end - 1) // 2
        side = series["com_xy_m"][middle, 1] - series["zmp_xy_m"][middle, 1]
        swing = Foot.RIGHT if side < 0.0 else Foot.LEFT
        end_s = t[end] if end < len(t) else t[-1]  # the first tick after it
        supports.append(SingleSupport(float(t[first]), float(end_s), swing))
    return supports


def push_instants(
    setup: PushSweepSetup, series: dict[str, np.ndarray], direction: str
) -> list[PushInstant]:
    """The push instants and directions of ``direction`` from the unpushed run's series:
    one per phase walking, one at STANDING_PUSH_S standing. InvalidInputError for a walk
    with fewer single supports than its gait cycle needs, or an unknown direction."""
    if not setup.walking:
        return [PushInstant(None, STANDING_PUSH_S, standing_direction_xy(direction))]
    return [push_instant_at(series, direction, p) for p in phase_fractions(setup.phases)]


def push_instant_at(series: dict[str, np.ndarray], direction: str, phase: float) -> PushInstant:
    """The walking push of ``direction`` at ``phase`` of the gait cycle of a run's series
    (module docstring); InvalidInputError as :func:`push_instants`."""
    check_direction(direction, walking=True)
    supports = single_supports(series)
    start = phase_time(gait_cycle(supports), phase)
    swing = swing_foot_at(supports, start)
    return PushInstant(phase, start, walking_direction_xy(direction, swing))


def bisect_phase(task: tuple[PushSweepSetup, str, str, PushInstant, bool]) -> PhaseThreshold:
    """The bisection of one push instant (a process pool's task: module level, picklable)."""
    setup, scheme, direction, instant, progress = task

    def survives(impulse: float) -> bool:
        if impulse == 0.0:
            return True  # the unpushed reference run survived
        pushes = (sim_push(instant, impulse),)
        return survived(setup, run_simulation(setup.spec(scheme, pushes)).summary)

    def report(impulse: float, ok: bool) -> None:
        if progress and impulse > 0.0:
            print(f"    {scheme} {direction} {instant.label}: {impulse:6.2f} N s "
                  f"{'survived' if ok else 'failed'}", file=sys.stderr, flush=True)  # fmt: skip

    bisection = bisect_impulse(
        survives, setup.max_impulse_ns, setup.iterations, report, setup.scan_step_ns
    )
    return PhaseThreshold(instant, bisection)


def reference_run(task: tuple[PushSweepSetup, str]) -> tuple[dict, dict | None]:
    """The unpushed run of a scheme: its summary and, if it survived, its series (the
    instants' reference); a process pool's task."""
    setup, scheme = task
    result = run_simulation(setup.spec(scheme))
    return result.summary, result.series if survived(setup, result.summary) else None


def sweep(
    setup: PushSweepSetup,
    schemes: tuple[str, ...],
    directions: tuple[str, ...] | None = None,
    jobs: int = 1,
    progress: bool = False,
) -> dict:
    """JSON-ready ``{direction: {scheme: {"median_Ns", "min_Ns", "per_phase", "unpushed",
    "cycle_s"}}}`` (``threshold_table``; ``cycle_s``: the gait cycle pushed [s], None
    standing): first every scheme's unpushed run, then every (scheme, direction, phase)
    bisection, in ``jobs`` processes. A scheme that fails unpushed has no phase and
    thresholds 0."""
    directions = setup.directions if directions is None else directions
    for direction in directions:
        check_direction(direction, setup.walking)
    references = run_tasks(reference_run, [(setup, s) for s in schemes], jobs)
    tasks, extra = [], {}
    for scheme, (summary, series) in zip(schemes, references, strict=True):
        _say(progress, f"  {scheme} unpushed: {_outcome(summary)}")
        cycle = None if series is None or not setup.walking else gait_cycle(single_supports(series))
        extra[scheme] = {"unpushed": {key: summary[key] for key in UNPUSHED_KEYS},
                         "cycle_s": None if cycle is None else list(cycle)}  # fmt: skip
        for direction in directions if series is not None else ():
            tasks += [(setup, scheme, direction, instant, progress)
                      for instant in push_instants(setup, series, direction)]  # fmt: skip

    def report(index: int, threshold: PhaseThreshold, done: int) -> None:
        _, scheme, direction, _, _ = tasks[index]
        _say(progress, f"  [{done}/{len(tasks)}] {scheme} {direction} {threshold.line()}")

    thresholds = run_tasks(bisect_phase, tasks, jobs, report)
    entries = [(task[1], task[2], t) for task, t in zip(tasks, thresholds, strict=True)]
    table = threshold_table(entries, schemes, directions)
    return {d: {s: row | extra[s] for s, row in rows.items()} for d, rows in table.items()}


def _say(progress: bool, line: str) -> None:
    if progress:
        print(line, file=sys.stderr, flush=True)


def _outcome(summary: dict) -> str:
    return (f"fell={summary['fell']} at {summary['duration_s']:.2f} s, final error "
            f"{summary['final_error_m']:.2f} m, {summary['steps_completed']} steps")  # fmt: skip
