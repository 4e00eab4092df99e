"""``recorder_node``: records topics of the graph, raw, into a rosbag2-compatible MCAP bag.

What ``ros2 bag record -s mcap`` does, without ros2cli or rosbag2 (neither exists as a
wheel): every ``discovery_period_s`` the node lists the graph's topics
(``get_topic_names_and_types``) and subscribes to each new one that has a publisher and
passes the filters. Subscriptions are raw (the CDR bytes are written as received, never
deserialized) with the QoS that matches every publisher, as rosbag2 chooses it: reliable if
all publishers are reliable (else best effort), transient-local if all are (so a latched
``/footsteps`` sent before the recorder started is recorded too), else volatile. The
publishers' QoS profiles go into the bag, so a player re-offers them. Bag layout and
format: :mod:`closedloop_walking.bag`.

Times. A message's log time is its receive time on the node's clock when its callback runs:
sim time (the latest ``/clock``) with ``use_sim_time:=true``, else the system clock (UNIX
epoch) [ns]. With sim time, messages that arrive before the first ``/clock`` get 0, as in
rosbag2. The publish time is the DDS source timestamp (the publisher's system clock) and the
sequence the publisher's sequence number.

Parameters (``-p name:=value``):

- ``output`` (string): the bag directory, which must not exist. Default
  ``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as rosbag2 names it.
- ``topics`` (string array): topic names or ``fnmatch`` patterns to record (``/mpc/*``;
  a relative one, ``mpc/*``, is taken in the node's namespace); empty or unset: every topic
  of the node's namespace (every topic in the root namespace).
- ``exclude`` (string array): names or patterns never recorded; applied after ``topics``.
- ``include_hidden_topics`` (bool, false): also record topics with a ``_``-prefixed part.
- ``discovery_period_s`` (double, 0.1 s): period of the topic discovery.
- ``progress_period_s`` (double, 5 s): period of the progress line on stderr (messages
  written per topic; 0 disables it).
- ``queue_depth`` (int, 1000): depth of each subscription's history (KEEP_LAST): the
  recorder may fall 1000 messages behind on a topic (5 s of a 200 Hz one) without a loss
  (with 100, a loaded machine once lost 31 ticks of /clock).
- ``compression`` (string, ``none``): MCAP chunk compression, ``none``, ``lz4`` or ``zstd``.

**Namespaces.** A recorder started in a namespace (``-r __ns:=/robot1``) records the topics
under it only (``/robot1/...``: one robot of several in a domain), and writes the namespace
into the bag's metadata (``custom_data``), where the bag readers find it.

Ctrl-C or SIGTERM: the bag is finalized (MCAP summary, ``metadata.yaml``), one line
summarizes it and the process exits 0. A bad parameter or an existing ``output``: one line,
exit 1. Everything runs in one SingleThreadedExecutor; the timers run on the steady clock,
so discovery and progress go on while sim time stands still.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fnmatch import fnmatchcase
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.topic_endpoint_info import TopicEndpointInfo

from closedloop_walking.bag import COMPRESSIONS, BagError, BagWriter, OfferedQos, message_class
from closedloop_walking.nodes.messages import resolved_topic
from closedloop_walking.nodes.process import run_node

NODE_NAME = "recorder_node"
WARNING_THROTTLE_S = 5.0


@dataclass(frozen=True)
class RecorderSettings:
    """The node's parameters, validated (see the module docstring)."""

    output: str
    topics: tuple[str, ...]
    exclude: tuple[str, ...]
    include_hidden_topics: bool
    discovery_period_s: float
    progress_period_s: float
    queue_depth: int
    compression: str


