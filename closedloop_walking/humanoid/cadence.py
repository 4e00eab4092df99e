"""The cadence experiment of Sec. VI-B on the humanoid in MuJoCo: steps shortened rung by rung
until each scheme falls.

Sec. VI-B: "under ideal conditions (no noise, flat terrain) ... initiate walking with
high-frequency steps without any adaptation of the footsteps", to expose the short double
support, which forces the ZMP under the support foot quickly. Here: flat ground, no sensor
noise (the simulator has none), footstep adaptation (Sec. IV) and standing recovery (Sec.
IV-E) off, forward walking at ``vx_mps`` from standing for ``duration_s`` (the command holds
throughout: every second is stepping at the rung's cadence).

Ladder. Rung k scales the robot's nominal double *and* single support (``steps:`` of its
YAML) by the factor r^k (``ratio`` r = 0.9): the double support's share of a step stays the
robot's own, so the cadence is the only thing that changes, and each rung shortens the step
by the same 10 % of its length (the shortest step is known to ±5 % at any cadence). The
bounds of (48) are lowered to the scaled durations where these fall below them (no
adaptation: the bounds only have to admit the nominal plan). The ladder ends at the rung
before the double support would be shorter than the IS-MPC's Δt (``mpc.dt_s``, 0.05 s: its
ZMP reference is piecewise constant over Δt, (22)), or at ``min_factor``.

Each scheme climbs the ladder from the nominal steps (or ``start_factor`` of them, to
refine near an edge) until its first failed rung: a run
*walks* when it did not fall and ends within ``final_error_limit_m`` (0.5 m) of where the
velocity command leads. ``shortest_step_s`` is the step duration (double plus single
support) of the last rung walked before that (None: it failed the nominal steps).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.core.walking_controller import ControllerOptions
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.parallel import run_tasks

DEFAULT_RATIO = 0.9


def scaled_steps(steps, factor: float):
    """``steps`` (a StepConfig) with its nominal double and single support scaled by
    ``factor``, and the minima of (48) lowered to them where they would exclude them."""
    ds = factor * steps.nominal_double_support_s
    ss = factor * steps.nominal_single_support_s
    return dataclasses.replace(
        steps, nominal_double_support_s=ds, nominal_single_support_s=ss,
        double_support_min_s=min(steps.double_support_min_s, ds),
        single_support_min_s=min(steps.single_support_min_s, ss),
        step_min_s=min(steps.step_min_s, ds + ss),
    )  # fmt: skip


@dataclass(frozen=True)
class CadenceSetup:
    """What is held fixed while the steps shorten (module docstring)."""

    robot: object  # RobotConfig
    vx_mps: float = 0.15
    duration_s: float = 10.0
    ratio: float = DEFAULT_RATIO
    min_factor: float | None = None
    """The ladder's last factor at most this low; None: until the double support < Δt."""
    start_factor: float = 1.0
    """The first rung (1: the nominal steps; lower, to refine near an edge found before with
    a finer ``ratio`` and fewer rungs)."""
    final_error_limit_m: float = 0.5
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.ratio < 1.0:
            raise InvalidInputError(f"cadence ladder ratio must lie in (0, 1), got {self.ratio}")
        if self.min_factor is not None and not 0.0 < self.min_factor <= 1.0:
            raise InvalidInputError(f"cadence min_factor must lie in (0, 1], got {self.min_factor}")
        if not 0.0 < self.start_factor <= 1.0:
            raise InvalidInputError(
                f"cadence start_factor must lie in (0, 1], got {self.start_factor}"
            )
        if not self.duration_s > 0.0:
            raise InvalidInputError(f"cadence duration must be > 0, got {self.duration_s}")

    def factors(self) -> tuple[float, ...]:
        """s, s r, s r², … (s = ``start_factor``, 1: the nominal steps first) down to the
        floor of the module docstring."""
        steps, dt_s = self.robot.steps, self.robot.mpc.dt_s
        floor = dt_s / steps.nominal_double_support_s
        if self.min_factor is not None:
            floor = max(floor, self.min_factor)
        count = math.floor(math.log(floor / self.start_factor) / math.log(self.ratio) + 1e-9) + 1
        return tuple(self.start_factor * self.ratio**k for k in range(max(count, 1)))

    def spec(self, scheme: str, factor: float) -> SimulationSpec:
        robot = dataclasses.replace(self.robot, steps=scaled_steps(self.robot.steps, factor))
        return SimulationSpec(
            robot=robot, scheme=scheme, vx_mps=self.vx_mps, duration_s=self.duration_s,
            stop_s=self.duration_s, options=ControllerOptions(adapt=False, recovery=False),
            robot_file=self.robot_file,
        )  # fmt: skip

    def walked(self, summary: dict) -> bool:
        """The criterion of the module docstring on a run's summary."""
        return not summary["fell"] and summary["final_error_m"] < self.final_error_limit_m


