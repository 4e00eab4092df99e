"""The base of the controller nodes (closedloop_walking/nodes/node_base.py), in this process.

A small node on the base: its parameters are declared read-only with their descriptions and
ranges, a bad value is a ConfigError naming the key and the file, ``/diagnostics`` is stamped
with the newest input stamp (sim time without a ``/clock`` subscription) and goes WARN on a
problem until the next good piece of work.
"""

import math

import pytest
import rclpy
from dds_isolation import dds_settings
from rclpy.context import Context

from closedloop_walking.core.config import ConfigError, robot_config_path
from closedloop_walking.nodes.node_base import POSITIVE_S, ControllerNode, Param

ROBOT_FILE = robot_config_path("jvrc1")


class SmallNode(ControllerNode):
    NAME = "small_node"
    TITLE = "a node for the test"
    PARAMETERS = {
        "gain": Param(0.5, "a gain", low=0.0, high=1.0),
        "period_s": Param(0.05, "a period [s]", **POSITIVE_S),
        "mode": Param("fast", "how", choices=("fast", "slow")),
        "count": Param(3, "how many", low=1, high=10),
        "enabled": Param(True, "on or off"),
    }


@pytest.fixture
def context(monkeypatch, tmp_path):
    for key, value in dds_settings(70, tmp_path).items():
        monkeypatch.setenv(key, value)
    contexts = []

    def make(*overrides: str) -> Context:
        context = Context()
        args = ["--ros-args", "--params-file", str(ROBOT_FILE)]
        for override in overrides:
            args += ["-p", override]
        rclpy.init(args=args, context=context)
        contexts.append(context)
        return context

    yield make
    for context in contexts:
        rclpy.try_shutdown(context=context)


def small(context, *overrides) -> SmallNode:
    return SmallNode("jvrc1.yaml", context=context(*overrides), start_parameter_services=False)


def test_parameters_are_read_only_described_and_ranged(context):
    node = small(context, "gain:=0.25", "count:=4")
    assert node.values == {
        "diagnostics_period_s": 1.0, "gain": 0.25, "period_s": 0.05, "mode": "fast",
        "count": 4, "enabled": True,
    }  # fmt: skip
    gain = node.describe_parameter("gain")
    assert gain.read_only and gain.description.startswith("a gain")
    assert (gain.floating_point_range[0].from_value, gain.floating_point_range[0].to_value) == (
        0.0, 1.0,
    )  # fmt: skip
    count = node.describe_parameter("count")
    assert (count.integer_range[0].from_value, count.integer_range[0].to_value) == (1, 10)
    assert "> 0" in node.describe_parameter("period_s").description
    assert "one of fast, slow" in node.describe_parameter("mode").description
    assert node.describe_parameter("body.mass_kg").read_only
    assert node.robot.body.mass_kg == pytest.approx(62.4)
    node.destroy_node()


@pytest.mark.parametrize(
    ("override", "key", "reason"),
    [
        ("gain:=1.5", "gain", "must be <= 1"),
        ("gain:=-0.1", "gain", "must be >= 0"),
        ("period_s:=0.0", "period_s", "must be > 0"),
        ("mode:=medium", "mode", "expected one of fast, slow"),
        ("count:=0", "count", "must be >= 1"),
        ("enabled:=maybe", "enabled", "expected a bool"),
        ("diagnostics_period_s:=-1.0", "diagnostics_period_s", "must be > 0"),
    ],
)
def test_a_bad_value_is_an_error_naming_the_key_and_the_file(context, override, key, reason):
    with pytest.raises(ConfigError) as raised:
        small(context, override)
    assert raised.value.key == key and raised.value.source == "jvrc1.yaml"
    assert reason in str(raised.value)


def test_a_float_must_be_finite_unless_its_bound_is_infinite():
    with pytest.raises(ConfigError, match="finite"):
        Param(1.0, "x").checked("x", math.inf)
    assert Param(1.0, "x", low=0.0, high=math.inf).checked("x", math.inf) == math.inf
    assert Param(1.0, "x").checked("x", 2) == 2.0  # an integer for a float


def test_diagnostics_are_stamped_with_the_newest_input_and_warn_until_ok(context):
    node = small(context)
    sent = []
    node.diagnostics_pub.publish = sent.append
    node.saw(3_000_000_000)
    node.saw(2_000_000_000)  # older: the stamp stays
    node.count("answers", 2)
    node.problem("t = 3.000 s: something")
    node.publish_diagnostics()
    status = sent[-1].status[0]
    assert (sent[-1].header.stamp.sec, sent[-1].header.stamp.nanosec) == (3, 0)
    assert status.level == status.WARN and status.message == "t = 3.000 s: something"
    assert status.name == "small_node: a node for the test" and status.hardware_id == "jvrc1"
    assert {kv.key: kv.value for kv in status.values}["answers"] == "2"
    node.ok()
    node.publish_diagnostics()
    assert sent[-1].status[0].level == status.OK and sent[-1].status[0].message == "ok"
    assert node.close() == "small_node stopped at t = 3.000 s after 2 answers"
    node.destroy_node()
