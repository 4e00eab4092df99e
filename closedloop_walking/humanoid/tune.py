"""``tune-stabilizer``: gains of the baselines' DCM stabilizer (Sec. III-A, Fig. 3(a);
``stabilizer:`` of the robot YAML) searched on the humanoid in MuJoCo, so that the Sec. VI-B
comparison is made against tuned baselines.

Search: a coordinate search over the grid :data:`GAIN_GRID` (K_p, K_i, K_d; the integral's
leak is kept). From the YAML's gains, each pass takes the gains in turn and tries every grid
value of one while holding the others, nearest values first, and moves to the best; passes
repeat until one moves nothing, or the evaluation budget is spent. Why not a full grid:
every evaluation is 1 + (pushes x phases) MuJoCo walks (20-60 s each here), so the
6 x 5 x 4 = 120-point grid costs days, while a pass costs at most 5 + 4 + 3 = 12
evaluations; the score is discontinuous (a walk falls or not), which rules out gradient
steps, and a coordinate search needs nothing but comparisons. It finds a coordinate-wise
optimum on the grid, not necessarily the global one: the result says how many passes ran
and whether the last moved nothing. :func:`grid_with` replaces a gain's grid values (one
value holds it: e.g. an axis an earlier run searched, so that a small budget goes to the
others).

Score (lower is better): how robust the baseline is, tracking deciding only among equally
robust gains. From walks of ``duration_s`` at ``vx_mps`` on flat ground, step adaptation on
(the controller's default, as in ``push-sweep``):

- the nominal walk, unpushed: if it does not walk (falls, or ends farther than 0.5 m from
  where the command leads), :data:`NOMINAL_FALL_SCORE` + the time it lost [s]; if it walks
  with a measured DCM farther than ``max_dcm_rms_m`` (RMS) from the DCM of the CoM
  reference the whole-body controller tracks, c_r + ċ_r / ω (2), :data:`TRACKING_SCORE` +
  that RMS / ``max_dcm_rms_m``: such gains walk by luck, not by tracking. Either way the
  pushes are skipped;
- otherwise the pushes: each (direction, impulse) of ``pushes`` at each of ``phases`` of
  the nominal walk's gait cycle (:mod:`closedloop_walking.push_phases`), a 0.1 s push on
  the base, one walk each; the score is the number of those walks that do not walk, plus
  the nominal DCM RMS / ``max_dcm_rms_m`` (< 1: it orders gains that survive the same
  number of pushes, never outweighs one).

Why this score. Tracking alone does not measure robustness: summed DCM and ZMP tracking RMS
(of a nominal and an 8 N s pushed walk, measured on JVRC-1 with the DCM stabilizer, 8
evaluations around the defaults) are decided by the ZMP term, 46-83 mm against 3-5 mm for
the DCM (the baselines' ZMP reference jumps between the soles in double support, where the
measured ZMP follows at λ), so they pick the softest K_p, whose reference is easiest to
track; and every gain set survived that push (the default gains' threshold there is 13.75
N s). The comparison these gains serve is one of push thresholds over the gait phases and
of the shortest step; the score is therefore a small phase push sweep: pushes near the
baseline's threshold, at a single-support and a double-support phase (0 and 0.25 by
default: on JVRC-1 the DCM stabilizer's weakest phases are its double supports, the closed
loop's its single supports). Choose ``pushes`` from a ``push-sweep`` of the start gains,
just *above* their thresholds at those phases, so that the start gains fail some: on JVRC-1
the DCM stabilizer's default gains survived all four pushes at its median thresholds
(lateral-swing 11, forward 21 N s), a count that cannot rank more robust gains, and one of
four at 14 and 25 N s (the defaults of :data:`DEFAULT_PUSHES`), where K_i 20 survived three.
The tracking gate must admit the start gains, or tracking alone ranks them: the open-loop
stabilizer tracks its reference to 18-34 mm RMS at every K_p of the grid on JVRC-1 (raise
``max_dcm_rms_m`` for it). A count of pushes survived rather than a bisected threshold
per phase: 1 + 4 walks an evaluation instead of about 6 per phase, and survival is not
monotone in the impulse on the humanoid, so a short bisection's threshold is itself
ragged; a count at a fixed impulse near the median threshold estimates the share of the
cycle in which the baseline survives that push.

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

from closedloop_walking.core.config import StabilizerConfig
from closedloop_walking.core.control_scheme import STABILIZED_SCHEMES
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.humanoid.simulate import run_simulation
from closedloop_walking.humanoid.sweep import PushSweepSetup, push_instant_at, sim_push, survived
from closedloop_walking.parallel import run_tasks
from closedloop_walking.push_phases import check_direction, check_phase

GAIN_GRID: dict[str, tuple[float, ...]] = {
    "dcm_prop_gain": (1.5, 2.0, 3.0, 4.0, 6.0, 8.0),
    "dcm_integral_gain_per_s": (0.0, 2.5, 5.0, 10.0, 20.0),
    "dcm_deriv_gain_s": (0.0, 0.01, 0.02, 0.05),
}
"""K_p [-] (1 + k/ω, a DCM error decay rate k from 1.7 to 24 1/s on JVRC-1), K_i [1/s] and
K_d [s] of StabilizerConfig; roughly doubling steps around the defaults (3, 5, 0)."""
NOMINAL_FALL_SCORE = 1000.0
TRACKING_SCORE = 500.0
DEFAULT_PUSHES: tuple[tuple[str, float], ...] = (("lateral-swing", 14.0), ("forward", 25.0))
"""(direction, impulse [N s]): just above the thresholds of JVRC-1's DCM stabilizer with the
default gains at phases 0 and 0.25 (docs/sec-vi-b-sweeps.md: lateral-swing 13.75 and 8.75,
forward 21.25 and 21.25), so that those gains fail some (module docstring)."""
DEFAULT_PHASES = (0.0, 0.25)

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
    pushes: tuple[tuple[str, float], ...] = DEFAULT_PUSHES
    """(walking push direction, impulse [N s]) pairs."""
    phases: tuple[float, ...] = DEFAULT_PHASES
    """Gait-cycle phases in [0, 1) at which each of ``pushes`` is applied."""
    max_dcm_rms_m: float = 0.01
    """Bound on the nominal walk's DCM tracking RMS [m] (module docstring)."""
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if self.scheme not in STABILIZED_SCHEMES:
            raise InvalidInputError(
                f"stabilizer tuning: scheme {self.scheme!r} has no stabilizer; expected one of "
                f"{STABILIZED_SCHEMES}"
            )
        for direction, impulse in self.pushes:
            check_direction(direction, walking=True)
            if not impulse > 0.0:
                raise InvalidInputError(f"stabilizer tuning: push {direction} impulse must be "
                                        f"> 0 N s, got {impulse}")  # fmt: skip
        for phase in self.phases:
            check_phase(phase)
        if not (self.max_dcm_rms_m > 0.0 and self.duration_s > 3.0):
            raise InvalidInputError("stabilizer tuning: the DCM bound must be > 0 and the "
                                    "walk longer than its 3 s stop")  # fmt: skip

    def start(self, grid: Mapping[str, tuple[float, ...]] = GAIN_GRID) -> Gains:
        """The scheme's gains in the robot file (its own, or the shared ones)."""
        gains = self.robot.stabilizer.for_scheme(self.scheme)
        return {name: getattr(gains, name) for name in grid}

    def walk(self, gains: Mapping[str, float]) -> PushSweepSetup:
        """The walks with ``gains`` as the scheme's own stabilizer gains."""
        stabilizer = self.robot.stabilizer.with_scheme_gains(self.scheme, **gains)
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


