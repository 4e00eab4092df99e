"""Swing-foot trajectory: boundary conditions, apex, derivatives against finite differences,
peak speeds against the quintic's closed form, late-touchdown descent, take-off, landing and
apex plateau phases."""

import math

import numpy as np
import pytest

from closedloop_walking.core.errors import InvalidInputError
from closedloop_walking.core.swing import Quintic, SwingTrajectory

START_M = np.array([0.1, 0.096, 0.0])
TARGET_M = np.array([0.4, 0.12, 0.03])  # a step forward onto a 3 cm block
T0_S, T1_S, APEX_H_M = 1.0, 1.7, 0.05


@pytest.fixture
def swing():
    return SwingTrajectory(START_M, 0.1, TARGET_M, -0.2, T0_S, T1_S, APEX_H_M, 0.02)


def _dense(swing, n=7001):
    times = np.linspace(T0_S, T1_S, n)
    return times, [swing.sample(t) for t in times]


def test_boundary_conditions_are_exact(swing):
    for t, position, yaw in ((T0_S, START_M, 0.1), (T1_S, TARGET_M, -0.2)):
        sample = swing.sample(t)
        np.testing.assert_allclose(sample.position_m, position, atol=1e-15)
        np.testing.assert_allclose(sample.velocity_mps, 0.0, atol=1e-14)
        np.testing.assert_allclose(sample.acceleration_mps2, 0.0, atol=1e-12)
        assert sample.yaw_rad == pytest.approx(yaw, abs=1e-15)
        assert abs(sample.yaw_rate_radps) < 1e-14 and abs(sample.yaw_acceleration_radps2) < 1e-12
    before = swing.sample(T0_S - 0.3)
    np.testing.assert_array_equal(before.position_m, START_M)
    np.testing.assert_array_equal(before.velocity_mps, 0.0)


def test_apex_height_is_reached_exactly_at_mid_swing(swing):
    times, samples = _dense(swing)
    heights = np.array([s.position_m[2] for s in samples])
    apex = TARGET_M[2] + APEX_H_M  # above the higher end
    assert heights.max() == pytest.approx(apex, abs=1e-12)
    assert times[heights.argmax()] == pytest.approx(0.5 * (T0_S + T1_S), abs=1e-3)
    mid = swing.sample(0.5 * (T0_S + T1_S))
    assert abs(mid.velocity_mps[2]) < 1e-15 and abs(mid.acceleration_mps2[2]) < 1e-12


def test_velocity_and_acceleration_are_the_derivatives(swing):
    h = 1e-6
    for t in np.linspace(T0_S + 0.01, T1_S - 0.01, 17):
        plus, minus, now = swing.sample(t + h), swing.sample(t - h), swing.sample(t)
        velocity = (plus.position_m - minus.position_m) / (2 * h)
        acceleration = (plus.velocity_mps - minus.velocity_mps) / (2 * h)
        np.testing.assert_allclose(now.velocity_mps, velocity, atol=1e-6)
        # 1e-4: the jerk jumps at the apex, so there the central difference is off by O(h)
        np.testing.assert_allclose(now.acceleration_mps2, acceleration, atol=1e-4)
        assert now.yaw_rate_radps == pytest.approx((plus.yaw_rad - minus.yaw_rad) / (2 * h))


def test_peak_speeds_match_the_quintic(swing):
    """Min-jerk peak speed 1.875 D / T over the whole swing (horizontal) and over each half
    (vertical): both finite, both where the closed form puts them."""
    _times, samples = _dense(swing)
    duration = T1_S - T0_S
    horizontal = max(np.linalg.norm(s.velocity_mps[:2]) for s in samples)
    distance = np.linalg.norm(TARGET_M[:2] - START_M[:2])
    assert horizontal == pytest.approx(1.875 * distance / duration, rel=1e-6)
    rise = TARGET_M[2] + APEX_H_M - START_M[2]
    vertical = max(s.velocity_mps[2] for s in samples)
    assert vertical == pytest.approx(3.75 * rise / duration, rel=1e-6)
    assert min(s.velocity_mps[2] for s in samples) == pytest.approx(-3.75 * APEX_H_M / duration)


