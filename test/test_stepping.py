"""The free-running bridge's clock (sim_bridge/stepping.py), without DDS: a fake node and
a fake wall clock. Each timer call steps the ticks sim time owes the wall clock; a call a
little early or late steps the tick nearest its time, never none then two; ticks are on
time when their command came before the step past them."""

from types import SimpleNamespace

import pytest

from sim_bridge import stepping

PERIOD_NS = 5_000_000


class FakeNode:
    def __init__(self):
        self.sim = SimpleNamespace(time_ns=0, control_period_ns=PERIOD_NS)
        self.counters = {"overruns": 0}
        self.steps = 0

    def create_timer(self, period_s, callback, clock=None):
        return SimpleNamespace(period_s=period_s, callback=callback)

    def started(self):
        return True

    def advance(self):
        self.sim.time_ns += PERIOD_NS
        self.steps += 1


@pytest.fixture
def wall(monkeypatch):
    now = {"ns": 1_000_000_000}
    monkeypatch.setattr(stepping.time, "monotonic_ns", lambda: now["ns"])
    return now


def test_one_tick_per_call_whatever_the_timer_jitter(wall):
    node = FakeNode()
    free = stepping.FreeRunningStepping(node, real_time_factor=0.1, wait_for_start=False)
    wall_period_ns = PERIOD_NS * 10  # 0.1x: 50 ms of wall time per 5 ms tick
    free._on_timer()  # the anchor: no tick owed yet
    assert node.steps == 0
    jitter_ns = [-3_000_000, 4_000_000, -1_000_000, 0, 2_000_000, -4_000_000]
    for k, jitter in enumerate(jitter_ns, start=1):
        wall["ns"] = 1_000_000_000 + k * wall_period_ns + jitter
        before = node.steps
        free._on_timer()
        assert node.steps - before == 1, (k, jitter)
    assert node.counters["overruns"] == 0


def test_a_late_timer_catches_up_and_a_stall_counts_an_overrun(wall):
    node = FakeNode()
    free = stepping.FreeRunningStepping(node, real_time_factor=1.0, wait_for_start=False)
    free._on_timer()
    wall["ns"] += 3 * PERIOD_NS  # three periods late: the three ticks owed
    free._on_timer()
    assert node.steps == 3 and node.counters["overruns"] == 0
    wall["ns"] += 50 * PERIOD_NS  # stalled: at most MAX_CATCH_UP_TICKS, then from now on
    free._on_timer()
    assert node.steps == 3 + stepping.MAX_CATCH_UP_TICKS
    assert node.counters["overruns"] == 1
    wall["ns"] += PERIOD_NS
    free._on_timer()
    assert node.steps == 4 + stepping.MAX_CATCH_UP_TICKS


def test_a_tick_is_on_time_when_its_command_came_before_the_step_past_it(wall):
    node = FakeNode()
    free = stepping.FreeRunningStepping(node, real_time_factor=1.0, wait_for_start=False)
    free._on_timer()
    free.published(0)
    wall["ns"] += 2_000_000
    free.command(0)  # tick 0 answered 2 ms after it went out
    wall["ns"] += 3_000_000
    free._on_timer()  # past tick 0: on time
    free.published(PERIOD_NS)
    wall["ns"] += PERIOD_NS
    free._on_timer()  # past tick 1, unanswered: late
    assert (free.on_time, free.late) == (1, 1)
    assert list(free.latencies_ms) == [pytest.approx(2.0)]
