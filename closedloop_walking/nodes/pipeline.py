"""The pipeline of the pendulum layer over DDS: inputs joined by stamp, one answer each.

Every Δt the whole-body node publishes the measured pendulum state ``/pendulum/state``
stamped t_k. Each stage answers t_k once it holds all its inputs stamped t_k —
``footstep_planner_node`` (the reference ``/footsteps``), ``feasibility_node``
(``/footsteps/feasible``), ``mpc_node`` (``/footsteps/optimized``, ``/mpc/prediction``,
``/mpc/zmp_reference``), ``force_distribution_node`` (``/force_distribution/references``) —
and the whole-body node goes on with the outputs of t_k. Stages that start from the plan
being executed also take the ``/footsteps/optimized`` of an earlier update. No stage has a
timer: what runs, and on what, depends on the stamps only, and the stages run the same core
stages in the same order as the in-process loop.

**Schedules** (parameter ``schedule``, :mod:`~closedloop_walking.nodes.scheduling`): in
``lockstep`` every stamp is answered, in order, with the earlier input of exactly the update
answered before, so the walk is the in-process one whatever the machine's load; in
``free_running`` (real time) the newest complete stamp is answered with the newest earlier
input, and stamps it overtook are dropped (``superseded``).

Every stage answers each t_k with exactly one message per output topic, also when it
fails (a held or empty output, see each node), so that the pipeline never stalls on an
error. An input stamp already answered is answered again with the same messages (from a
cache of the last :data:`ANSWER_CACHE` stamps, nothing recomputed): the whole-body node
re-sends a state it has waited too long for, so that a restarted stage — which missed the
messages of t_k — gets them again and the pipeline resumes where it stopped.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.node_base import ControllerNode, Param
from closedloop_walking.nodes.scheduling import SCHEDULES, Lockstep, Schedule, make_schedule

ANSWER_CACHE = 8
"""Answered stamps whose messages are kept for a re-sent input."""
KEPT_STAMPS = 64
"""Messages kept per input topic (older stamps are dropped)."""
WAIT = -1
"""What :meth:`Schedule.previous_stamp` returns for an input to wait for."""


@dataclass(frozen=True)
class Input:
    """One input topic of a stage; ``previous``: needed at an earlier update than t_k (the
    :class:`~closedloop_walking.nodes.scheduling.Schedule` says which), not at t_k. The first
    input is the trigger."""

    topic: str
    previous: bool = False


class StampJoin:
    """Messages of the inputs, by stamp; the complete sets of the trigger stamps the
    ``schedule`` answers (default :class:`~closedloop_walking.nodes.scheduling.Lockstep`)."""

    def __init__(self, inputs: list[Input], schedule: Schedule | None = None):
        self.inputs = inputs
        self.schedule = schedule or Lockstep()
        self.values: dict[str, OrderedDict[int, object]] = {i.topic: OrderedDict() for i in inputs}
        self.answered: OrderedDict[int, list] = OrderedDict()
        self.last_answered_ns: int | None = None
        self.superseded = 0
        """Trigger stamps given up (free running: a newer one was answered first)."""

    def add(self, topic: str, stamp_ns: int, value: object) -> None:
        kept = self.values[topic]
        kept[stamp_ns] = value
        while len(kept) > KEPT_STAMPS:
            kept.popitem(last=False)

    def pending(self) -> list[int]:
        """Trigger stamps (those of the first input) not answered yet, oldest first."""
        trigger, last = self.inputs[0].topic, self.last_answered_ns
        return sorted(s for s in self.values[trigger] if last is None or s > last)

    def ready(self, stamp_ns: int) -> dict[str, object] | None:
        """The inputs of ``stamp_ns`` if all are there, else None."""
        found = {}
        for i in self.inputs:
            kept = self.values[i.topic]
            stamp = stamp_ns
            if i.previous:
                stamp = self.schedule.previous_stamp(kept, self.last_answered_ns, stamp_ns)
                if stamp is None:
                    found[i.topic] = None  # nothing executed before
                    continue
            if stamp == WAIT or stamp not in kept:
                return None
            found[i.topic] = kept[stamp]
        return found

    def record(self, stamp_ns: int, messages: list) -> None:
        self.answered[stamp_ns] = messages
        self.last_answered_ns = stamp_ns
        while len(self.answered) > ANSWER_CACHE:
            self.answered.popitem(last=False)

    def forget(self, stamps: list[int]) -> None:
        """Drop the trigger messages of ``stamps`` (given up: never answered)."""
        trigger = self.values[self.inputs[0].topic]
        for stamp in stamps:
            trigger.pop(stamp, None)
        self.superseded += len(stamps)


def publish(publisher, message) -> None:
    publisher.publish(message)


def receiver(
    join: StampJoin, topic: str, decode, answer, on_malformed, trigger: bool = False,
    on_repeat=None, ready=lambda: True,
):  # fmt: skip
    """The subscription callback of one input of a stage: a trigger stamp answered before is
    answered again from the cache (``on_repeat()``); otherwise the message is decoded (None,
    after ``on_malformed(reason)``, if it cannot be: the stage answers with a held output),
    stored, and, once ``ready()``, the stamps the schedule answers are answered."""

    def receive(msg) -> None:
        stamp_ns = m.time_from_msg(msg.header.stamp)
        if trigger and repeat(join, stamp_ns, publish):
            if on_repeat is not None:
                on_repeat()
            return
        try:
            value = decode(msg)
        except (m.MessageError, ValueError) as error:
            on_malformed(f"malformed {topic}: {error}")
            value = None
        join.add(topic, stamp_ns, value)
        if ready():
            run_pending(join, answer, publish)

    return receive


def run_pending(join: StampJoin, answer: Callable[[int, dict], list], publish) -> None:
    """Answer the pending trigger stamps the join's schedule picks, in stamp order;
    ``answer(stamp, inputs)`` gives ``[(publisher, message), ...]``, which are published and
    cached. The stamps it gives up are forgotten."""
    pending = join.pending()
    chosen = join.schedule.to_answer(pending, lambda stamp: join.ready(stamp) is not None)
    join.forget(join.schedule.superseded(pending, chosen))
    for stamp in chosen:
        messages = answer(stamp, join.ready(stamp))
        join.record(stamp, messages)
        for publisher, message in messages:
            publish(publisher, message)


def repeat(join: StampJoin, stamp_ns: int, publish) -> bool:
    """Publish the cached answer of ``stamp_ns`` again; False if it was not answered."""
    messages = join.answered.get(stamp_ns)
    if messages is None:
        return False
    for publisher, message in messages:
        publish(publisher, message)
    return True


# --- the stage node ---------------------------------------------------------------------------

SCHEME_PARAMETER = Param("closed-loop", "the scheme of Sec. VI-B", choices=SCHEMES)
"""The ``scheme`` parameter of the nodes that run a scheme's part."""
SCHEDULE_PARAMETER = Param(
    "lockstep", "when the stage answers (nodes/scheduling.py)", choices=tuple(SCHEDULES)
)
"""The ``schedule`` parameter of the pipeline's nodes."""


