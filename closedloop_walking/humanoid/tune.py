"""``tune-stabilizer``: gains of the baselines' DCM stabilizer (Sec. III-A, Fig. 3(a);
``stabilizer:`` of the robot YAML) searched on the humanoid in MuJoCo, so that the Sec. VI-B
comparison is made against tuned baselines.

Search: a coordinate search over the grid :data:`GAIN_GRID` (K_p, K_i, K_d; the integral's
leak is kept). From the YAML's gains, each pass takes the gains in turn and tries every grid
value of one while holding the others, nearest values first, and moves to the best; passes
repeat until one moves nothing, or the evaluation budget is spent. Why not a full grid:
every evaluation is two MuJoCo walks (~30-60 s here), so the 6 x 5 x 4 = 120-point grid
costs hours, while a pass costs at most 5 + 4 + 3 = 12 evaluations; the score is
discontinuous (a walk falls or not), which rules out gradient steps, and a coordinate
search needs nothing but comparisons. It finds a coordinate-wise optimum on the grid, not
necessarily the global one: the result says how many passes ran and whether the last
moved nothing.

Score (lower is better), from two walks of ``duration_s`` at ``vx_mps`` on flat ground:

- the nominal walk, unpushed: if it does not walk (falls, or ends farther than 0.5 m from
  where the command leads), 1000 + the time it lost [s], and the pushed walk is skipped;
- otherwise its tracking: the RMS over the run of the measured DCM's distance to the
  DCM of the CoM reference the whole-body controller tracks, c_r + ċ_r / ω (2) [m], plus
  the RMS of the measured ZMP's distance to the ZMP reference sent [m];
- plus the pushed walk: a ``push_impulse_ns`` push of 0.1 s towards ``push_direction`` at
  ``push_phase`` of the nominal walk's gait cycle (:mod:`closedloop_walking.push_phases`):
  100 + the time it lost if it does not walk, else its tracking as above.

So walking beats falling, surviving the push beats not, and tracking decides among those.
Measured on JVRC-1 (DCM stabilizer, 8 evaluations around the defaults): DCM 3-5 mm and ZMP
46-83 mm RMS (the ZMP reference of these schemes jumps between the soles in double support,
where the measured ZMP follows at λ), so the ZMP term decides among walks that survive; every
gain set that walked also survived 8 N s at phase 0, where the default gains' threshold is
13.75 N s. A ``push_impulse_ns`` near the baseline's threshold lets the push decide.
ċ_r is the central difference of the recorded CoM reference over ticks where its model runs
freely: the reference restarts at every MPC update (every Δt, the first tick of each), so the
difference is taken only on ticks whose neighbours belong to the same update.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.control_scheme import STABILIZED_SCHEMES
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.simulate import run_simulation
from closedloop_walking.humanoid.sweep import PushSweepSetup, push_instant_at, sim_push, survived
from closedloop_walking.parallel import run_tasks
from closedloop_walking.push_phases import check_direction, phase_time

GAIN_GRID: dict[str, tuple[float, ...]] = {
    "dcm_prop_gain": (1.5, 2.0, 3.0, 4.0, 6.0, 8.0),
    "dcm_integral_gain_per_s": (0.0, 2.5, 5.0, 10.0, 20.0),
    "dcm_deriv_gain_s": (0.0, 0.01, 0.02, 0.05),
}
"""K_p [-] (1 + k/ω, a DCM error decay rate k from 1.7 to 24 1/s on JVRC-1), K_i [1/s] and
K_d [s] of StabilizerConfig; roughly doubling steps around the defaults (3, 5, 0)."""
NOMINAL_FALL_SCORE = 1000.0
PUSHED_FALL_SCORE = 100.0

Gains = dict[str, float]


@dataclass(frozen=True)
class SearchResult:
    """The best gains and score, every evaluation in order (gains, score), the passes run
    and whether the last pass moved nothing (a coordinate-wise optimum on the grid)."""

    best: Gains
    score: float
    evaluations: tuple[tuple[Gains, float], ...]
    passes: int
    converged: bool


def _key(gains: Mapping[str, float]) -> tuple:
    return tuple(sorted(gains.items()))


def _nearest_first(values: tuple[float, ...], current: float) -> list[float]:
    """The grid values other than ``current``, nearest (in grid index) first."""
    here = min(range(len(values)), key=lambda i: abs(values[i] - current))
    others = [i for i in range(len(values)) if values[i] != current]
    return [values[i] for i in sorted(others, key=lambda i: (abs(i - here), i))]


def coordinate_search(
    score_many: Callable[[list[Gains]], list[float]],
    grid: Mapping[str, tuple[float, ...]],
    start: Mapping[str, float],
    budget: int,
    max_passes: int = 4,
    report: Callable[[Gains, float, int], None] | None = None,
) -> SearchResult:
    """The search of the module docstring on any score (lower is better): ``score_many``
    scores a list of gain sets (one axis's candidates at once, so that they can run in
    parallel); at most ``budget`` evaluations, the start included, none repeated."""
    if budget < 1 or max_passes < 1:
        raise InvalidInputError(f"search: budget and passes must be >= 1 ({budget}, {max_passes})")
    unknown = sorted(set(grid) - set(start))
    if unknown or any(not values for values in grid.values()):
        raise InvalidInputError(f"search: grid gains {unknown} have no start, or no values")
    scores: dict[tuple, float] = {}
    history: list[tuple[Gains, float]] = []

    def evaluate(candidates: list[Gains]) -> None:
        fresh = [c for c in candidates if _key(c) not in scores][: budget - len(history)]
        for gains, value in zip(fresh, score_many(fresh) if fresh else [], strict=True):
            scores[_key(gains)] = float(value)
            history.append((gains, float(value)))
            if report is not None:
                report(gains, float(value), len(history))

    best = dict(start)
    evaluate([best])
    passes, moved, complete = 0, True, True
    while moved and passes < max_passes and len(history) < budget:
        passes, moved = passes + 1, False
        for name, values in grid.items():
            candidates = [best | {name: v} for v in _nearest_first(values, best[name])]
            evaluate(candidates)
            tried = [c for c in candidates if _key(c) in scores]
            complete = len(tried) == len(candidates)
            challenger = min(tried, key=lambda g: scores[_key(g)], default=best)
            if scores[_key(challenger)] < scores[_key(best)]:
                best, moved = challenger, True
            if not complete:
                break
    converged = not moved and complete
    return SearchResult(best, scores[_key(best)], tuple(history), passes, converged)


@dataclass(frozen=True)
class TuneSetup:
    """What is held fixed while the gains vary (module docstring)."""

    robot: object  # RobotConfig
    scheme: str = "dcm-closed-loop-stabilizer"
    vx_mps: float = 0.15
    duration_s: float = 10.0
    push_impulse_ns: float = 8.0
    push_direction: str = "lateral-swing"
    push_phase: float = 0.0
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if self.scheme not in STABILIZED_SCHEMES:
            raise InvalidInputError(
                f"stabilizer tuning: scheme {self.scheme!r} has no stabilizer; expected one of "
                f"{STABILIZED_SCHEMES}"
            )
        check_direction(self.push_direction, walking=True)
        phase_time((0.0, 1.0), self.push_phase)
        if not (self.push_impulse_ns >= 0.0 and self.duration_s > 3.0):
            raise InvalidInputError("stabilizer tuning: the push impulse must be >= 0 and the "
                                    "walk longer than its 3 s stop")  # fmt: skip

    def walk(self, gains: Mapping[str, float]) -> PushSweepSetup:
        """The walks with ``gains`` in the robot's ``stabilizer`` section."""
        stabilizer = dataclasses.replace(self.robot.stabilizer, **gains)
        robot = dataclasses.replace(self.robot, stabilizer=stabilizer)
        return PushSweepSetup(robot, vx_mps=self.vx_mps, walking_duration_s=self.duration_s,
                              robot_file=self.robot_file)  # fmt: skip