def score(setup: TuneSetup, nominal: dict, pushed: list[dict] | None) -> float:
    """The score of the module docstring from the run records (:func:`run_record`) of the
    nominal walk and of the pushed ones (None: not run)."""
    if not nominal["walked"]:
        return NOMINAL_FALL_SCORE + setup.duration_s - nominal["duration_s"]
    tracking = nominal["dcm_rms_m"] / setup.max_dcm_rms_m
    if not tracking < 1.0:
        return TRACKING_SCORE + tracking
    if pushed is None:
        raise InvalidInputError("stabilizer tuning: a nominal walk that tracks needs its pushes")
    return sum(not run["walked"] for run in pushed) + tracking


def evaluate(task: tuple[TuneSetup, Gains]) -> dict:
    """The walks of one gain set and their score (module docstring; a process pool's
    task): the pushes run only if the nominal walk walks and tracks."""
    setup, gains = task
    walk = setup.walk(gains)
    nominal_result = run_simulation(walk.spec(setup.scheme))
    nominal = run_record(walk, nominal_result)
    record = {"gains": dict(gains), "nominal": nominal, "pushed": None}
    if score(setup, nominal, []) >= TRACKING_SCORE:
        return record | {"score": score(setup, nominal, None)}
    pushed = []
    for direction, impulse in setup.pushes:
        for phase in setup.phases:
            instant = push_instant_at(nominal_result.series, direction, phase)
            result = run_simulation(walk.spec(setup.scheme, (sim_push(instant, impulse),)))
            pushed.append(run_record(walk, result) | {
                "direction": direction, "phase": phase, "impulse_Ns": impulse,
                "push_start_s": instant.start_s, "push_direction_xy": list(instant.direction_xy),
            })  # fmt: skip
    return record | {"pushed": pushed, "score": score(setup, nominal, pushed)}