@dataclass(frozen=True)
class Rung:
    """One run of the ladder: its factor, phase durations [s] and outcome; ``series`` is the
    run's (kept for the plots of walked rungs only)."""

    factor: float
    double_support_s: float
    single_support_s: float
    walked: bool
    fell: bool
    duration_s: float
    final_error_m: float
    max_base_tilt_deg: float
    steps_completed: int
    series: dict | None = None

    @property
    def step_s(self) -> float:
        return self.double_support_s + self.single_support_s

    def as_dict(self) -> dict:
        row = {k: v for k, v in dataclasses.asdict(self).items() if k != "series"}
        return row | {"step_s": self.step_s}

    def line(self) -> str:
        outcome = (
            "walked"
            if self.walked
            else (f"fell at {self.duration_s:.2f} s" if self.fell else "missed the final position")
        )
        return (f"step {self.step_s:.3f} s (x{self.factor:.3f}: double {self.double_support_s:.3f}"
                f" + single {self.single_support_s:.3f} s): {outcome}, {self.steps_completed} "
                f"steps, final error {self.final_error_m:.2f} m")  # fmt: skip


def run_rung(setup: CadenceSetup, scheme: str, factor: float) -> Rung:
    """One walk at ``factor`` of the nominal steps."""
    spec = setup.spec(scheme, factor)
    result = run_simulation(spec)
    s, steps = result.summary, spec.robot.steps
    walked = setup.walked(s)
    return Rung(
        factor, steps.nominal_double_support_s, steps.nominal_single_support_s, walked,
        bool(s["fell"]), float(s["duration_s"]), float(s["final_error_m"]),
        float(s["max_base_tilt_deg"]), int(s["steps_completed"]),
        result.series if walked else None,
    )  # fmt: skip


def climb(task: tuple[CadenceSetup, str, bool]) -> list[Rung]:
    """A scheme's ladder, rung by rung until the first that does not walk (a process pool's
    task: module level, picklable)."""
    setup, scheme, progress = task
    rungs: list[Rung] = []
    for factor in setup.factors():
        rungs.append(run_rung(setup, scheme, factor))
        if progress:
            print(f"  {scheme}: {rungs[-1].line()}", file=sys.stderr, flush=True)
        if not rungs[-1].walked:
            break
    return rungs


def sweep_cadence(
    setup: CadenceSetup, schemes: tuple[str, ...] = SCHEMES, jobs: int = 1, progress: bool = False
) -> dict[str, list[Rung]]:
    """Every scheme's ladder (``jobs`` processes, one scheme each)."""
    for scheme in schemes:
        if scheme not in SCHEMES:
            raise InvalidInputError(f"scheme {scheme!r}: expected one of {SCHEMES}")
    ladders = run_tasks(climb, [(setup, s, progress) for s in schemes], jobs)
    return dict(zip(schemes, ladders, strict=True))


def cadence_table(ladders: dict[str, list[Rung]]) -> dict:
    """JSON-ready ``{scheme: {"shortest_step_s", "failed_step_s", "ladder": [...]}}``:
    the shortest step walked before the first failure (None: failed at once) and the step
    of that failure (None: walked to the ladder's end)."""
    table = {}
    for scheme, rungs in ladders.items():
        failed = next((r for r in rungs if not r.walked), None)
        walked = [r for r in rungs if r.walked]
        table[scheme] = {
            "shortest_step_s": walked[-1].step_s if walked else None,
            "failed_step_s": None if failed is None else failed.step_s,
            "ladder": [r.as_dict() for r in rungs],
        }
    return table


def last_common_rung(ladders: dict[str, list[Rung]]) -> dict[str, Rung] | None:
    """Per scheme its run at the shortest steps every scheme walked (None: some scheme
    walked none)."""
    walked = [sum(r.walked for r in rungs) for rungs in ladders.values()]
    if not walked or min(walked) == 0:
        return None
    index = min(walked) - 1
    return {scheme: rungs[index] for scheme, rungs in ladders.items()}