def tracking_errors(series: dict[str, np.ndarray], robot) -> dict[str, float]:
    """RMS DCM and ZMP tracking errors [m] of a run (module docstring); rows without a
    measured ZMP (no sole loaded) or an estimate are left out."""
    ticks = round(robot.mpc.dt_s / robot.force_control.wbc_period_s)
    period_s, omega = robot.force_control.wbc_period_s, robot.omega_per_s
    com = series["com_reference_m"][:, :2]
    rows = np.arange(1, len(com) - 1)
    rows = rows[(rows % ticks != 0) & ((rows + 1) % ticks != 0)]  # same update on both sides
    velocity = (com[rows + 1] - com[rows - 1]) / (2.0 * period_s)
    dcm_error = series["dcm_xy_m"][rows] - (com[rows] + velocity / omega)
    zmp_error = series["zmp_xy_m"] - series["zmp_command_xy_m"]

    def rms(errors: np.ndarray) -> float:
        squares = np.sum(errors**2, axis=1)
        squares = squares[np.isfinite(squares)]
        return float(np.sqrt(np.mean(squares))) if squares.size else math.inf

    return {"dcm_rms_m": rms(dcm_error), "zmp_rms_m": rms(zmp_error)}


def run_record(walk: PushSweepSetup, result) -> dict:
    """What the score needs of one run: walked, when it ended [s], its tracking."""
    s = result.summary
    return {"walked": survived(walk, s), "fell": bool(s["fell"]),
            "duration_s": float(s["duration_s"]), "final_error_m": float(s["final_error_m"]),
            **tracking_errors(result.series, walk.robot)}  # fmt: skip