def default_output(now_s: float | None = None) -> str:
    """rosbag2's default bag name, ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time)."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.localtime(now_s))


def is_hidden(topic: str) -> bool:
    """A topic with a hidden part (``/_foo`` or ``/a/_b``), which rosbag2 skips by default."""
    return any(part.startswith("_") for part in topic.split("/"))


def in_namespace(topic: str, namespace: str) -> bool:
    """Whether ``topic`` lies under ``namespace`` (every topic is under ``/``)."""
    return namespace == "/" or topic.startswith(namespace.rstrip("/") + "/")


def resolved_patterns(patterns: Sequence[str], namespace: str) -> tuple[str, ...]:
    """The ``topics``/``exclude`` patterns as absolute ones (a relative one in ``namespace``)."""
    return tuple(resolved_topic(p, namespace) for p in patterns)


def selected(topic: str, settings: RecorderSettings, namespace: str = "/") -> bool:
    """Whether ``topic`` passes the namespace, ``topics``/``exclude`` (absolute patterns)
    and hidden filters."""
    if not in_namespace(topic, namespace):
        return False
    if is_hidden(topic) and not settings.include_hidden_topics:
        return False
    if settings.topics and not any(fnmatchcase(topic, p) for p in settings.topics):
        return False
    return not any(fnmatchcase(topic, p) for p in settings.exclude)


def offered_qos(info: TopicEndpointInfo) -> OfferedQos:
    """A publisher's QoS from the graph, in rosbag2's vocabulary."""
    q = info.qos_profile
    return OfferedQos(
        history=HistoryPolicy(q.history).name.lower(),
        depth=q.depth,
        reliability=ReliabilityPolicy(q.reliability).name.lower(),
        durability=DurabilityPolicy(q.durability).name.lower(),
        deadline_ns=q.deadline.nanoseconds,
        lifespan_ns=q.lifespan.nanoseconds,
        liveliness=LivelinessPolicy(q.liveliness).name.lower(),
        liveliness_lease_duration_ns=q.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions,
    )


def type_hash_string(info: TopicEndpointInfo) -> str | None:
    """The endpoint's type hash as rosbag2 writes it (``RIHS01_<hex>``); None if unset."""
    digest = info.topic_type_hash
    if digest is None or digest.version < 1:
        return None
    return f"RIHS{digest.version:02d}_{digest.value.hex()}"