class StageNode(ControllerNode):
    """A pipeline stage: the robot's parameters (read-only), inputs joined by stamp on the
    node's ``schedule``, one answer per trigger stamp, ``/diagnostics``. Subclasses give
    :attr:`NAME`, :attr:`TITLE`, :attr:`PARAMETERS`, their inputs (``(topic, message type,
    QoS, decoder, previous)``), and :meth:`answer`; ``answer`` returns ``[(publisher,
    message), ...]`` and never raises for bad input (it counts it with :meth:`problem` and
    answers with a held output)."""

    NAME = "stage"
    TITLE = "pipeline stage"

    @classmethod
    def parameters(cls) -> dict[str, Param]:
        return {**super().parameters(), "schedule": SCHEDULE_PARAMETER}

    def __init__(self, source_name: str, inputs, **kwargs) -> None:
        super().__init__(source_name, **kwargs)
        schedule = make_schedule(self.values["schedule"])
        topics = [Input(topic, previous) for topic, _, _, _, previous in inputs]
        self.join = StampJoin(topics, schedule)
        self.counters |= {"answers": 0, "repeated": 0, "malformed": 0, "failures": 0}
        self.wall_ms: list[float] = []
        for index, (topic, kind, qos, decode, _) in enumerate(inputs):
            self.create_subscription(kind, topic, self._receiver(topic, decode, index == 0), qos)

    def _receiver(self, topic: str, decode, trigger: bool):
        def repeated() -> None:
            self.counters["repeated"] += 1

        def malformed(reason: str) -> None:
            self.counters["malformed"] += 1
            self.problem(reason)

        return receiver(self.join, topic, decode, self._answer, malformed, trigger, repeated)

    def _answer(self, stamp_ns: int, inputs: dict) -> list:
        self.counters["answers"] += 1
        self.saw(stamp_ns)
        start = time.perf_counter()
        messages = self.answer(stamp_ns, inputs)
        self.wall_ms = [*self.wall_ms[-999:], 1e3 * (time.perf_counter() - start)]
        return messages

    def answer(self, stamp_ns: int, inputs: dict) -> list:
        raise NotImplementedError

    def diagnostic_values(self) -> dict[str, object]:
        return {
            "superseded": self.join.superseded,
            "schedule": self.join.schedule.name,
            "last_answered_s": "" if self.join.last_answered_ns is None
            else self.join.last_answered_ns / 1e9,
            "answer_ms_median": f"{sorted(self.wall_ms)[len(self.wall_ms) // 2]:.3f}"
            if self.wall_ms else "",
            **self.stage_values(),
        }  # fmt: skip

    def stage_values(self) -> dict[str, object]:
        """What a stage adds to ``/diagnostics``."""
        return {}

    def close(self) -> str:
        c = self.counters
        return self.stopped_line(
            f"{c['answers']} answers ({c['repeated']} repeated, {c['malformed']} malformed "
            f"inputs, {c['failures']} failures, {self.join.superseded} superseded)"
        )
