"""When the lockstep bridge sends the tick it waits on again (sim_bridge.restart_watch)."""

from sim_bridge.restart_watch import ReturningReader

TICK = 570_000_000


def test_a_reader_that_comes_back_while_the_tick_waits_gets_it_again_once():
    watch = ReturningReader(margin_s=0.5)
    assert not watch.update(0.0, 2, TICK)  # the controller and the recorder
    assert not watch.update(1.0, 2, TICK)  # the controller killed: its reader lingers
    assert not watch.update(2.0, 3, TICK)  # the restarted one subscribed
    assert not watch.update(2.4, 3, TICK)  # within the margin
    assert watch.update(2.5, 3, TICK)  # sent again
    assert not watch.update(3.5, 3, TICK)  # once
    assert not watch.update(4.0, 2, TICK)  # the killed one's lease ended


def test_a_reader_that_joins_a_running_graph_triggers_nothing():
    watch = ReturningReader(margin_s=0.5)
    watch.update(0.0, 1, TICK)
    assert not watch.update(0.1, 2, TICK)  # a late recorder
    assert not watch.update(0.7, 2, TICK + 5_000_000)  # the tick moved on meanwhile
    assert not watch.update(2.0, 2, TICK + 5_000_000)