def request_qos(offers: Sequence[OfferedQos], depth: int) -> QoSProfile:
    """The subscription QoS that matches every offer (rosbag2's rule, module docstring)."""
    reliable = all(o.reliability == "reliable" for o in offers)
    latched = all(o.durability == "transient_local" for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class _Receiver:
    """A raw subscription's callback: ``(data, message_info)``, bound to one topic.

    A class rather than a lambda with a default argument: rclpy passes the message info
    only to callbacks that cannot be called with one argument.
    """

    def __init__(self, node: RecorderNode, topic: str):
        self.node = node
        self.topic = topic

    def __call__(self, data: bytes, info: dict[str, Any]) -> None:
        self.node.record(self.topic, data, info)


class RecorderNode(Node):
    """``recorder_node``: discovers, subscribes raw and writes a :class:`BagWriter`."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.namespace = self.get_namespace()
        self.settings = self._settings()
        self.bag = BagWriter(
            self.settings.output, compression=self.settings.compression, namespace=self.namespace
        )
        self._recorded: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._progress_counts: dict[str, int] = {}
        self._started = time.monotonic()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.settings.discovery_period_s, self.discover, clock=steady)
        if self.settings.progress_period_s > 0.0:
            self.create_timer(self.settings.progress_period_s, self._progress, clock=steady)
        which = "all topics" if not self.settings.topics else ", ".join(self.settings.topics)
        if self.namespace != "/":
            which += f" in {self.namespace}"
        clock = "sim time (/clock)" if self._use_sim_time() else "system time"
        self.get_logger().info(
            f"recording {which} to {self.bag.path} (log times: {clock}, discovery every "
            f"{self.settings.discovery_period_s:g} s)"
        )
        self.discover()

    # ------------------------------------------------------------------ parameters
    def _declare(self, name: str, default: Any, description: str) -> Any:
        descriptor = ParameterDescriptor(description=description, read_only=True)
        return self.declare_parameter(name, default, descriptor).value

    def _use_sim_time(self) -> bool:
        return bool(self.get_parameter("use_sim_time").value)

    def _settings(self) -> RecorderSettings:
        declare = self._declare
        topics = declare("topics", Parameter.Type.STRING_ARRAY, "names or patterns; [] = all")
        exclude = declare("exclude", Parameter.Type.STRING_ARRAY, "names or patterns skipped")
        settings = RecorderSettings(
            output=declare("output", "", "bag directory (must not exist)") or default_output(),
            topics=resolved_patterns(topics or (), self.namespace),
            exclude=resolved_patterns(exclude or (), self.namespace),
            include_hidden_topics=declare("include_hidden_topics", False, "record /_x topics"),
            discovery_period_s=declare("discovery_period_s", 0.1, "topic discovery period [s]"),
            progress_period_s=declare("progress_period_s", 5.0, "progress line period [s]"),
            queue_depth=declare("queue_depth", 1000, "subscription history depth"),
            compression=declare("compression", "none", "MCAP chunk compression"),
        )
        if settings.discovery_period_s <= 0.0:
            raise ParameterException("discovery_period_s must be > 0", ["discovery_period_s"])
        if settings.queue_depth < 1:
            raise ParameterException("queue_depth must be >= 1", ["queue_depth"])
        if settings.compression not in COMPRESSIONS:
            raise ParameterException(f"compression not in {sorted(COMPRESSIONS)}", ["compression"])
        return settings

    # ------------------------------------------------------------------ discovery
    def discover(self) -> None:
        """Subscribe to every new selected topic that has a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped:
                continue
            if not selected(topic, self.settings, self.namespace):
                self._skipped.add(topic)
                continue
            if len(types) != 1:
                self._skip(topic, f"it has {len(types)} types ({', '.join(types)})")
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if publishers:  # else: only subscribers so far, the QoS to match is unknown
                self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic: str, type_name: str, publishers: list[TopicEndpointInfo]):
        offers = [offered_qos(p) for p in publishers]
        try:
            msg_type = message_class(type_name)
            self.bag.add_topic(topic, type_name, offers, type_hash_string(publishers[0]))
        except BagError as error:
            self._skip(topic, str(error))
            return
        qos = request_qos(offers, self.settings.queue_depth)
        self._recorded[topic] = self.create_subscription(
            msg_type, topic, _Receiver(self, topic), qos, raw=True
        )
        self.get_logger().info(
            f"subscribed to {topic} [{type_name}] ({qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()})"
        )

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not recording {topic}: {reason}")

    # ------------------------------------------------------------------ recording
    def record(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        """Write one received message (log time: the node's clock now)."""
        if self.bag.closed:
            return
        sequence = (info.get("publication_sequence_number") or 0) & 0xFFFFFFFF
        self.bag.write(
            topic,
            data,
            self.get_clock().now().nanoseconds,
            info.get("source_timestamp"),
            sequence,
        )

    def _progress(self) -> None:
        counts = self.bag.counts
        rates = {
            t: (n - self._progress_counts.get(t, 0)) / self.settings.progress_period_s
            for t, n in counts.items()
        }
        self._progress_counts = dict(counts)
        per_topic = ", ".join(f"{t} {n} ({rates[t]:.0f}/s)" for t, n in sorted(counts.items()))
        self.get_logger().info(
            f"{time.monotonic() - self._started:.0f} s, {sum(counts.values())} messages: "
            f"{per_topic or 'no topic yet'}"
        )

    def close(self) -> str:
        """Finalize the bag; one line describing it."""
        info = self.bag.close()
        return (
            f"bag {self.bag.path} closed: {info['message_count']} messages on "
            f"{len(self.bag.topics)} topics over {info['duration']['nanoseconds'] / 1e9:.3f} s"
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``recorder_node``: 0 after Ctrl-C or SIGTERM, 1 on a bad parameter."""
    fatal = (BagError, ParameterException)
    return run_node(RecorderNode, NODE_NAME, fatal, args, on_exit=RecorderNode.close)


if __name__ == "__main__":
    sys.exit(main())
