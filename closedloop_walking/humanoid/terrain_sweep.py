"""Rough-ground robustness of the humanoid in MuJoCo: per obstacle height, how many seeded
floors it walks across (Sec. VII: "flat floors with small obstacles (height ≈ 3 cm)").

For each height H [m] and seed s, the robot walks forward at ``vx_mps`` for ``duration_s``
(the command holds until 3 s before the end) over ``uneven:H`` with seed s (boxes 0.2 H to
H high, 6-30 cm wide, random yaw, from 0.5 m ahead) or, with ``kind="bumpy"``, a smooth
height field from 0 to H (``sim_bridge.terrain``); blind: the controller knows nothing of
the ground. A run *walks* when it meets the walking criteria of the
humanoid tests: it did not fall, its base tilted less than ``max_tilt_deg`` and it ended
within ``final_error_limit_m`` of where the command leads.

Runs are independent: ``jobs`` > 1 runs them in that many processes (each a fresh
interpreter, so MuJoCo and proxsuite are loaded per process, not shared).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.humanoid.simulate import SimulationSpec, run_simulation
from closedloop_walking.parallel import run_tasks
from sim_bridge.terrain import SEEDED_KINDS, Terrain

DEFAULT_HEIGHTS_M = (0.005, 0.01, 0.015, 0.02, 0.03)


@dataclass(frozen=True)
class TerrainSweepSetup:
    """What is held fixed while the floor varies."""

    robot: object  # RobotConfig
    heights_m: tuple[float, ...] = DEFAULT_HEIGHTS_M
    seeds: tuple[int, ...] = tuple(range(7))
    kind: str = "uneven"
    """``uneven`` or ``bumpy``."""
    scheme: str = "closed-loop"
    vx_mps: float = 0.2
    duration_s: float = 20.0
    max_tilt_deg: float = 10.0
    final_error_limit_m: float = 0.3
    robot_file: str | None = None

    def __post_init__(self) -> None:
        if not self.heights_m or not self.seeds:
            raise InvalidInputError("terrain sweep: at least one height and one seed required")
        if self.kind not in SEEDED_KINDS:
            raise InvalidInputError(f"terrain sweep kind {self.kind!r}: expected {SEEDED_KINDS}")
        for height in self.heights_m:
            Terrain(kind=self.kind, max_height_m=height)  # InvalidInputError if out of range
        if self.scheme not in SCHEMES:
            raise InvalidInputError(f"scheme {self.scheme!r}: expected one of {SCHEMES}")
        if not self.duration_s > 3.0:
            raise InvalidInputError(
                f"terrain sweep: duration must exceed the 3 s stop, got {self.duration_s}"
            )

    def spec(self, height_m: float, seed: int) -> SimulationSpec:
        return SimulationSpec(
            robot=self.robot, scheme=self.scheme, vx_mps=self.vx_mps,
            duration_s=self.duration_s, terrain=Terrain(kind=self.kind, max_height_m=height_m),
            seed=seed, robot_file=self.robot_file,
        )  # fmt: skip

    def walked(self, summary: dict) -> bool:
        """The walking criteria of the module docstring on a run's summary."""
        return (
            not summary["fell"]
            and summary["max_base_tilt_deg"] < self.max_tilt_deg
            and summary["final_error_m"] < self.final_error_limit_m
        )


@dataclass(frozen=True)
class TerrainRun:
    """One floor's outcome: ``duration_s`` is the fall time when it fell."""

    height_m: float
    seed: int
    fell: bool
    duration_s: float
    final_error_m: float
    max_base_tilt_deg: float
    walked: bool

    def line(self) -> str:
        outcome = f"fell at {self.duration_s:5.2f} s" if self.fell else "walked" if self.walked \
            else "did not fall, criteria missed"  # fmt: skip
        errors = f"final error {self.final_error_m:.2f} m, tilt {self.max_base_tilt_deg:.1f}°"
        return f"H={100 * self.height_m:.1f} cm seed {self.seed}: {outcome} ({errors})"


def run_floor(setup: TerrainSweepSetup, height_m: float, seed: int) -> TerrainRun:
    """Walk one seeded floor (a process pool's task: module level, picklable)."""
    summary = run_simulation(setup.spec(height_m, seed)).summary
    return TerrainRun(
        height_m, seed, bool(summary["fell"]), float(summary["duration_s"]),
        float(summary["final_error_m"]), float(summary["max_base_tilt_deg"]),
        setup.walked(summary),
    )  # fmt: skip


def _run_floor(task: tuple[TerrainSweepSetup, float, int]) -> TerrainRun:
    return run_floor(*task)


def sweep_terrain(
    setup: TerrainSweepSetup, jobs: int = 1, progress: bool = False
) -> list[TerrainRun]:
    """Every (height, seed) of ``setup``, in that order; ``jobs`` processes (module doc)."""
    tasks = [(setup, h, s) for h in setup.heights_m for s in setup.seeds]

    def report(_: int, run: TerrainRun, done: int) -> None:
        if progress:
            print(f"  [{done}/{len(tasks)}] {run.line()}", file=sys.stderr, flush=True)

    return run_tasks(_run_floor, tasks, jobs, report)


def sweep_table(runs: list[TerrainRun]) -> dict:
    """JSON-ready, per height [m] (key ``f"{H:g}"``): seeds walked and not fallen, the mean
    fall time [s] of those that fell (None: none fell), and every run."""
    table = {}
    for height in dict.fromkeys(r.height_m for r in runs):
        rows = [r for r in runs if r.height_m == height]
        falls = [r.duration_s for r in rows if r.fell]
        table[f"{height:g}"] = {
            "seeds": len(rows),
            "walked": sum(r.walked for r in rows),
            "not_fallen": sum(not r.fell for r in rows),
            "mean_fall_time_s": float(np.mean(falls)) if falls else None,
            "runs": [
                {"seed": r.seed, "walked": r.walked, "fell": r.fell, "duration_s": r.duration_s,
                 "final_error_m": r.final_error_m, "max_base_tilt_deg": r.max_base_tilt_deg}
                for r in rows
            ],
        }  # fmt: skip
    return table
