"""The rosbag2 MCAP writer, checked with independent readers (rosbags, mcap-ros2-support).

Ground truth: the ``.msg`` files the message wheels install, rosbags' own copy of the Jazzy
message definitions and RIHS01 hashes (its typestore), and rosbags' CDR encoder. The CDR
bytes of the round trips come from rosbags, not from ``rclpy.serialization``: rmw_fastrtps'
``serialize_message`` returns a buffer of the *estimated* size, so messages with sequences
carry trailing junk bytes that strict readers refuse (DDS sends the exact bytes, which is
what the recorder writes).
"""

import array
import dataclasses
import math
import types
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PointStamped, Twist, Vector3, WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype, QosDurability, QosReliability
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from closedloop_walking import bag

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
SEPARATOR = "\n" + "=" * 80 + "\n"

EXPECTED_DEPENDENCIES = {
    # Depth first, each dependency once, sorted at every level (rosbag2's order).
    "sensor_msgs/msg/JointState": ["std_msgs/Header", "builtin_interfaces/Time"],
    "geometry_msgs/msg/WrenchStamped": [
        "geometry_msgs/Wrench",
        "geometry_msgs/Vector3",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ],
    "trajectory_msgs/msg/JointTrajectory": [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "trajectory_msgs/JointTrajectoryPoint",
        "builtin_interfaces/Duration",
    ],
}


def ros_type_name(msg) -> str:
    return f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"


def full_name(short: str) -> str:
    package, name = bag.split_type_name(short)
    return f"{package}/msg/{name}"


def sections(definition: str) -> list[tuple[str, str]]:
    """``[(type, .msg text)]`` of a ros2msg schema, the root first."""
    parts = definition.split(SEPARATOR)
    root = ("", parts[0])
    rest = []
    for part in parts[1:]:
        header, _, text = part.partition("\n")
        assert header.startswith("MSG: "), header
        rest.append((header.removeprefix("MSG: "), text))
    return [root, *rest]


def nested_types(type_name: str) -> set[str]:
    """Every message type that ``type_name`` uses, per rosbags' Jazzy definitions."""
    found = set()
    pending = [type_name]
    while pending:
        _, fields = TYPESTORE.fielddefs[pending.pop()]
        for _, (kind, detail) in fields:
            if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                kind, detail = detail[0]
            if kind == Nodetype.NAME and detail not in found:
                found.add(detail)
                pending.append(detail)
    return found


