"""Independent experiment runs (sweeps of MuJoCo walks) in worker processes.

Each worker is a fresh interpreter (the ``spawn`` start method), so MuJoCo and proxsuite
are loaded per process, not shared; the task function must be defined at module level and
its tasks picklable. Runs repeat to ~1e-7 across processes, not bit for bit (proxsuite's
workspaces; CONTRIBUTING.md).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from typing import TypeVar

from closedloop_walking.core.errors import InvalidInputError

Task = TypeVar("Task")
Result = TypeVar("Result")


def _indexed(item: tuple[Callable, int, object]) -> tuple[int, object]:
    function, index, task = item
    return index, function(task)


def run_tasks(
    function: Callable[[Task], Result],
    tasks: Sequence[Task],
    jobs: int = 1,
    report: Callable[[int, Result, int], None] | None = None,
) -> list[Result]:
    """``[function(t) for t in tasks]`` in task order, computed in ``jobs`` processes
    (``jobs == 1``: in this process). ``report(index, result, done)`` is called as each
    result arrives (in completion order when ``jobs > 1``; ``done`` counts the results so
    far, ``index`` is the task's)."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidInputError(f"jobs must be an integer >= 1, got {jobs!r}")
    results: dict[int, Result] = {}

    def collect(index: int, result: Result) -> None:
        results[index] = result
        if report is not None:
            report(index, result, len(results))

    if jobs == 1 or len(tasks) <= 1:
        for index, task in enumerate(tasks):
            collect(index, function(task))
    else:
        items = [(function, i, task) for i, task in enumerate(tasks)]
        with multiprocessing.get_context("spawn").Pool(min(jobs, len(tasks))) as pool:
            for index, result in pool.imap_unordered(_indexed, items):
                collect(index, result)
    return [results[i] for i in range(len(tasks))]