@pytest.mark.parametrize("duration_s", [0.3, 0.7])
def test_a_short_swing_rises_at_most_at_the_rise_speed(duration_s):
    """Level swing, apex 8 cm, rise speed at most 0.6 m/s: a 0.3 s swing rises
    0.6 × 0.15 / 1.875 = 4.8 cm and peaks at 0.6 m/s; a 0.7 s one reaches its 8 cm."""
    start, target = np.array([0.0, 0.1, 0.0]), np.array([0.2, 0.1, 0.0])
    swing = SwingTrajectory(start, 0.0, target, 0.0, 0.0, duration_s, 0.08, max_rise_speed_mps=0.6)
    samples = [swing.sample(t) for t in np.linspace(0.0, duration_s, 6001)]
    height = max(s.position_m[2] for s in samples)
    expected = min(0.08, 0.6 * 0.5 * duration_s / 1.875)
    assert height == pytest.approx(expected, abs=1e-12)
    assert expected == pytest.approx(0.048 if duration_s == 0.3 else 0.08)
    peak = max(s.velocity_mps[2] for s in samples)
    assert peak == pytest.approx(3.75 * expected / duration_s, rel=1e-6)
    assert peak <= 0.6 + 1e-9


def test_yaw_turns_along_the_shortest_arc():
    swing = SwingTrajectory(START_M, 3.0, TARGET_M, -3.0, T0_S, T1_S, APEX_H_M)
    change = 2 * math.pi - 6.0
    assert swing.sample(T1_S).yaw_rad == pytest.approx(3.0 + change)
    assert swing.sample(0.5 * (T0_S + T1_S)).yaw_rad == pytest.approx(3.0 + 0.5 * change)


def test_late_touchdown_keeps_descending(swing):
    late = swing.sample(T1_S + 0.25)
    np.testing.assert_allclose(late.position_m, TARGET_M - [0.0, 0.0, 0.02 * 0.25])
    np.testing.assert_allclose(late.velocity_mps, [0.0, 0.0, -0.02])


