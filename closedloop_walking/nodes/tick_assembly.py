"""One control tick's sensor messages, matched by stamp (``walking_controller_node``).

A robot driver (or ``sim_bridge_node``) publishes each tick's readings on separate topics,
all stamped t_k, ``/joint_states`` last; DDS delivers each topic in order, but not the topics
in order with each other. :class:`TickAssembler` keeps the readings by stream and stamp and
hands out a tick once its set is complete, as the core's
:class:`~closedloop_walking.core.robot_io.SensorReadings` that
:class:`~closedloop_walking.core.sensor_map.SensorMap` turns into the controller's sample,
exactly as the in-process loop does with the simulator's readings.
"""

from __future__ import annotations

from closedloop_walking.core.footsteps import Foot
from closedloop_walking.core.force_control import SoleWrench
from closedloop_walking.core.robot_io import SensorReadings

BAD = object()
"""Marks a sensor message of a tick that could not be read."""
STREAMS = ("joints", Foot.LEFT, Foot.RIGHT, "imu")
"""What a tick needs: the joint readings, each sole's wrench, the IMU."""


class TickAssembler:
    """Sensor messages by stamp → complete ticks.

    :meth:`add` stores a reading (or :data:`BAD`) under its stamp and stream (one of
    :data:`STREAMS`: a :class:`~closedloop_walking.core.robot_io.JointReadings`, a
    :class:`~closedloop_walking.core.force_control.SoleWrench` per foot, an
    :class:`~closedloop_walking.core.robot_io.ImuReading`); :meth:`pop_ready` returns the
    newest tick whose readings are all there, and forgets everything up to it, counting the
    older joint states it skips (gaps). A reading stamped at or before the last tick handed
    out is dropped and counted (:attr:`repeated`): a driver that sends the tick it waits on
    again (``sim_bridge_node``, for a controller that restarted) must not make the others
    run that tick twice. Memory stays bounded: at most :attr:`KEPT` stamps per stream.
    """

    KEPT = 50

    def __init__(self) -> None:
        self.streams: dict[str | Foot, dict[int, object]] = {name: {} for name in STREAMS}
        self.last_stamp_ns: int | None = None
        self.repeated = 0

    def add(self, stream: str | Foot, stamp_ns: int, value: object) -> None:
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            self.repeated += 1
            return
        kept = self.streams[stream]
        kept[stamp_ns] = value
        if len(kept) > self.KEPT:
            del kept[min(kept)]

    def pop_ready(self) -> tuple[int, SensorReadings | None, int] | None:
        """``(stamp, readings or None if one of its messages was BAD, skipped ticks)`` of the
        newest complete tick, or None."""
        s = self.streams
        ready = [t for t in s["joints"] if all(t in s[name] for name in STREAMS)]
        if not ready:
            return None
        stamp = max(ready)
        values = {name: s[name][stamp] for name in STREAMS}
        skipped = sum(1 for t in s["joints"] if t < stamp)
        self.last_stamp_ns = stamp
        for kept in s.values():
            for t in [t for t in kept if t <= stamp]:
                del kept[t]
        if any(value is BAD for value in values.values()):
            return stamp, None, skipped
        wrenches: dict[Foot, SoleWrench] = {foot: values[foot] for foot in Foot}
        return stamp, SensorReadings(stamp, values["joints"], wrenches, values["imu"]), skipped
