"""Push phases over a gait cycle and the bisection (closedloop_walking/push_phases.py), on
cheap stand-ins: a pure function of (phase, impulse) → survived, hand-made single supports,
and the worker-process map of closedloop_walking/parallel.py."""

import math

import pytest

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.footsteps import Foot
from closedloop_walking.parallel import run_tasks
from closedloop_walking.push_phases import (
    PhaseThreshold,
    PushInstant,
    SingleSupport,
    bisect_impulse,
    check_phase,
    gait_cycle,
    phase_fractions,
    phase_time,
    standing_direction_xy,
    swing_foot_at,
    threshold_summary,
    threshold_table,
    walking_direction_xy,
)

# JVRC-1's nominal gait: single supports of 0.7 s, double supports of 0.2 s, from 0.5 s;
# the left foot swings first.
SUPPORTS = [
    SingleSupport(0.5 + 0.9 * i, 1.2 + 0.9 * i, Foot.LEFT if i % 2 == 0 else Foot.RIGHT)
    for i in range(6)
]


def test_phases_are_spread_evenly_over_one_cycle():
    assert phase_fractions(4) == (0.0, 0.25, 0.5, 0.75)
    assert phase_fractions(1) == (0.0,)
    for bad in (0, -2, 1.5, True, "8"):
        with pytest.raises(InvalidInputError, match="phases"):
            phase_fractions(bad)


def test_the_cycle_spans_two_steps_from_the_third_single_support():
    """Middles of the third (2.65 s) and fifth (4.45 s) single supports: 1.8 s, two steps."""
    t0, t1 = gait_cycle(SUPPORTS)
    assert (t0, t1) == pytest.approx((2.65, 4.45))
    starts = [phase_time((t0, t1), p) for p in phase_fractions(8)]
    assert starts == pytest.approx([2.65 + 0.225 * k for k in range(8)], abs=5e-4)
    assert all(abs(1e3 * t - round(1e3 * t)) < 1e-9 for t in starts)  # whole milliseconds
    assert phase_time((t0, t1), 0.5) == pytest.approx(3.55)  # the next single support's middle
    with pytest.raises(InvalidInputError, match="fewer than the 5"):
        gait_cycle(SUPPORTS[:4])
    for bad in (-0.1, 1.0):
        with pytest.raises(InvalidInputError, match="phase"):
            phase_time((t0, t1), bad)
        with pytest.raises(InvalidInputError, match="phase"):
            check_phase(bad)


def test_the_swing_foot_is_the_one_in_the_air_or_next_to_lift_off():
    assert swing_foot_at(SUPPORTS, 2.65) is Foot.LEFT  # in the third single support
    assert swing_foot_at(SUPPORTS, 3.1) is Foot.RIGHT  # double support before the fourth
    assert swing_foot_at(SUPPORTS, 3.3) is Foot.RIGHT
    with pytest.raises(InvalidInputError, match="no single support"):
        swing_foot_at(SUPPORTS, 10.0)


def test_push_directions():
    assert walking_direction_xy("lateral-swing", Foot.LEFT) == (0.0, 1.0)
    assert walking_direction_xy("lateral-swing", Foot.RIGHT) == (0.0, -1.0)
    assert walking_direction_xy("lateral-stance", Foot.LEFT) == (0.0, -1.0)
    assert walking_direction_xy("forward", Foot.RIGHT) == (1.0, 0.0)
    expected = {"forward": (1, 0), "backward": (-1, 0), "left": (0, 1), "right": (0, -1)}
    for name, xy in expected.items():
        assert standing_direction_xy(name) == xy
    with pytest.raises(InvalidInputError, match="walking"):
        walking_direction_xy("left", Foot.LEFT)
    with pytest.raises(InvalidInputError, match="standing"):
        standing_direction_xy("lateral-swing")


def test_bisection_brackets_the_threshold_of_a_monotone_test():
    threshold, upper, iterations = 17.3, 60.0, 10
    result = bisect_impulse(lambda j: j <= threshold, upper, iterations)
    assert result.survived_ns <= threshold < result.failed_ns
    assert result.failed_ns - result.survived_ns == pytest.approx(upper / 2**iterations)
    assert len(result.trials) == iterations + 2  # unpushed, upper bound, the halvings
    assert all(ok == (j <= threshold) for j, ok in result.trials)


def test_bisection_edge_cases():
    never = bisect_impulse(lambda j: False, 60.0, 5)
    assert (never.survived_ns, never.failed_ns, len(never.trials)) == (0.0, 0.0, 1)
    always = bisect_impulse(lambda j: True, 60.0, 5)
    assert (always.survived_ns, always.failed_ns, len(always.trials)) == (60.0, None, 2)
    with pytest.raises(InvalidInputError, match="max_impulse_ns"):
        bisect_impulse(lambda j: True, 0.0, 5)


def _with_an_island(impulse: float) -> bool:
    """A stand-in that falls from 12 N s on, except that 28-32 N s survive (as the humanoid:
    12-17.5 N s fell and 20 N s survived at one instant)."""
    return impulse <= 12.0 or 28.0 <= impulse <= 32.0


