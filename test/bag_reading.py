"""Reading a recorded bag back with rosbags, an independent reader (imported by the tests)."""

from pathlib import Path

from rosbags.highlevel import AnyReader

from closedloop_walking.bag import bag_namespace, read_metadata
from closedloop_walking.nodes import messages as m


def bag_messages(bag: Path, keep=()) -> tuple[dict[str, list[int]], dict[str, list]]:
    """Header stamps [ns] per topic (clock: the clock) and the messages of the topics in
    ``keep``, in recording order; topics named relative to the bag's namespace (as the
    constants of :mod:`closedloop_walking.nodes.messages`), others absolute."""
    namespace = bag_namespace(read_metadata(bag))
    stamps: dict[str, list[int]] = {}
    messages: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            topic = m.relative_topic(conn.topic, namespace)
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if topic == m.CLOCK_TOPIC else getattr(msg, "header", None)
            stamp = getattr(stamp, "stamp", stamp)
            if stamp is not None:
                stamps.setdefault(topic, []).append(stamp.sec * 10**9 + stamp.nanosec)
            if topic in keep:
                messages.setdefault(topic, []).append(msg)
    return stamps, messages