def evaluate(task: tuple[TuneSetup, Gains]) -> dict:
    """Both walks of one gain set and their score (a process pool's task)."""
    setup, gains = task
    walk = setup.walk(gains)
    nominal_result = run_simulation(walk.spec(setup.scheme))
    nominal = run_record(walk, nominal_result)
    record = {"gains": dict(gains), "nominal": nominal, "pushed": None}
    if not nominal["walked"]:
        return record | {"score": NOMINAL_FALL_SCORE + setup.duration_s - nominal["duration_s"]}
    instant = push_instant_at(nominal_result.series, setup.push_direction, setup.push_phase)
    pushed_result = run_simulation(
        walk.spec(setup.scheme, (sim_push(instant, setup.push_impulse_ns),))
    )
    pushed = run_record(walk, pushed_result) | {
        "push_start_s": instant.start_s,
        "push_direction_xy": list(instant.direction_xy),
    }
    score = nominal["dcm_rms_m"] + nominal["zmp_rms_m"]
    if pushed["walked"]:
        score += pushed["dcm_rms_m"] + pushed["zmp_rms_m"]
    else:
        score += PUSHED_FALL_SCORE + setup.duration_s - pushed["duration_s"]
    return record | {"pushed": pushed, "score": score}


def tune(
    setup: TuneSetup,
    budget: int = 20,
    grid: Mapping[str, tuple[float, ...]] = GAIN_GRID,
    jobs: int = 1,
    progress: bool = False,
) -> tuple[SearchResult, list[dict]]:
    """The search on the humanoid; returns it and every evaluation's record, in order."""
    start = {name: getattr(setup.robot.stabilizer, name) for name in grid}
    records: list[dict] = []

    def score_many(candidates: list[Gains]) -> list[float]:
        batch = run_tasks(evaluate, [(setup, g) for g in candidates], jobs)
        records.extend(batch)
        return [r["score"] for r in batch]

    def report(gains: Gains, score: float, done: int) -> None:
        if progress:
            print(f"  [{done}/{budget}] {describe(records[done - 1])}", file=sys.stderr,
                  flush=True)  # fmt: skip

    result = coordinate_search(score_many, grid, start, budget, report=report)
    return result, records


def describe(record: dict) -> str:
    """One line for an evaluation's record."""
    gains = ", ".join(f"{k}={v:g}" for k, v in record["gains"].items())

    def walk(run: dict | None) -> str:
        if run is None:
            return "-"
        if not run["walked"]:
            return f"did not walk (fell={run['fell']} at {run['duration_s']:.2f} s)"
        return f"DCM {1e3 * run['dcm_rms_m']:.1f} mm, ZMP {1e3 * run['zmp_rms_m']:.1f} mm RMS"

    return (f"{gains}: score {record['score']:.4f}; nominal {walk(record['nominal'])}; "
            f"pushed {walk(record['pushed'])}")  # fmt: skip


def grid_edges(gains: Mapping[str, float], grid: Mapping[str, tuple] = GAIN_GRID) -> list[str]:
    """The gains whose value is the lowest or the highest of their grid: an optimum there may
    lie beyond it (extend the grid)."""
    return [name for name, values in grid.items() if gains[name] in (min(values), max(values))]


def yaml_block(result: SearchResult, robot, provenance: Mapping[str, str]) -> str:
    """The ``stabilizer:`` section with the best gains (and the robot's other stabilizer
    keys), indented for a robot file's ``ros__parameters``, under a comment saying where it
    comes from (``provenance``: command, date, score, ...)."""
    values = dataclasses.asdict(robot.stabilizer) | result.best
    lines = [f"    # {key}: {text}" for key, text in provenance.items()]
    lines.append("    stabilizer:")
    lines += [f"      {key}: {float(value)!r}" for key, value in values.items()]
    return "\n".join(lines) + "\n"
