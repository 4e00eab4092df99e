"""One control tick's sensor messages, matched by stamp (``walking_controller_node``).

``sim_bridge_node`` publishes each tick's readings on separate topics, all stamped t_k, and
``/joint_states`` last; DDS delivers each topic in order, but not the topics in order with
each other. :class:`TickAssembler` keeps the readings by stream and stamp and hands out a
tick once its set is complete; :func:`observation_of` turns it into the simulator's
:class:`~sim_bridge.simulator.Observation`, so that the in-process
:class:`~closedloop_walking.humanoid.simulate.SensorMap` converts it for the controller
exactly as in :func:`~closedloop_walking.humanoid.simulate.run_simulation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.footsteps import Foot
from closedloop_walking.nodes import messages as m
from sim_bridge.simulator import BaseState, FootState, ImuReading, Observation

BAD = object()
"""Marks a sensor message of a tick that could not be read."""


@dataclass(frozen=True)
class TickSample:
    """The sensor messages of one tick, read (``odom`` None when not needed or not sent)."""

    stamp_ns: int
    joints: m.JointSample
    wrenches: dict[Foot, m.StampedWrench]
    imu: ImuReading
    odom: BaseState | None


class TickAssembler:
    """Sensor messages by stamp → complete ticks.

    :meth:`add` stores a reading (or :data:`BAD`) under its stamp and stream; :meth:`pop_ready`
    returns the newest tick whose joint states, wrenches and IMU (and odometry, if asked)
    are all there, and forgets everything up to it, counting the older joint states it
    skips (gaps). Memory stays bounded: at most :attr:`KEPT` stamps per stream.
    """

    KEPT = 50

    def __init__(self) -> None:
        self.streams: dict[str, dict[int, object]] = {
            name: {} for name in ("joints", Foot.LEFT, Foot.RIGHT, "imu", "odom")
        }

    def add(self, stream, stamp_ns: int, value: object) -> None:
        kept = self.streams[stream]
        kept[stamp_ns] = value
        if len(kept) > self.KEPT:
            del kept[min(kept)]

    def pop_ready(self, need_odom: bool) -> tuple[int, TickSample | None, int] | None:
        """``(stamp, sample or None if one of its messages was BAD, skipped ticks)`` of the
        newest complete tick, or None."""
        needed = ["joints", Foot.LEFT, Foot.RIGHT, "imu"] + (["odom"] if need_odom else [])
        s = self.streams
        ready = [t for t in s["joints"] if all(t in s[name] for name in needed)]
        if not ready:
            return None
        stamp = max(ready)
        values = {name: s[name][stamp] for name in needed}
        skipped = sum(1 for t in s["joints"] if t < stamp)
        for kept in s.values():
            for t in [t for t in kept if t <= stamp]:
                del kept[t]
        if any(value is BAD for value in values.values()):
            return stamp, None, skipped
        sample = TickSample(
            stamp, values["joints"], {foot: values[foot] for foot in Foot}, values["imu"],
            values.get("odom"),
        )  # fmt: skip
        return stamp, sample, skipped


def observation_of(sample: TickSample, command_rad: np.ndarray) -> Observation:
    """The tick's readings as a simulator :class:`Observation` (for :class:`SensorMap`): what
    the bridge does not publish (sole poses, contact flags) is NaN / False, the base NaN after
    the first tick; ``command_rad``: the command in force (full simulator vector)."""
    nan3 = np.full(3, np.nan)
    feet = [
        FootState(w.force_n, w.torque_nm, nan3, np.full(4, np.nan), False)
        for w in (sample.wrenches[Foot.LEFT], sample.wrenches[Foot.RIGHT])
    ]
    base = sample.odom or BaseState(nan3, np.full(4, np.nan), nan3, nan3)
    j = sample.joints
    return Observation(
        sample.stamp_ns, j.positions_rad, j.velocities_radps, j.efforts_nm,
        np.asarray(command_rad, dtype=float), feet[0], feet[1], sample.imu, base,
    )  # fmt: skip
