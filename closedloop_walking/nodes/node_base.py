"""The base of the controller nodes: parameters, diagnostics, warnings, shutdown.

:class:`ControllerNode` gives every node the same four things, so that a node's own module
says only what it computes:

* **Parameters.** The node's own are declared from :attr:`ControllerNode.PARAMETERS` (name →
  :class:`Param`: default, description, bounds or choices), each with a read-only
  ``ParameterDescriptor`` carrying its description and, for bounded numbers, its range; the
  rest of the node's parameters is the robot's file (``--ros-args --params-file
  config/robots/<robot>.yaml``), validated into a
  :class:`~closedloop_walking.core.config.RobotConfig` and made read-only too. A wrong type,
  a value out of range or not among the choices is a
  :class:`~closedloop_walking.core.config.ConfigError` naming the key and the file; the
  process then ends with one line and exit code 1 (:func:`main`).
* **Diagnostics.** ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) every
  ``diagnostics_period_s`` of the steady clock: the node's :attr:`counters`, its
  :meth:`diagnostic_values` and the last problem; WARN while the latest piece of work had a
  problem (:meth:`problem`), OK once one went well (:meth:`ok`). Stamped in the time of the
  node's inputs — the newest stamp it worked on (:meth:`saw`): sim time in simulation, the
  driver's clock on a robot — so a node needs no ``/clock`` subscription to report in sim
  time; with ``use_sim_time`` the node's clock if that is later, and nothing is published
  before sim time has started (no ``/clock`` and no input yet: time 0).
* **Warnings**, throttled to one per :data:`WARNING_THROTTLE_S` per call site
  (:meth:`problem`, :meth:`warn`).
* **Clean shutdown.** :meth:`close` gives the line logged when the process stops (Ctrl-C,
  SIGTERM: exit code 0; :mod:`~closedloop_walking.nodes.process`).
* **Lean endpoints** (:class:`~closedloop_walking.nodes.executor.LeanEndpoints`), served by
  the :class:`~closedloop_walking.nodes.executor.LeanExecutor`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import ClassVar

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException

from closedloop_walking.core.config import ConfigError, RobotConfig
from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.nodes import messages as m
from closedloop_walking.nodes.executor import LeanEndpoints
from closedloop_walking.nodes.process import node_main

WARNING_THROTTLE_S = 1.0
"""Shortest wall time between two warnings of one call site [s]."""


@dataclass(frozen=True)
class Param:
    """One parameter of a node: its default (whose type is the parameter's: an integer is
    taken for a float), what it means, and the values it may take — ``low`` and ``high``
    (inclusive; ``low_exclusive``: strictly above ``low``) for a number, ``choices`` for a
    string. A float must be finite unless ``high`` is ``inf``."""

    default: bool | int | float | str
    description: str
    low: float | None = None
    high: float | None = None
    low_exclusive: bool = False
    choices: tuple[str, ...] = ()

    def checked(self, name: str, value: object) -> bool | int | float | str:
        """``value`` with the default's type, or the ConfigError of the key ``name``."""
        kind = type(self.default)
        if kind is float and type(value) is int:
            value = float(value)
        if type(value) is not kind:
            raise ConfigError(name, f"expected a {kind.__name__}, got {value!r}")
        if self.choices and value not in self.choices:
            raise ConfigError(name, f"expected one of {', '.join(self.choices)}, got {value!r}")
        if kind is float and math.isnan(value):
            raise ConfigError(name, f"must be a number, got {value}")
        if kind is float and math.isinf(value) and not (value > 0 and self.high == math.inf):
            raise ConfigError(name, f"must be finite, got {value}")
        low, high = self.low, self.high
        if low is not None and (value <= low if self.low_exclusive else value < low):
            relation = ">" if self.low_exclusive else ">="
            raise ConfigError(name, f"must be {relation} {low:g}, got {value}")
        if high is not None and value > high:
            raise ConfigError(name, f"must be <= {high:g}, got {value}")
        return value

    def descriptor(self) -> ParameterDescriptor:
        """Read-only, with the description, the bounds in words and, for a number bounded
        on both sides (inclusively), its ROS range."""
        bounds = []
        if self.low is not None:
            bounds.append(f"{'>' if self.low_exclusive else '>='} {self.low:g}")
        if self.high is not None and self.high != math.inf:
            bounds.append(f"<= {self.high:g}")
        if self.choices:
            bounds.append("one of " + ", ".join(self.choices))
        text = self.description + (f" ({', '.join(bounds)})" if bounds else "")
        descriptor = ParameterDescriptor(description=text, read_only=True)
        ranged = self.low is not None and self.high is not None and not self.low_exclusive
        finite = ranged and math.isfinite(self.low) and math.isfinite(self.high)
        if finite and type(self.default) is float:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(self.low), to_value=float(self.high), step=0.0)
            ]
        elif finite and type(self.default) is int:
            descriptor.integer_range = [
                IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)
            ]
        return descriptor