def test_quintic_meets_its_boundary_conditions():
    start, end = ([0.1, -2.0], [0.5, 1.0], [3.0, 0.0]), ([0.4, 1.0], [-0.2, 0.0], [1.0, -4.0])
    quintic = Quintic.between(1.0, 1.6, start, end)
    for t, expected in ((1.0, start), (1.6, end)):
        for value, wanted in zip(quintic.sample(t), expected, strict=True):
            np.testing.assert_allclose(value, wanted, atol=1e-12)
    rest = Quintic.between(0.0, 1.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    for tau in np.linspace(0, 1, 11):  # from rest to rest: the minimum-jerk polynomial
        p, v, a = (x[0] for x in rest.sample(tau))
        assert p == pytest.approx(10 * tau**3 - 15 * tau**4 + 6 * tau**5, abs=1e-14)
        assert v == pytest.approx(30 * tau**2 - 60 * tau**3 + 30 * tau**4, abs=1e-12)
        assert a == pytest.approx(60 * tau - 180 * tau**2 + 120 * tau**3, abs=1e-12)


def test_retargeting_mid_swing_is_smooth_and_lands_on_the_new_target(swing):
    t_r = 1.25  # before the apex
    new_target = TARGET_M + [0.05, -0.03, 0.0]
    moved = swing.retargeted(t_r, new_target, 0.0, 1.8)
    before, after = swing.sample(t_r), moved.sample(t_r)
    np.testing.assert_allclose(after.position_m, before.position_m, atol=1e-12)
    np.testing.assert_allclose(after.velocity_mps, before.velocity_mps, atol=1e-12)
    np.testing.assert_allclose(after.acceleration_mps2, before.acceleration_mps2, atol=1e-9)
    assert after.yaw_rate_radps == pytest.approx(before.yaw_rate_radps, abs=1e-12)
    landing = moved.sample(1.8)
    np.testing.assert_allclose(landing.position_m, new_target, atol=1e-12)
    np.testing.assert_allclose(landing.velocity_mps, 0.0, atol=1e-12)
    assert landing.yaw_rad == pytest.approx(0.0, abs=1e-12)
    heights = [moved.sample(t).position_m[2] for t in np.linspace(t_r, 1.8, 2001)]
    # the new rise starts with the old upward speed: it may overshoot the apex a little
    assert max(heights) == pytest.approx(moved.apex_m, abs=5e-4)
    late = swing.retargeted(1.6, TARGET_M, -0.2, 1.7)  # past the apex: straight down
    np.testing.assert_allclose(late.sample(1.7).position_m, TARGET_M, atol=1e-12)


TAKEOFF_S, LANDING_S, PLATEAU_S = 0.1, 0.2, 0.14


@pytest.fixture
def phased():
    return SwingTrajectory(
        START_M, 0.1, TARGET_M, -0.2, T0_S, T1_S, APEX_H_M, 0.02, TAKEOFF_S, LANDING_S, PLATEAU_S
    )


def test_the_sole_lifts_before_it_moves_and_lands_from_above(phased):
    """Horizontal position and yaw held during the take-off, at the target from t_1 − T_l;
    the apex held over the plateau; the boundary conditions still exact."""
    for t in np.linspace(T0_S, T0_S + TAKEOFF_S, 11):
        sample = phased.sample(t)
        np.testing.assert_allclose(sample.position_m[:2], START_M[:2], atol=1e-15)
        assert sample.yaw_rad == pytest.approx(0.1, abs=1e-15)
    for t in np.linspace(T1_S - LANDING_S, T1_S, 11):
        sample = phased.sample(t)
        np.testing.assert_allclose(sample.position_m[:2], TARGET_M[:2], atol=1e-12)
        np.testing.assert_allclose(sample.velocity_mps[:2], 0.0, atol=1e-10)
        assert sample.yaw_rad == pytest.approx(-0.2, abs=1e-12)
    rise_s = 0.5 * (T1_S - T0_S - PLATEAU_S)
    assert phased.apex_s == pytest.approx(T1_S - rise_s)
    for t in np.linspace(T0_S + rise_s, phased.apex_s, 11):
        assert phased.sample(t).position_m[2] == pytest.approx(phased.apex_m, abs=1e-12)
    landing = phased.sample(T1_S)
    np.testing.assert_allclose(landing.position_m, TARGET_M, atol=1e-12)
    np.testing.assert_allclose(landing.velocity_mps, 0.0, atol=1e-12)
    # at the start of the landing the sole is still above its target by most of the apex
    start_of_landing = phased.sample(T1_S - LANDING_S).position_m[2] - TARGET_M[2]
    tau = (rise_s - LANDING_S) / rise_s  # the fall's quintic at the start of the landing
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    assert start_of_landing == pytest.approx(APEX_H_M * (1 - s), abs=1e-12)


def test_phased_speeds_and_derivatives(phased):
    h = 1e-6
    for t in np.linspace(T0_S + 0.01, T1_S - 0.01, 23):
        plus, minus, now = phased.sample(t + h), phased.sample(t - h), phased.sample(t)
        velocity = (plus.position_m - minus.position_m) / (2 * h)
        np.testing.assert_allclose(now.velocity_mps, velocity, atol=1e-6)
    _, samples = _dense(phased)
    horizontal = max(np.linalg.norm(s.velocity_mps[:2]) for s in samples)
    distance = np.linalg.norm(TARGET_M[:2] - START_M[:2])
    moving_s = T1_S - T0_S - TAKEOFF_S - LANDING_S
    assert horizontal == pytest.approx(1.875 * distance / moving_s, rel=1e-6)


def test_descending_through_the_target_height_keeps_the_velocity_continuous():
    through = SwingTrajectory(
        START_M, 0.1, TARGET_M, -0.2, T0_S, T1_S, APEX_H_M, 0.02, descends_through=True
    )
    at, late = through.sample(T1_S), through.sample(T1_S + 0.25)
    np.testing.assert_allclose(at.position_m, TARGET_M, atol=1e-12)
    np.testing.assert_allclose(at.velocity_mps, [0.0, 0.0, -0.02], atol=1e-12)
    np.testing.assert_allclose(late.position_m, TARGET_M - [0.0, 0.0, 0.02 * 0.25], atol=1e-12)
    heights = [through.sample(t).position_m[2] for t in np.linspace(through.apex_s, T1_S, 501)]
    assert np.all(np.diff(heights) <= 0.0)  # the fall stays monotone


def test_retargeting_keeps_the_phase_shares(phased):
    moved = phased.retargeted(1.3, TARGET_M + [0.02, 0.0, 0.0], -0.2, 1.84)
    scale = (1.84 - T0_S) / (T1_S - T0_S)
    assert moved.landing_s == pytest.approx(scale * LANDING_S)
    assert moved.plateau_s == pytest.approx(scale * PLATEAU_S)
    for t in np.linspace(1.84 - moved.landing_s, 1.84, 5):
        np.testing.assert_allclose(moved.sample(t).position_m[:2], TARGET_M[:2] + [0.02, 0.0],
                                   atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    "kwargs",
    [{"end_s": T0_S}, {"apex_height_m": -0.01}, {"start_m": [0.0, math.nan, 0.0]},
     {"takeoff_s": 0.4, "landing_s": 0.3}, {"plateau_s": 0.7}, {"landing_s": -0.1}],
)  # fmt: skip
def test_bad_trajectories_are_refused(kwargs):
    args = {"start_m": START_M, "start_yaw_rad": 0.0, "target_m": TARGET_M,
            "target_yaw_rad": 0.0, "start_s": T0_S, "end_s": T1_S,
            "apex_height_m": APEX_H_M} | kwargs  # fmt: skip
    with pytest.raises(InvalidInputError):
        SwingTrajectory(**args)


def test_tilt_of_and_tilt_rotation_agree():
    """tilt_rotation(tilt_of(n)) turns the vertical into n, with no yaw of its own."""
    from closedloop_walking.core.swing import tilt_of, tilt_rotation

    for normal in ([0.0, 0.0, 1.0], [-0.0872, 0.0, 0.9962], [0.03, -0.05, 1.0]):
        n = np.array(normal) / np.linalg.norm(normal)
        rotation = tilt_rotation(tilt_of(n))
        np.testing.assert_allclose(rotation[:, 2], n, atol=1e-12)
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
        # no yaw: the rotation's axis is horizontal
        axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0],
                         rotation[1, 0] - rotation[0, 1]])  # fmt: skip
        assert abs(axis[2]) < 1e-12
    slope_up_x = np.array([-math.sin(0.0873), 0.0, math.cos(0.0873)])  # 5° uphill along +x
    assert tilt_of(slope_up_x) == pytest.approx([0.0, -0.0873], abs=1e-12)


