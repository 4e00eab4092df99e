"""Reading a recorded bag back with rosbags, an independent reader (imported by the tests)."""

from pathlib import Path

from rosbags.highlevel import AnyReader

CLOCK_TOPIC = "/clock"


def bag_messages(bag: Path, keep=()) -> tuple[dict[str, list[int]], dict[str, list]]:
    """Header stamps [ns] per topic (/clock: the clock) and the messages of the topics in
    ``keep``, in recording order."""
    stamps: dict[str, list[int]] = {}
    messages: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if conn.topic == CLOCK_TOPIC else getattr(msg, "header", None)
            stamp = getattr(stamp, "stamp", stamp)
            if stamp is not None:
                stamps.setdefault(conn.topic, []).append(stamp.sec * 10**9 + stamp.nanosec)
            if conn.topic in keep:
                messages.setdefault(conn.topic, []).append(msg)
    return stamps, messages