def test_a_scan_from_below_finds_the_first_failure_where_bisection_finds_the_island():
    """From [0, 60] the bisection tries 60 (falls), then 30 (survives, in the island) and
    ends near 32; scanning 5, 10, 15 brackets the first failure, [10, 15], and ends at 12."""
    blind = bisect_impulse(_with_an_island, 60.0, 6)
    assert 31.0 < blind.survived_ns <= 32.0
    # its trials cannot show it: every survived one lies below every failed one
    assert max(j for j, ok in blind.trials if ok) < min(j for j, ok in blind.trials if not ok)
    scanned = bisect_impulse(_with_an_island, 60.0, 6, scan_step_ns=5.0)
    assert [j for j, _ in scanned.trials[:4]] == [0.0, 5.0, 10.0, 15.0]
    assert 12.0 - 5.0 / 2**6 <= scanned.survived_ns <= 12.0 < scanned.failed_ns
    assert len(scanned.trials) == 4 + 6
    # the scan stops at the upper bound: 60 is tried once, and survived it is the result
    capped = bisect_impulse(lambda j: j <= 100.0, 12.0, 3, scan_step_ns=5.0)
    assert [j for j, _ in capped.trials] == [0.0, 5.0, 10.0, 12.0]
    assert (capped.survived_ns, capped.failed_ns) == (12.0, None)
    above = bisect_impulse(lambda j: j <= 11.0, 12.0, 2, scan_step_ns=5.0)
    assert [j for j, _ in above.trials] == [0.0, 5.0, 10.0, 12.0, 11.0, 11.5]
    with pytest.raises(InvalidInputError, match="scan_step_ns"):
        bisect_impulse(lambda j: True, 60.0, 5, scan_step_ns=0.0)


def _threshold_of_phase(phase: float) -> float:
    """A stand-in robot: survives up to 20 + 8 cos(2π φ) N s at phase φ."""
    return 20.0 + 8.0 * math.cos(2.0 * math.pi * phase)


def test_a_sweep_over_phases_finds_each_phase_threshold_and_their_median_and_minimum():
    """Eight phases of the stand-in: thresholds 28, 25.66, 20, 14.34, 12, 14.34, 20, 25.66
    N s; median 20, minimum 12 (at φ = 0.5), each found to the bisection's resolution."""
    upper, iterations = 60.0, 12
    resolution = upper / 2**iterations
    thresholds = [
        PhaseThreshold(
            PushInstant(phase, phase_time(gait_cycle(SUPPORTS), phase), (0.0, 1.0)),
            bisect_impulse(lambda j, p=phase: j <= _threshold_of_phase(p), upper, iterations),
        )
        for phase in reversed(phase_fractions(8))  # any order: the summary sorts by time
    ]
    summary = threshold_summary(thresholds)
    assert set(summary) == {"median_Ns", "min_Ns", "per_phase"}
    assert [p["phase"] for p in summary["per_phase"]] == list(phase_fractions(8))
    for row in summary["per_phase"]:
        exact = _threshold_of_phase(row["phase"])
        assert exact - resolution <= row["impulse_Ns"] <= exact
        assert row["failed_Ns"] == pytest.approx(row["impulse_Ns"] + resolution)
        assert row["trials"][0] == {"impulse_Ns": 0.0, "survived": True}
    assert summary["median_Ns"] == pytest.approx(20.0, abs=resolution)
    assert summary["min_Ns"] == pytest.approx(12.0, abs=resolution)
    assert summary["per_phase"][4]["impulse_Ns"] == summary["min_Ns"]


def test_the_table_is_per_direction_then_scheme_and_empty_for_a_scheme_that_fell():
    def threshold(survived):
        instant = PushInstant(0.0, 1.0, (1.0, 0.0))
        return PhaseThreshold(instant, bisect_impulse(lambda j: j <= survived, 8, 3))

    entries = [("a", "forward", threshold(5.0)), ("a", "forward", threshold(3.0)),
               ("a", "lateral-swing", threshold(2.0))]  # fmt: skip
    table = threshold_table(entries, ("a", "b"), ("forward", "lateral-swing"))
    assert list(table) == ["forward", "lateral-swing"]
    assert (table["forward"]["a"]["median_Ns"], table["forward"]["a"]["min_Ns"]) == (4.0, 3.0)
    assert table["lateral-swing"]["a"]["min_Ns"] == 2.0
    assert table["forward"]["b"] == {"median_Ns": 0.0, "min_Ns": 0.0, "per_phase": []}


def _square(x: int) -> int:
    return x * x


def test_tasks_in_two_processes_come_back_in_task_order():
    seen = []
    results = run_tasks(_square, list(range(7)), jobs=2, report=lambda i, r, n: seen.append(i))
    assert results == [x * x for x in range(7)]
    assert sorted(seen) == list(range(7))
    assert run_tasks(_square, [3], jobs=1) == [9]
    for bad in (0, 1.5, True):
        with pytest.raises(InvalidInputError, match="jobs"):
            run_tasks(_square, [1], jobs=bad)


def test_a_thresholds_progress_line():
    instant = PushInstant(0.25, 3.1, (0.0, 1.0))
    found = PhaseThreshold(instant, bisect_impulse(lambda j: j <= 12.6, 20.0, 2, scan_step_ns=5.0))
    assert found.line() == "φ=0.250 t=3.100 s: survived 12.50 N s (failed 13.75)"
    upright = bisect_impulse(lambda j: True, 8.0, 2)
    standing = PhaseThreshold(PushInstant(None, 2.0, (1.0, 0.0)), upright)
    assert standing.line() == "t=2.000 s: survived 8.00 N s (failed -)"
