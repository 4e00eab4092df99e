"""When a stage of the pipeline answers: lockstep or free running, two small strategies.

A stage (:mod:`~closedloop_walking.nodes.pipeline`) answers a trigger stamp t_k once it holds
its inputs of t_k — the messages of the same update, from the stages before it — and, for the
inputs marked ``previous``, a message of an earlier update (the plan executed since, the
model's state). The schedule decides which earlier message and which trigger stamps:

* :class:`Lockstep` (the deterministic graph, with the bridge waiting for each command): the
  ``previous`` input of exactly the stamp answered before, and every trigger stamp answered
  in order, a later one waiting for an earlier one. What runs on what depends on the stamps
  only, so the walk is the in-process one whatever the machine's load.
* :class:`FreeRunning` (real time, as on a robot: nobody waits): the newest ``previous``
  input older than t_k, whatever it answered, and only the newest trigger stamp whose inputs
  are complete; older stamps still waiting are dropped (counted, ``superseded``), since an
  answer to an old state is worth less than one to the newest.

Chosen once from the node's ``schedule`` parameter (:func:`make_schedule`); the stages never
ask which one they have.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Collection
from typing import ClassVar


class Schedule(ABC):
    """Which stamps a stage answers, and with which earlier inputs."""

    name: ClassVar[str]

    @abstractmethod
    def previous_stamp(
        self, kept: Collection[int], last_answered_ns: int | None, stamp_ns: int
    ) -> int | None:
        """The stamp of a ``previous`` input to answer ``stamp_ns`` with, among the ``kept``
        stamps of that input; None: answer without one (nothing executed before, or nothing
        kept); -1: wait for it."""

    @abstractmethod
    def to_answer(self, pending: list[int], complete: Callable[[int], bool]) -> list[int]:
        """The trigger stamps to answer now, in order, of the ``pending`` ones (unanswered,
        oldest first); ``complete(stamp)``: all of its inputs are in."""

    def superseded(self, pending: list[int], answered: list[int]) -> list[int]:
        """The pending stamps given up once ``answered`` were answered (none in lockstep)."""
        return []


class Lockstep(Schedule):
    """Every trigger stamp, in order, with the inputs of the update answered before."""

    name = "lockstep"

    def previous_stamp(self, kept, last_answered_ns, stamp_ns):
        if last_answered_ns is None:
            return None  # the first answer: nothing executed before
        return last_answered_ns if last_answered_ns in kept else -1

    def to_answer(self, pending, complete):
        answer = []
        for stamp in pending:
            if not complete(stamp):
                break  # in order: a later stamp waits for this one
            answer.append(stamp)
        return answer


class FreeRunning(Schedule):
    """The newest complete trigger stamp, with the newest earlier inputs."""

    name = "free_running"

    def previous_stamp(self, kept, last_answered_ns, stamp_ns):
        earlier = [s for s in kept if s < stamp_ns]
        return max(earlier) if earlier else None

    def to_answer(self, pending, complete):
        ready = [stamp for stamp in pending if complete(stamp)]
        return ready[-1:]

    def superseded(self, pending, answered):
        if not answered:
            return []
        return [stamp for stamp in pending if stamp < answered[-1]]


SCHEDULES: dict[str, type[Schedule]] = {cls.name: cls for cls in (Lockstep, FreeRunning)}
"""The schedules by name (the ``schedule`` parameter's choices), lockstep first."""


def make_schedule(name: str) -> Schedule:
    """The schedule called ``name`` (one of :data:`SCHEDULES`); ValueError otherwise."""
    try:
        return SCHEDULES[name]()
    except KeyError:
        raise ValueError(f"unknown schedule {name!r}; expected one of {tuple(SCHEDULES)}") from None