def checked_values(parameters: Mapping[str, Param], values: Mapping[str, object]) -> dict:
    """Each parameter's value in ``values``, checked (:meth:`Param.checked`)."""
    return {name: param.checked(name, values[name]) for name, param in parameters.items()}


POSITIVE_S = {"low": 0.0, "low_exclusive": True}
"""Bounds of a period or timeout (keyword arguments of :class:`Param`): > 0 [s]."""
BASE_PARAMETERS: dict[str, Param] = {
    "diagnostics_period_s": Param(1.0, "steady-clock period of /diagnostics [s]", **POSITIVE_S),
}
"""The parameters every controller node has."""
FATAL = (ConfigError, ParameterException, InvalidInputError)
"""Errors that end a node while it is built with one line and exit code 1 (bad input)."""


class ControllerNode(LeanEndpoints):
    """A node of the graph (module docstring). Subclasses give :attr:`NAME`, :attr:`TITLE`
    and :attr:`PARAMETERS`; after ``super().__init__`` the node has :attr:`robot` (the
    robot's configuration), :attr:`values` (its own parameters, checked), :attr:`counters`
    and ``/diagnostics``. ``source_name`` names the parameter file(s) in configuration
    errors; other keyword arguments go to :class:`rclpy.node.Node`."""

    NAME: ClassVar[str] = "controller_node"
    TITLE: ClassVar[str] = "controller node"
    PARAMETERS: ClassVar[dict[str, Param]] = {}

    def __init__(self, source_name: str = "", **kwargs) -> None:
        super().__init__(self.NAME, automatically_declare_parameters_from_overrides=True, **kwargs)
        self.source_name = source_name or self.get_fully_qualified_name()
        self.counters: dict[str, int] = {}
        self.last_problem = ""
        self._problem_now = False
        self.latest_stamp_ns: int | None = None
        with self.starting():
            self.robot, self.values = self._read_parameters()
        self.diagnostics_pub = self.create_publisher(
            DiagnosticArray, m.DIAGNOSTICS_TOPIC, m.OUTPUT_QOS
        )
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(
            self.values["diagnostics_period_s"], self.publish_diagnostics, clock=self.steady_clock
        )

    @classmethod
    def parameters(cls) -> dict[str, Param]:
        """Every parameter of the node's own: the base's and its class's."""
        return {**BASE_PARAMETERS, **cls.PARAMETERS}

    # ------------------------------------------------------------------ parameters
    @contextmanager
    def starting(self) -> Iterator[None]:
        """Around the building of the node: on an error the node is destroyed and the error
        raised again, a ConfigError attributed to the parameter file."""
        try:
            yield
        except (ConfigError, InvalidInputError) as error:
            self.destroy_node()
            if isinstance(error, ConfigError) and not error.source:
                raise error.in_file(self.source_name) from None
            raise

    def _read_parameters(self) -> tuple[RobotConfig, dict[str, object]]:
        """The robot's configuration and the node's own values; every parameter becomes
        read-only and described."""
        own = self.parameters()
        for name, param in own.items():
            if not self.has_parameter(name):
                self.declare_parameter(name, param.default)
        flat = {name: p.value for name, p in self.get_parameters_by_prefix("").items()}
        robot = m.robot_config_from_parameters(flat, self.source_name, own)
        values = checked_values(own, flat)
        self._describe(own, flat)
        return robot, values

    def _describe(self, own: Mapping[str, Param], flat: Mapping[str, object]) -> None:
        for name, parameter in self.get_parameters_by_prefix("").items():
            if name in m.NODE_PARAMETERS or name.startswith("qos_overrides."):
                continue
            if name in own:
                descriptor = own[name].descriptor()
            else:
                descriptor = ParameterDescriptor(
                    description=f"robot configuration {name}, read at start", read_only=True
                )
            descriptor.type = parameter.type_.value
            self.set_descriptor(name, descriptor)

    # ------------------------------------------------------------------ problems
    def saw(self, stamp_ns: int) -> None:
        """The node worked on an input stamped ``stamp_ns`` [ns] (its diagnostics' time)."""
        if self.latest_stamp_ns is None or stamp_ns > self.latest_stamp_ns:
            self.latest_stamp_ns = stamp_ns

    def ok(self) -> None:
        """The latest piece of work had no problem (``/diagnostics`` OK)."""
        self._problem_now = False

    def problem(self, text: str) -> None:
        """A problem with the latest piece of work: WARN on ``/diagnostics`` until
        :meth:`ok`, and a throttled warning."""
        self.last_problem = text
        self._problem_now = True
        self.warn(text)

    def warn(self, text: str) -> None:
        """A warning, at most one per :data:`WARNING_THROTTLE_S` from this call site."""
        self.get_logger().warning(text, throttle_duration_sec=WARNING_THROTTLE_S)

    def count(self, counter: str, by: int = 1) -> None:
        self.counters[counter] = self.counters.get(counter, 0) + by

    # ------------------------------------------------------------------ diagnostics
    def diagnostic_values(self) -> dict[str, object]:
        """What the node adds to its counters on ``/diagnostics``."""
        return {}

    def publish_diagnostics(self) -> None:
        values = {**self.counters, **self.diagnostic_values(), "last_problem": self.last_problem}
        problem = self.last_problem if self._problem_now else None
        stamp_ns = self.stamp_ns()
        if stamp_ns == 0 and self.get_parameter("use_sim_time").value:
            return  # sim time has not started
        self.diagnostics_pub.publish(
            m.diagnostics_to_msg(
                f"{self.NAME}: {self.TITLE}", problem, self.robot.name, values, stamp_ns
            )
        )

    def stamp_ns(self) -> int:
        """The node's time [ns] (module docstring: diagnostics)."""
        stamp = self.latest_stamp_ns or 0
        if self.get_parameter("use_sim_time").value:
            stamp = max(stamp, self.get_clock().now().nanoseconds)
        return stamp

    # ------------------------------------------------------------------ shutdown
    def stopped_line(self, what: str) -> str:
        """``<name> stopped at t = <newest stamp> s after <what>``."""
        last = self.latest_stamp_ns
        when = "-" if last is None else f"{last / 1e9:.3f}"
        return f"{self.NAME} stopped at t = {when} s after {what}"

    def close(self) -> str:
        """The line logged when the node stops."""
        counts = ", ".join(f"{n} {key}" for key, n in self.counters.items())
        return self.stopped_line(counts or "nothing")

    @classmethod
    def main(cls, args: list[str] | None = None) -> int:
        """The node's process: 0 after Ctrl-C or SIGTERM, 1 on bad parameters."""
        return node_main(cls.NAME, lambda source: cls(source_name=source), FATAL, args,
                         on_exit=cls.close)  # fmt: skip


def run(cls: type[ControllerNode]) -> None:
    """``sys.exit`` with the exit code of the node class's process (a module's
    ``if __name__ == "__main__"``)."""
    sys.exit(cls.main())