def test_the_sole_tilts_from_its_start_to_the_target_tilt():
    """Tilt (t_x, t_y) moves with the horizontal quintic: exact at both ends, at rest there,
    its rates the derivatives; the reference rotation puts the sole's normal on the plane."""
    from closedloop_walking.core.swing import tilt_rotation

    start, target = (0.01, 0.02), (0.0, -0.0873)
    swing = SwingTrajectory(START_M, 0.1, TARGET_M, -0.2, T0_S, T1_S, APEX_H_M,
                            start_tilt_rad=start, target_tilt_rad=target)  # fmt: skip
    for t, tilt in ((T0_S, start), (T1_S, target)):
        sample = swing.sample(t)
        np.testing.assert_allclose(sample.tilt_rad, tilt, atol=1e-15)
        np.testing.assert_allclose(sample.tilt_rate_radps, 0.0, atol=1e-14)
    h = 1e-6
    for t in np.linspace(T0_S + 0.01, T1_S - 0.01, 9):
        plus, minus = swing.sample(t + h), swing.sample(t - h)
        rate = (plus.tilt_rad - minus.tilt_rad) / (2 * h)
        np.testing.assert_allclose(swing.sample(t).tilt_rate_radps, rate, atol=1e-6)
    end = swing.sample(T1_S)
    np.testing.assert_allclose(end.rotation[:, 2], tilt_rotation(target)[:, 2], atol=1e-15)
    moved = swing.retargeted(1.3, TARGET_M, -0.2, T1_S, (0.0, -0.05))
    np.testing.assert_allclose(moved.sample(T1_S).tilt_rad, (0.0, -0.05), atol=1e-15)
    np.testing.assert_allclose(moved.sample(1.3).tilt_rad, swing.sample(1.3).tilt_rad)
    level = SwingTrajectory(START_M, 0.1, TARGET_M, -0.2, T0_S, T1_S, APEX_H_M)
    np.testing.assert_array_equal(level.sample(1.4).tilt_rad, 0.0)
