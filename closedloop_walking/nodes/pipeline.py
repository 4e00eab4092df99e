"""The lockstep pipeline of the pendulum layer over DDS: inputs joined by stamp.

Every Δt the whole-body node publishes the measured pendulum state ``/pendulum/state``
stamped t_k, and waits. Each stage answers t_k once it holds all its inputs stamped t_k —
``footstep_planner_node`` (the reference ``/footsteps``), ``feasibility_node``
(``/footsteps/feasible``), ``mpc_node`` (``/footsteps/optimized``, ``/mpc/prediction``,
``/mpc/zmp_reference``), ``force_distribution_node`` (``/force_distribution/references``) —
and the whole-body node goes on with the outputs of t_k. Stages that start from the plan
being executed also wait for the ``/footsteps/optimized`` of the update before (the stamp
they answered last). No stage has a timer: what runs, and on what, depends on the stamps
only, so the walk is the same whatever the machine's load, and the same as the in-process
loop, which runs the same core stages in the same order.

Every stage answers every t_k with exactly one message per output topic, also when it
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

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from closedloop_walking.core.config import ConfigError, RobotConfig
from closedloop_walking.core.schemes import SCHEMES
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.process import freeze_parameters

ANSWER_CACHE = 8
"""Answered stamps whose messages are kept for a re-sent input."""
KEPT_STAMPS = 64
"""Messages kept per input topic (older stamps are dropped)."""


@dataclass(frozen=True)
class Input:
    """One input topic of a stage; ``previous``: needed at the stamp the stage answered
    before (nothing at its first answer), not at t_k. The first input is the trigger."""

    topic: str
    previous: bool = False


class StampJoin:
    """Messages of the inputs, by stamp; the newest complete set for a trigger stamp."""

    def __init__(self, inputs: list[Input]):
        self.inputs = inputs
        self.values: dict[str, OrderedDict[int, object]] = {i.topic: OrderedDict() for i in inputs}
        self.answered: OrderedDict[int, list] = OrderedDict()
        self.last_answered_ns: int | None = None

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
            stamp = self.last_answered_ns if i.previous else stamp_ns
            if i.previous and stamp is None:
                found[i.topic] = None  # the first answer: nothing executed before
                continue
            if stamp not in self.values[i.topic]:
                return None
            found[i.topic] = self.values[i.topic][stamp]
        return found

    def record(self, stamp_ns: int, messages: list) -> None:
        self.answered[stamp_ns] = messages
        self.last_answered_ns = stamp_ns
        while len(self.answered) > ANSWER_CACHE:
            self.answered.popitem(last=False)


def publish(publisher, message) -> None:
    publisher.publish(message)


def receiver(
    join: StampJoin, topic: str, decode, answer, on_malformed, trigger: bool = False,
    on_repeat=None, ready=lambda: True,
):  # fmt: skip
    """The subscription callback of one input of a stage: a trigger stamp answered before is
    answered again from the cache (``on_repeat()``); otherwise the message is decoded (None,
    after ``on_malformed(reason)``, if it cannot be: the stage answers with a held output),
    stored, and, once ``ready()``, every pending stamp with all its inputs is answered."""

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
    """Answer each pending trigger stamp whose inputs are complete, in stamp order;
    ``answer(stamp, inputs)`` gives ``[(publisher, message), ...]``, which are published and
    cached. A stamp answered before is published again from the cache."""
    for stamp in join.pending():
        inputs = join.ready(stamp)
        if inputs is None:
            return  # in order: a later stamp waits for this one
        messages = answer(stamp, inputs)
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

WARNING_THROTTLE_S = 1.0
SCHEME_PARAMETER = ("closed-loop", f"the scheme of Sec. VI-B ({', '.join(SCHEMES)})")
"""The ``scheme`` parameter of the stages that run a scheme's part (default, description)."""


def checked_scheme(name: object, source_name: str = "") -> str:
    """``name`` if it is one of :data:`SCHEMES`, else the ConfigError of the key ``scheme``
    (in ``source_name``)."""
    if not isinstance(name, str) or name not in SCHEMES:
        error = ConfigError("scheme", f"expected one of {', '.join(SCHEMES)}, got {name!r}")
        raise error.in_file(source_name)
    return name


STAGE_PARAMETERS: dict[str, tuple[object, str]] = {
    "diagnostics_period_s": (1.0, "steady-clock period of /diagnostics [s]"),
}