def plain(value):
    """Nested dicts, lists and numbers of a message from rclpy, rosbags or mcap_ros2."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value):
        fields = [f.name for f in dataclasses.fields(value) if not f.name.startswith("__")]
        return {name: plain(getattr(value, name)) for name in fields}
    if isinstance(value, types.SimpleNamespace):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, list | tuple | array.array | np.ndarray):
        return [plain(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def to_rosbags(msg):
    """The rosbags object equal to an rclpy message (primitive sequences as numpy arrays)."""
    values = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, "get_fields_and_field_types"):
            value = to_rosbags(value)
        elif isinstance(value, list) and value and hasattr(value[0], "get_fields_and_field_types"):
            value = [to_rosbags(item) for item in value]
        elif isinstance(value, array.array | np.ndarray):
            value = np.array(value)
        values[name] = value
    return TYPESTORE.types[ros_type_name(msg)](**values)


def cdr(msg) -> bytes:
    """Exact CDR bytes of a message (rosbags' encoder); rclpy decodes them back to ``msg``."""
    data = bytes(TYPESTORE.serialize_cdr(to_rosbags(msg), ros_type_name(msg)))
    assert deserialize_message(data, type(msg)) == msg
    return data


def sample_messages():
    stamp = Time(sec=1_000, nanosec=5_000_000)
    header = Header(stamp=stamp, frame_id="world")
    joint_state = JointState(
        header=header,
        name=["L_HIP_P", "R_HIP_P", "WAIST_Y"],
        position=[0.1, -0.2, math.pi],
        velocity=[1e-300, -0.0, math.inf],
        effort=[],
    )
    wrench = WrenchStamped(header=Header(stamp=stamp, frame_id="l_sole"))
    wrench.wrench.force = Vector3(x=1.5, y=-2.25, z=611.9)
    wrench.wrench.torque = Vector3(x=0.01, y=-0.02, z=0.0)
    trajectory = JointTrajectory(
        header=header,
        joint_names=["foot", "x", "y", "yaw", "t_ds", "t_s"],
        points=[
            JointTrajectoryPoint(
                positions=[-1.0, 0.0, 1.0, 0.0, 0.0, math.inf],
                time_from_start=Duration(sec=0, nanosec=0),
            ),
            JointTrajectoryPoint(
                positions=[0.0, 0.1, 0.09, 0.0, 0.2, 0.9],
                velocities=[0.5] * 6,
                time_from_start=Duration(sec=1, nanosec=250_000_000),
            ),
        ],
    )
    twist = Twist(linear=Vector3(x=0.2, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=-0.3))
    point = PointStamped(header=header)
    point.point.x, point.point.y = 0.012, -0.034
    return {
        "/joint_states": joint_state,
        "/wrench/left": wrench,
        "/footsteps": trajectory,
        "/cmd_vel": twist,
        "/mpc/zmp_reference": point,
        "/clock": Clock(clock=stamp),
    }


# --- schema text ----------------------------------------------------------------------------


@pytest.mark.parametrize("type_name", sorted(EXPECTED_DEPENDENCIES))
def test_schema_text_is_the_msg_files_with_their_dependencies(type_name):
    definition = bag.message_definition(type_name)
    parts = sections(definition)
    assert [name for name, _ in parts[1:]] == EXPECTED_DEPENDENCIES[type_name]
    # Every section is the installed .msg file, verbatim (comments included, as rosbag2).
    assert parts[0][1] == bag.msg_file(type_name).read_text(encoding="utf-8")
    for name, text in parts[1:]:
        assert text == bag.msg_file(name).read_text(encoding="utf-8")
    # The dependencies are exactly the nested types of rosbags' independent definitions.
    assert {full_name(name) for name, _ in parts[1:]} == nested_types(type_name)


@pytest.mark.parametrize("type_name", sorted(EXPECTED_DEPENDENCIES))
def test_schema_sections_parse_to_rosbags_definitions(type_name):
    for name, text in sections(bag.message_definition(type_name)):
        name = full_name(name) if name else type_name
        parsed = get_types_from_msg(text, name)
        assert parsed[name] == TYPESTORE.fielddefs[name]


def test_msg_dependencies_reads_the_first_word_of_each_field_line():
    text = (
        "# Point p in a comment\n"
        "Point p\n"
        "  geometry_msgs/Vector3[3] v   # fixed array\n"
        "builtin_interfaces/Time[<=4] t\n"
        "string<=8 bounded\n"
        "uint8 MODE_A=1\n"
        "float64[] values\n"
        "\n"
    )
    assert bag.msg_dependencies(text, "pkg") == {
        "pkg/Point",
        "geometry_msgs/Vector3",
        "builtin_interfaces/Time",
    }


def test_type_hash_is_rosbags_rihs01():
    for type_name in EXPECTED_DEPENDENCIES:
        assert bag.type_hash(type_name) == TYPESTORE.hash_rihs01(type_name)


def test_unknown_types_are_clear_errors():
    with pytest.raises(bag.BagError, match="not a message type name"):
        bag.message_definition("JointState")
    with pytest.raises(bag.BagError, match="no_such_msgs/msg/Thing.msg"):
        bag.message_definition("no_such_msgs/msg/Thing")
    with pytest.raises(bag.BagError, match="cannot import"):
        bag.message_class("sensor_msgs/msg/NoSuchType")


# --- round trips ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def written_bag(tmp_path_factory):
    """A bag of two messages per topic, log times 1 ms apart, /footsteps transient-local."""
    path = tmp_path_factory.mktemp("bags") / "roundtrip"
    messages = sample_messages()
    latched = bag.OfferedQos(durability="transient_local")
    expected = []
    with bag.BagWriter(path) as writer:
        for topic, msg in messages.items():
            qos = [latched] if topic == "/footsteps" else [bag.OfferedQos()]
            writer.add_topic(topic, ros_type_name(msg), qos)
        t_ns = 1_700_000_000_000_000_000
        for repeat in range(2):
            for topic, msg in messages.items():
                writer.write(topic, cdr(msg), t_ns, publish_time_ns=t_ns - 7, sequence=repeat)
                expected.append((topic, t_ns, msg))
                t_ns += 1_000_000
    return path, expected


def test_rosbags_reads_every_message_back_equal(written_bag):
    path, expected = written_bag
    with AnyReader([path]) as reader:
        got = [
            (conn.topic, t_ns, plain(reader.deserialize(raw, conn.msgtype)))
            for conn, t_ns, raw in reader.messages()
        ]
        assert reader.message_count == len(expected)
        assert reader.start_time == expected[0][1]
        assert reader.end_time == expected[-1][1] + 1  # rosbags: one past the last
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert got == [(topic, t_ns, plain(msg)) for topic, t_ns, msg in expected]
    assert qos["/footsteps"][0].durability == QosDurability.TRANSIENT_LOCAL
    assert qos["/cmd_vel"][0].durability == QosDurability.VOLATILE
    assert all(q[0].reliability == QosReliability.RELIABLE for q in qos.values())


def test_mcap_ros2_decodes_every_message_from_the_schemas_alone(written_bag):
    path, expected = written_bag
    with (path / f"{path.name}_0.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(log_time_order=True))
    assert [(c.topic, m.log_time, plain(msg)) for _, c, m, msg in decoded] == [
        (topic, t_ns, plain(msg)) for topic, t_ns, msg in expected
    ]
    assert [m.publish_time for _, _, m, _ in decoded] == [t_ns - 7 for _, t_ns, _ in expected]
    assert {s.name for s, _, _, _ in decoded} == {ros_type_name(msg) for _, _, msg in expected}
    assert {s.encoding for s, _, _, _ in decoded} == {"ros2msg"}
    assert {c.message_encoding for _, c, _, _ in decoded} == {"cdr"}


def test_read_messages_gives_the_rclpy_messages(written_bag):
    path, expected = written_bag
    assert list(bag.read_messages(path)) == expected
    assert [t for t, _, _ in bag.read_messages(path, ["/cmd_vel"])] == ["/cmd_vel"] * 2


def test_metadata_counts_match_the_mcap_statistics(written_bag):
    path, expected = written_bag
    info = bag.read_metadata(path)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == [f"{path.name}_0.mcap"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == expected[0][1]
    assert info["duration"]["nanoseconds"] == expected[-1][1] - expected[0][1]
    assert info["message_count"] == len(expected) == info["files"][0]["message_count"]
    with (path / f"{path.name}_0.mcap").open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        header = reader.get_header()
        records = list(reader.iter_metadata())
    channels = {c.id: c.topic for c in summary.channels.values()}
    mcap_counts = {channels[i]: n for i, n in summary.statistics.channel_message_counts.items()}
    assert bag.topic_counts(info) == mcap_counts == dict.fromkeys(sample_messages(), 2)
    assert header.profile == "ros2"
    assert [r.name for r in records] == ["rosbag2"]
    assert "message_count: 12" in records[0].metadata["serialized_metadata"]
    for topic in info["topics_with_message_count"]:
        meta = topic["topic_metadata"]
        assert meta["type_description_hash"] == TYPESTORE.hash_rihs01(meta["type"])
        assert meta["serialization_format"] == "cdr"
        assert meta["offered_qos_profiles"][0]["deadline"] == {
            "sec": 9223372036,
            "nsec": 854775807,
        }


def test_compressed_chunks_read_back(tmp_path):
    msg = sample_messages()["/joint_states"]
    with bag.BagWriter(tmp_path / "z", compression="zstd") as writer:
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for k in range(50):
            writer.write("/joint_states", cdr(msg), 10 + k)
    with AnyReader([tmp_path / "z"]) as reader:
        assert [plain(reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()] == [
            plain(msg)
        ] * 50


def test_writer_refuses_what_rosbag2_refuses(tmp_path):
    (tmp_path / "exists").mkdir()
    with pytest.raises(bag.BagError, match="exists already"):
        bag.BagWriter(tmp_path / "exists")
    with pytest.raises(bag.BagError, match="compression"):
        bag.BagWriter(tmp_path / "c", compression="bz2")
    writer = bag.BagWriter(tmp_path / "b")
    writer.add_topic("/a", "std_msgs/msg/Header")
    with pytest.raises(bag.BagError, match="already in the bag"):
        writer.add_topic("/a", "std_msgs/msg/Header")
    with pytest.raises(bag.BagError, match="was not added"):
        writer.write("/b", b"", 0)
    info = writer.close()
    assert info["message_count"] == 0 and writer.close() == info  # idempotent
    assert Path(tmp_path / "b" / "metadata.yaml").is_file()
