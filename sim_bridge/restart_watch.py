"""When a lockstep bridge sends the tick it waits on again: a reader that (re)subscribed.

In lockstep the bridge publishes the observation of tick t_k once and waits for the answer.
A controller that restarts meanwhile (killed, respawned) subscribes after t_k went out: it
never receives t_k, and the bridge would wait for ever (or, on its timeout, advance on the
held command while the new controller starts, which made the robot fall). So when the
number of matched readers of ``/joint_states`` grows while the bridge still waits on the
same tick, it sends that tick again after a margin (discovery of the new reader's side). A
reader that joins a healthy run never triggers it: the tick advances within milliseconds.
The readers that had the tick already drop the copy (they take each stamp once,
:class:`~closedloop_walking.nodes.tick_assembly.TickAssembler`); a recorder keeps it.
No rclpy here: the node feeds it counts and times.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ReturningReader:
    """``margin_s`` [s]: wall time between the new reader seen and the copy sent."""

    margin_s: float
    readers: int | None = None  # at the last update (None: none yet, the first is the base)
    appeared: tuple[float, int] | None = None  # (wall time [s], tick [ns]) of a new reader

    def update(self, now_s: float, readers: int, tick_ns: int) -> bool:
        """Whether the tick ``tick_ns`` waited on is to be sent again now, given the number
        of matched readers at wall time ``now_s`` [s]; the first call sets the baseline."""
        if self.readers is not None and readers > self.readers:
            self.appeared = (now_s, tick_ns)
        self.readers = readers
        if self.appeared is None:
            return False
        seen_s, seen_tick_ns = self.appeared
        if tick_ns != seen_tick_ns:  # the graph moved on: the new reader got a later tick
            self.appeared = None
            return False
        if now_s - seen_s < self.margin_s:
            return False
        self.appeared = None
        return True
