"""When ``sim_bridge_node`` steps the simulation: lockstep or free running, two strategies.

* :class:`LockstepStepping`: after publishing tick t_k the bridge does not step until a valid
  command *answers* t_k (stamped t_k or later, or unstamped); each answer advances exactly
  one control period, in its callback, so the controller sets the pace. With no answer
  within ``command_timeout_s`` of wall time the last command is held and the bridge advances
  anyway (``timeouts``), and again every ``command_timeout_s``.
* :class:`FreeRunningStepping`: as a robot driver does, a wall-clock timer steps every
  δ / ``real_time_factor`` with the newest valid command, catching up the ticks sim time owes
  the wall clock (at most :data:`MAX_CATCH_UP_TICKS` at once; further behind it counts an
  ``overrun`` and runs on from there). It never waits for a command; it measures, per tick,
  whether the command answering it came before the step past it (*on time*) and the wall
  time from publishing a tick's sensors to receiving the command stamped with it (the
  sensor-to-command latency). With ``wait_for_release`` the clock starts once tick 0 has
  been answered (the controller's start), as in lockstep.

Both take the node (:class:`~sim_bridge.sim_bridge_node.SimBridgeNode`), whose
``advance()`` steps one control period and publishes the tick.
"""

from __future__ import annotations

import json
import time
from collections import deque
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType

MAX_CATCH_UP_TICKS = 10
"""Free running: most ticks stepped in one timer callback to catch up with the wall clock."""
LATENCY_SAMPLES = 100_000
"""Free running: sensor-to-command latencies kept (over 8 min at 200 Hz)."""
PUBLISHED_KEPT = 200
"""Free running: ticks whose publication time is kept for the latency (1 s at 200 Hz)."""


class LockstepStepping:
    """Step on each answering command; hold and advance after ``command_timeout_s``."""

    name = "lockstep"

    def __init__(self, node, command_timeout_s: float) -> None:
        self.node = node
        self.timeout_s = command_timeout_s
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(command_timeout_s, self._on_timeout, clock=steady)

    def describe(self) -> str:
        return f"lockstep (command timeout {self.timeout_s:g} s)"

    def published(self, stamp_ns: int) -> None:
        """Tick ``stamp_ns`` went out: the timeout runs from now."""
        self._timer.reset()

    def command(self, stamp_ns: int) -> None:
        """A valid command stamped ``stamp_ns`` came (after tick 0 went out)."""
        node = self.node
        if stamp_ns == 0 or stamp_ns >= node.sim.time_ns:
            node.advance()
        else:
            node.counters["late_commands"] += 1

    def _on_timeout(self) -> None:
        node = self.node
        if not node.started():
            return  # tick 0 not out yet: there is nothing to answer
        if node.held:
            return  # a known restart (``/sim/hold``): sim time waits for it
        node.counters["timeouts"] += 1
        node.note_problem(
            f"no command for t = {node.sim.time_ns / 1e9:.3f} s within {self.timeout_s:g} s"
        )
        node.warn(
            f"{node.last_problem}: holding the last command and advancing "
            f"({node.counters['timeouts']} timeouts so far)"
        )
        node.advance()
        node.publish_diagnostics()  # every timeout is told at once (bringup fails the run)

    def values(self) -> dict[str, object]:
        return {}

    def close(self, path: str) -> None:
        """Nothing measured to write."""


class FreeRunningStepping:
    """Step on the wall clock with the newest command (module docstring);
    ``real_time_factor`` sim seconds per wall second (0: as fast as possible);
    ``wait_for_start``: the clock starts once tick 0 was answered."""

    name = "free_running"

    def __init__(self, node, real_time_factor: float, wait_for_start: bool) -> None:
        self.node = node
        self.factor = real_time_factor
        period_ns = node.sim.control_period_ns
        wall_period_s = period_ns / 1e9 / real_time_factor if real_time_factor > 0.0 else 0.0
        self._anchor: tuple[int, int] | None = None  # (wall, sim) [ns], at the first call
        self.running = not wait_for_start
        self._published_ns: dict[int, int] = {}  # tick stamp -> wall time published [ns]
        self.answered_ns = -1  # the newest tick a command answered
        self.latencies_ms: deque[float] = deque(maxlen=LATENCY_SAMPLES)
        self.on_time = 0
        self.late = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(wall_period_s, self._on_timer, clock=steady)

    def describe(self) -> str:
        how = f"{self.factor:g}x real time" if self.factor else "no limit"
        return f"free running ({how}{', from the answer to tick 0' if not self.running else ''})"

    def published(self, stamp_ns: int) -> None:
        self._published_ns[stamp_ns] = time.monotonic_ns()
        while len(self._published_ns) > PUBLISHED_KEPT:
            del self._published_ns[min(self._published_ns)]

    def command(self, stamp_ns: int) -> None:
        """The newest valid command is in force (the node took it): measure its latency;
        the first one answering tick 0 starts the clock."""
        sent = self._published_ns.get(stamp_ns)
        if sent is not None and stamp_ns > self.answered_ns:
            self.latencies_ms.append((time.monotonic_ns() - sent) / 1e6)
        self.answered_ns = max(self.answered_ns, stamp_ns)
        if not self.running and self.node.started():
            self.running = True

    def _on_timer(self) -> None:
        """Step the ticks due at ``real_time_factor`` (one with no limit; a tick is due at
        the call nearest its time), at most :data:`MAX_CATCH_UP_TICKS`; further behind, start
        counting from now (no burst)."""
        if not self.running:
            return
        if self.factor == 0.0:
            self._step()
            return
        sim = self.node.sim
        if self._anchor is None:
            self._anchor = (time.monotonic_ns(), sim.time_ns)
        wall_ns, sim_ns = self._anchor
        # a tick is due at the timer call nearest its time: a call a little earlier than the
        # first one (the anchor) was does not skip its tick and burst two at the next call
        half_ns = sim.control_period_ns // 2
        due_ns = sim_ns + (time.monotonic_ns() - wall_ns) * self.factor + half_ns
        for _ in range(MAX_CATCH_UP_TICKS):
            if sim.time_ns + sim.control_period_ns > due_ns:
                return
            self._step()
        self.node.counters["overruns"] += 1
        self._anchor = (time.monotonic_ns(), sim.time_ns)

    def _step(self) -> None:
        """Past the current tick: on time if its command came."""
        if self.answered_ns >= self.node.sim.time_ns:
            self.on_time += 1
        else:
            self.late += 1
        self.node.advance()

    def values(self) -> dict[str, object]:
        """On-time ticks and latency for ``/diagnostics``."""
        ticks = self.on_time + self.late
        latency = np.array(self.latencies_ms)
        return {
            "ticks_on_time": self.on_time,
            "ticks_late": self.late,
            "tick_on_time_ratio": f"{self.on_time / ticks:.5f}" if ticks else "",
            "latency_ms_median": f"{np.median(latency):.3f}" if len(latency) else "",
            "latency_ms_p99": f"{np.percentile(latency, 99):.3f}" if len(latency) else "",
        }

    def close(self, path: str) -> None:
        """Write the measurements to ``path`` (JSON; nothing if empty)."""
        if path:
            record = {"ticks_on_time": self.on_time, "ticks_late": self.late,
                      "latency_ms": list(self.latencies_ms)}  # fmt: skip
            Path(path).write_text(json.dumps(record) + "\n", encoding="utf-8")