def tune(
    setup: TuneSetup,
    budget: int = 20,
    grid: Mapping[str, tuple[float, ...]] = GAIN_GRID,
    jobs: int = 1,
    progress: bool = False,
) -> tuple[SearchResult, list[dict]]:
    """The search on the humanoid; returns it and every evaluation's record, in order."""
    start = setup.start(grid)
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
    nominal = record["nominal"]
    if not nominal["walked"]:
        walk = f"did not walk (fell={nominal['fell']} at {nominal['duration_s']:.2f} s)"
    else:
        walk = (f"DCM {1e3 * nominal['dcm_rms_m']:.1f} mm, ZMP {1e3 * nominal['zmp_rms_m']:.1f}"
                " mm RMS")  # fmt: skip
    pushed = record["pushed"]
    if pushed is None:
        pushes = "pushes skipped"
    else:
        failed = [f"{r['direction']} {r['impulse_Ns']:g} N s at {r['phase']:g}"
                  for r in pushed if not r["walked"]]  # fmt: skip
        pushes = f"survived {len(pushed) - len(failed)}/{len(pushed)} pushes"
        pushes += f" (failed: {', '.join(failed)})" if failed else ""
    return f"{gains}: score {record['score']:.4f}; nominal {walk}; {pushes}"


def grid_edges(gains: Mapping[str, float], grid: Mapping[str, tuple] = GAIN_GRID) -> list[str]:
    """The searched gains (more than one grid value) whose value is the lowest or the highest
    of their grid: an optimum there may lie beyond it (extend the grid)."""
    return [name for name, values in grid.items()
            if len(values) > 1 and gains[name] in (min(values), max(values))]  # fmt: skip


def grid_with(overrides: Mapping[str, tuple[float, ...]], grid=GAIN_GRID) -> dict:
    """``grid`` with the values of some gains replaced (one value: that gain is held there,
    e.g. an axis already searched); InvalidInputError naming an unknown gain or a bad value."""
    result = dict(grid)
    for name, values in overrides.items():
        if name not in grid:
            raise InvalidInputError(f"stabilizer tuning grid: unknown gain {name!r}; expected "
                                    f"one of {sorted(grid)}")  # fmt: skip
        if not values or not all(math.isfinite(v) and v >= 0.0 for v in values):
            raise InvalidInputError(f"stabilizer tuning grid: {name} needs finite values >= 0, "
                                    f"got {values}")  # fmt: skip
        result[name] = tuple(sorted(set(float(v) for v in values)))
    return result


def yaml_block(scheme: str, gains: Mapping[str, float], provenance: Mapping[str, str]) -> str:
    """The scheme's own subsection of ``stabilizer:`` (StabilizerConfig) with ``gains``,
    indented to paste under a robot file's ``stabilizer:`` key, under comments saying where
    it comes from (``provenance``: command, date, score, ...)."""
    key = StabilizerConfig.scheme_key(scheme)
    lines = [f"      # {name}: {text}" for name, text in provenance.items()]
    lines.append(f"      {key}:")
    lines += [f"        {name}: {float(value)!r}" for name, value in gains.items()]
    return "\n".join(lines) + "\n"