class StageNode(Node):
    """A pipeline stage: the robot's parameters (read-only), inputs joined by stamp, one
    answer per trigger stamp, ``/diagnostics``. Subclasses give :attr:`NAME`,
    :attr:`TITLE`, their inputs (``(topic, message type, QoS, decoder, previous)``), and
    :meth:`answer`; ``answer`` returns ``[(publisher, message), ...]`` and never raises for
    bad input (it counts it with :meth:`problem` and answers with a held output)."""

    NAME = "stage"
    TITLE = "pipeline stage"

    def __init__(self, source_name: str, inputs, parameters=None, **kwargs) -> None:
        super().__init__(self.NAME, automatically_declare_parameters_from_overrides=True, **kwargs)
        source_name = source_name or self.get_fully_qualified_name()
        self.node_parameters = {**STAGE_PARAMETERS, **(parameters or {})}
        try:
            self.robot, self.values = self._read_parameters(source_name)
        except ConfigError:
            self.destroy_node()
            raise
        self.join = StampJoin([Input(topic, previous) for topic, _, _, _, previous in inputs])
        self.counters = {"answers": 0, "repeated": 0, "malformed": 0, "failures": 0}
        self.last_problem = ""
        self._problem_now = False
        self.wall_ms: list[float] = []
        self.diagnostics_pub = self.create_publisher(
            DiagnosticArray, m.DIAGNOSTICS_TOPIC, m.OUTPUT_QOS
        )
        for index, (topic, kind, qos, decode, _) in enumerate(inputs):
            self.create_subscription(kind, topic, self._receiver(topic, decode, index == 0), qos)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.values["diagnostics_period_s"], self.publish_diagnostics,
                          clock=steady)  # fmt: skip

    def _read_parameters(self, source_name: str) -> tuple[RobotConfig, dict[str, object]]:
        for name, (default, _) in self.node_parameters.items():
            if not self.has_parameter(name):
                self.declare_parameter(name, default)
        flat = {name: p.value for name, p in self.get_parameters_by_prefix("").items()}
        robot = m.robot_config_from_parameters(flat, source_name, self.node_parameters)
        values = {}
        for name, (default, _) in self.node_parameters.items():
            value = flat[name]
            if isinstance(default, float) and type(value) is int:
                value = float(value)
            if type(value) is not type(default):
                error = ConfigError(name, f"expected a {type(default).__name__}, got {value!r}")
                raise error.in_file(source_name)
            if isinstance(value, float) and not 0.0 < value < float("inf"):
                raise ConfigError(name, f"must be finite and > 0, got {value}").in_file(source_name)
            values[name] = value
        if "scheme" in values:
            checked_scheme(values["scheme"], source_name)
        freeze_parameters(self, self.node_parameters, m.NODE_PARAMETERS)
        return robot, values

    def _receiver(self, topic: str, decode, trigger: bool):
        def repeated() -> None:
            self.counters["repeated"] += 1

        def malformed(reason: str) -> None:
            self.counters["malformed"] += 1
            self.problem(reason)

        return receiver(self.join, topic, decode, self._answer, malformed, trigger, repeated)

    def _answer(self, stamp_ns: int, inputs: dict) -> list:
        self.counters["answers"] += 1
        start = time.perf_counter()
        messages = self.answer(stamp_ns, inputs)
        self.wall_ms = [*self.wall_ms[-999:], 1e3 * (time.perf_counter() - start)]
        return messages

    def answer(self, stamp_ns: int, inputs: dict) -> list:
        raise NotImplementedError

    def ok(self) -> None:
        """The latest answer had no problem."""
        self._problem_now = False

    def problem(self, text: str) -> None:
        """A problem with the latest answer: counted by the caller, logged (throttled)."""
        self.last_problem = text
        self._problem_now = True
        self.get_logger().warning(text, throttle_duration_sec=WARNING_THROTTLE_S)

    def diagnostic_values(self) -> dict[str, object]:
        return {}

    def publish_diagnostics(self) -> None:
        """WARN while the latest answer had a problem, OK otherwise."""
        values = {
            **self.counters,
            "last_answered_s": "" if self.join.last_answered_ns is None
            else self.join.last_answered_ns / 1e9,
            "answer_ms_median": f"{sorted(self.wall_ms)[len(self.wall_ms) // 2]:.3f}"
            if self.wall_ms else "",
            **self.diagnostic_values(),
            "last_problem": self.last_problem,
        }  # fmt: skip
        problem = self.last_problem if self._problem_now else None
        array = m.diagnostics_to_msg(
            f"{self.NAME}: {self.TITLE}",
            problem,
            self.robot.name,
            values,
            self.join.last_answered_ns or 0,
        )
        self.diagnostics_pub.publish(array)

    def close(self) -> str:
        c = self.counters
        last = self.join.last_answered_ns
        when = "-" if last is None else f"{last / 1e9:.3f}"
        return (
            f"{self.NAME} stopped at t = {when} s after {c['answers']} answers "
            f"({c['repeated']} repeated, {c['malformed']} malformed inputs, "
            f"{c['failures']} failures)"
        )
