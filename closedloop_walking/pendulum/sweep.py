"""Push-robustness sweep of the pendulum: for each scheme, the largest push impulse it
survives at a phase of its gait (Sec. VI-B).

The pendulum walks forward at ``vx_mps`` along its fixed plan (``n_steps`` steps, then a
stop, no re-planning); a push of 0.1 s starts at ``phase`` of the gait cycle of that plan,
defined as for the humanoid (:mod:`closedloop_walking.push_phases`: two steps from the middle
of the third single support), towards ``direction`` (``lateral-swing``, ``lateral-stance``
or ``forward``). The default phase 0.5 is the middle of step 3's single support (the plan's
fourth). The largest survived impulse [N s] is found by bisection up to ``max_impulse_ns``
(its bracket from below in steps of ``scan_step_ns`` if set, as on the humanoid);
survived: the pendulum did not fall and ends within 0.3 m of its commanded final position.
:func:`sweep` bisects every phase of ``phases`` and direction.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.footsteps import FootstepPlan
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.parallel import run_tasks
from closedloop_walking.pendulum.episode import EpisodeSpec, run_episode
from closedloop_walking.pendulum.plant import Push
from closedloop_walking.push_phases import (
    PUSH_DURATION_S,
    WALKING_DIRECTIONS,
    PhaseThreshold,
    PushInstant,
    SingleSupport,
    bisect_impulse,
    check_direction,
    check_phase,
    gait_cycle,
    phase_fractions,
    phase_time,
    swing_foot_at,
    threshold_table,
    walking_direction_xy,
)

FINAL_ERROR_LIMIT_M = 0.3


@dataclass(frozen=True)
class SweepSetup:
    """What is held fixed while the impulse varies."""

    robot: object  # RobotConfig
    direction: str = "lateral-swing"
    vx_mps: float = 0.15
    n_steps: int = 8
    plant_lambda_per_s: float | None = None
    plant_delay_s: float | None = None
    max_impulse_ns: float = 60.0
    iterations: int = 10
    adapt: bool = False  # step position and timing adaptation (Sec. IV)
    scan_step_ns: float | None = None
    """Find the bracket from below in steps of this [N s] (None: [0, max]; bisect_impulse)."""
    phase: float = 0.5
    """φ in [0, 1) of the gait cycle (module docstring)."""

    def __post_init__(self) -> None:
        check_direction(self.direction, walking=True)
        check_phase(self.phase)

    def base(self, scheme: str) -> EpisodeSpec:
        """The unpushed episode."""
        return EpisodeSpec(
            robot=self.robot, scheme=scheme, vx_mps=self.vx_mps, n_steps=self.n_steps,
            plant_lambda_per_s=self.plant_lambda_per_s, plant_delay_s=self.plant_delay_s,
            adapt=self.adapt,
        )  # fmt: skip

    def instant(self, plan: FootstepPlan) -> PushInstant:
        """The push instant at the setup's phase and direction of ``plan``."""
        supports = single_supports(plan)
        start = phase_time(gait_cycle(supports), self.phase)
        direction = walking_direction_xy(self.direction, swing_foot_at(supports, start))
        return PushInstant(self.phase, start, direction)

    def push(self, plan: FootstepPlan, impulse_ns: float) -> Push:
        """The push of ``impulse_ns`` [N s] at the setup's phase and direction of ``plan``."""
        instant = self.instant(plan)
        return Push(instant.start_s, PUSH_DURATION_S, *instant.force_xy_n(impulse_ns))

    def spec(self, scheme: str, impulse_ns: float) -> EpisodeSpec:
        base = self.base(scheme)
        plan = base.plan()
        pushes = (self.push(plan, impulse_ns),)
        return dataclasses.replace(base, duration_s=plan.end_s + 2.0, pushes=pushes)


def single_supports(plan: FootstepPlan) -> list[SingleSupport]:
    """The plan's single supports: on contact i over [t_ds^i, t_s^i], while the other foot
    swings (Fig. 5)."""
    return [SingleSupport(s.t_ds_s, s.t_s_s, s.foot.other) for s in plan.steps]


def survives(setup: SweepSetup, scheme: str, impulse_ns: float) -> bool:
    """The pendulum does not fall and ends standing near its commanded final position."""
    episode = run_episode(setup.spec(scheme, impulse_ns))
    s = episode.summary
    final_error = np.linalg.norm(np.subtract(s["final_dcm_xy_m"], s["commanded_final_xy_m"]))
    return not s["fell"] and final_error < FINAL_ERROR_LIMIT_M


def phase_threshold(setup: SweepSetup, scheme: str, progress: bool = False) -> PhaseThreshold:
    """The bisection of the setup's phase and direction (module docstring)."""
    instant = setup.instant(setup.base(scheme).plan())

    def report(impulse: float, ok: bool) -> None:
        if progress:
            print(f"    {scheme} {setup.direction} {instant.label}: {impulse:6.2f} N s "
                  f"{'survived' if ok else 'failed'}", file=sys.stderr, flush=True)  # fmt: skip

    bisection = bisect_impulse(
        lambda j: survives(setup, scheme, j), setup.max_impulse_ns, setup.iterations, report,
        setup.scan_step_ns,
    )  # fmt: skip
    return PhaseThreshold(instant, bisection)


def largest_survived_impulse(setup: SweepSetup, scheme: str, progress: bool = False) -> float:
    """The largest survived impulse [N s] at the setup's phase; 0 if even an unpushed walk
    fails."""
    return phase_threshold(setup, scheme, progress).bisection.survived_ns


def _phase_task(task: tuple[SweepSetup, str, bool]) -> PhaseThreshold:
    return phase_threshold(*task)


def sweep(
    setup: SweepSetup,
    schemes: tuple[str, ...] = SCHEMES,
    directions: tuple[str, ...] = WALKING_DIRECTIONS,
    phases: int = 8,
    jobs: int = 1,
    progress: bool = False,
) -> dict:
    """JSON-ready ``{direction: {scheme: {"median_Ns", "min_Ns", "per_phase"}}}`` over
    ``phases`` phases (``threshold_table``), each (scheme, direction, phase) an independent
    bisection, in ``jobs`` processes; ``setup.direction`` and ``setup.phase`` are replaced."""
    tasks = [
        (dataclasses.replace(setup, direction=d, phase=p), s, progress)
        for s in schemes
        for d in directions
        for p in phase_fractions(phases)
    ]

    def report(index: int, threshold: PhaseThreshold, done: int) -> None:
        if progress:
            task_setup, scheme, _ = tasks[index]
            print(f"  [{done}/{len(tasks)}] {scheme} {task_setup.direction} {threshold.line()}",
                  file=sys.stderr, flush=True)  # fmt: skip

    thresholds = run_tasks(_phase_task, tasks, jobs, report)
    entries = [(s, t.direction, th) for (t, s, _), th in zip(tasks, thresholds, strict=True)]
    return threshold_table(entries, schemes, directions)
