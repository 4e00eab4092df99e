"""Footstep plan: sole poses, which foot, and the paper's phase times (Fig. 5).

Time layout of the paper (Sec. III-B, Fig. 5): contact ``i`` of the plan is reached by a
double-support phase ``[t_s^{i-1}, t_ds^i]`` during which the ZMP slides from contact ``i-1``
to contact ``i``, then a single-support phase ``[t_ds^i, t_s^i]`` on contact ``i`` while the
other foot swings to contact ``i+1``, which touches down at ``t_s^i``.

A plan starts from a standing stance (both soles on the ground, ZMP anchored at their
midpoint) and, when ``ends_standing`` is set, ends by sliding the ZMP to the midpoint of the
last two contacts and standing there. An empty step list is standing (Sec. III-B).

The ZMP *track* of a plan is the centre of the sliding ZMP rectangle of (27)-(28): at any
time a convex combination of the plan's points (the two stance soles, then every step), so
it is linear in the step positions, which is what the IS-MPC needs.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields, replace
from functools import cached_property

import numpy as np


class Foot(enum.Enum):
    """Which foot a contact belongs to."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Foot:
        return Foot.RIGHT if self is Foot.LEFT else Foot.LEFT

    def __hash__(self) -> int:
        # An Enum hashes its name, and str hashes change with every process (PYTHONHASHSEED),
        # so a set of feet (the whole-body controller's support) would iterate, and stack its
        # QP rows, in an order of the process. A fixed hash: left before right, everywhere.
        # (Runs still differ across processes in the last bits: the solvers' vectorized
        # kernels depend on memory alignment; see docs/terrain-diagnosis.md, eighth pass.)
        return 0 if self is Foot.LEFT else 1


@dataclass(frozen=True)
class SolePose:
    """Planar pose of a sole frame in the world frame: position [m], yaw [rad]."""

    x_m: float
    y_m: float
    yaw_rad: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m])


@dataclass(frozen=True)
class Stance:
    """Both soles on the ground (standing)."""

    left: SolePose
    right: SolePose

    def sole(self, foot: Foot) -> SolePose:
        return self.left if foot is Foot.LEFT else self.right

    @property
    def midpoint_xy(self) -> np.ndarray:
        return 0.5 * (self.left.xy + self.right.xy)

    @property
    def yaw_rad(self) -> float:
        return mean_angle(self.left.yaw_rad, self.right.yaw_rad)


@dataclass(frozen=True)
class Footstep:
    """One contact of the plan: sole pose in the world, foot, and phase times [s].

    ``t_ds_s`` is t_ds^i (end of the double support leading onto this contact) and ``t_s_s``
    is t_s^i (end of single support on it, when the next contact touches down).
    """

    foot: Foot
    pose: SolePose
    t_ds_s: float
    t_s_s: float

    @property
    def xy(self) -> np.ndarray:
        return self.pose.xy

    def moved_to(self, x_m: float, y_m: float) -> Footstep:
        pose = SolePose(float(x_m), float(y_m), self.pose.yaw_rad)
        return Footstep(self.foot, pose, self.t_ds_s, self.t_s_s)


def mean_angle(a_rad: float, b_rad: float, weight_b: float = 0.5) -> float:
    """Interpolate from angle a to angle b along the shortest arc [rad]."""
    delta = math.remainder(b_rad - a_rad, 2.0 * math.pi)
    return a_rad + weight_b * delta


class PlanError(ValueError):
    """A footstep plan that breaks the phase-time layout of Fig. 5."""


@dataclass(frozen=True)
class SoleContact:
    """A sole the whole-body controller holds on the ground (measured, not planned): which
    foot, since when [s] (its touchdown; −inf for a sole on the ground since the start) and
    where (its estimated planar pose in the world)."""

    foot: Foot
    since_s: float
    pose: SolePose


@dataclass(frozen=True)
class Contact:
    """A sole in contact at some time, and the index of its plan point."""

    foot: Foot
    pose: SolePose
    point: int


@dataclass(frozen=True)
class FootstepPlan:
    """Stance, then steps with phase times; see the module docstring.

    Plan points (the columns of :meth:`zmp_track`) are numbered: 0 the left stance sole,
    1 the right stance sole, ``2 + i`` step ``i``.

    ``starts_from_stance`` false means ``steps[0]`` is the previous support contact
    p_f^{-1} of a plan already under way (the first double support then slides from it);
    true means the first double support, ``[start_s, steps[0].t_ds_s]``, slides from the
    stance midpoint onto ``steps[0]``, which must be one of the two stance soles.
    """

    stance: Stance
    start_s: float = math.inf
    steps: tuple[Footstep, ...] = ()
    ends_standing: bool = True
    starts_from_stance: bool = True

    def __post_init__(self) -> None:
        previous_end = self.start_s if self.starts_from_stance else -math.inf
        previous_foot = None
        for i, step in enumerate(self.steps):
            t_ds, t_s, foot = step.t_ds_s, step.t_s_s, step.foot
            if not (t_ds >= previous_end - 1e-12 and t_s >= t_ds - 1e-12):
                raise PlanError(
                    f"step {i}: phase times must increase (t_s^{i - 1}={previous_end:.3f}, "
                    f"t_ds^{i}={t_ds:.3f}, t_s^{i}={t_s:.3f})"
                )
            if foot is previous_foot:
                raise PlanError(f"step {i}: two consecutive contacts on the {foot.value} foot")
            previous_end, previous_foot = t_s, foot
        if self.starts_from_stance and self.steps:
            first = self.steps[0]
            sole = self.stance.sole(first.foot)
            if abs(first.pose.x_m - sole.x_m) > 1e-9 or abs(first.pose.y_m - sole.y_m) > 1e-9:
                raise PlanError(
                    f"step 0 must be the {first.foot.value} stance sole at "
                    f"({sole.x_m:.3f}, {sole.y_m:.3f}), "
                    f"not ({first.pose.x_m:.3f}, {first.pose.y_m:.3f})"
                )
        if self.ends_standing and len(self.steps) == 1:
            raise PlanError("a plan that ends standing needs at least two steps")

    # ------------------------------------------------------------------ construction
    @staticmethod
    def standing(stance: Stance) -> FootstepPlan:
        """The empty plan: stand on ``stance`` (Sec. III-B)."""
        return FootstepPlan(stance=stance)

    @property
    def is_standing_plan(self) -> bool:
        return len(self.steps) == 0

    @property
    def n_points(self) -> int:
        return 2 + len(self.steps)

    def points_xy(self) -> np.ndarray:
        """Positions of every plan point, shape (n_points, 2) [m] (a copy)."""
        return self._points_xy.copy()

    @cached_property
    def _points_xy(self) -> np.ndarray:
        rows = [self.stance.left.xy, self.stance.right.xy] + [s.xy for s in self.steps]
        return np.array(rows)

    def points_yaw(self) -> np.ndarray:
        """Yaws of every plan point, shape (n_points,) [rad] (a copy)."""
        return self._points_yaw.copy()

    @cached_property
    def _points_yaw(self) -> np.ndarray:
        yaws = [self.stance.left.yaw_rad, self.stance.right.yaw_rad]
        return np.array(yaws + [s.pose.yaw_rad for s in self.steps])

    def phase_times(self) -> tuple[np.ndarray, np.ndarray]:
        """(t_ds^i, t_s^i) of every step, two arrays of shape (S,) [s] (copies)."""
        t_ds, t_s = self._phase_times
        return t_ds.copy(), t_s.copy()

    @cached_property
    def _phase_times(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.array([s.t_ds_s for s in self.steps], dtype=float),
            np.array([s.t_s_s for s in self.steps], dtype=float),
        )

    def with_step_positions(self, first_step: int, xy: np.ndarray) -> FootstepPlan:
        """The plan with steps ``first_step, first_step+1, ...`` moved to rows of ``xy``."""
        steps = list(self.steps)
        for k, (x, y) in enumerate(np.asarray(xy).reshape(-1, 2).tolist(), start=first_step):
            steps[k] = steps[k].moved_to(x, y)
        if first_step >= 1:  # phase times, feet and step 0 unchanged: still a valid plan
            return self._unchecked(tuple(steps))
        return replace(self, steps=tuple(steps))

    def _unchecked(self, steps: tuple[Footstep, ...]) -> FootstepPlan:
        """This plan with ``steps`` that keep every invariant :meth:`__post_init__` checks,
        built without checking them again."""
        plan = object.__new__(FootstepPlan)
        plan.__dict__.update({name: getattr(self, name) for name in _PLAN_FIELDS}, steps=steps)
        return plan

    # ------------------------------------------------------------------ phases
    @cached_property
    def _keyframes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Keyframes of the ZMP track: times [s], point weights, yaws [rad], and the growth
        of the rectangle's half size [m] (non-zero only standing, see :meth:`zmp_growth`).

        Between two keyframes the rectangle centre and yaw are interpolated linearly
        (double support, (28)); a keyframe repeated at two times holds (single support).
        """
        n = self.n_points
        times: list[float] = []
        weights: list[np.ndarray] = []
        yaws: list[float] = []
        growths: list[np.ndarray] = []
        yaw = self.points_yaw()
        xy = self.points_xy()

        def point(i: int) -> np.ndarray:
            w = np.zeros(n)
            w[i] = 1.0
            return w

        def add(t: float, w: np.ndarray, psi: float) -> None:
            times.append(t)
            weights.append(w)
            yaws.append(psi)
            growths.append(np.zeros(2))

        def add_standing(t: float, a: int, b: int) -> None:
            """Standing on points a and b: the rectangle spans both soles."""
            psi = mean_angle(yaw[a], yaw[b])
            w = np.zeros(n)
            w[a] = w[b] = 0.5
            c, s = math.cos(psi), math.sin(psi)
            dx, dy = xy[b] - xy[a]
            add(t, w, psi)
            growths[-1] = 0.5 * np.array([-abs(c * dx + s * dy), abs(-s * dx + c * dy)])

        if not self.steps:
            add_standing(-math.inf, 0, 1)
            return np.array(times), np.array(weights), np.array(yaws), np.array(growths)
        first = 0
        if self.starts_from_stance:
            add_standing(-math.inf, 0, 1)
            add_standing(self.start_s, 0, 1)
        else:
            add(-math.inf, point(2), yaw[2])
            add(self.steps[0].t_s_s, point(2), yaw[2])
            first = 1
        last = len(self.steps) - 1
        for i in range(first, len(self.steps)):
            step = self.steps[i]
            if self.ends_standing and i == last:
                add_standing(step.t_ds_s, 2 + i - 1, 2 + i)
                break
            add(step.t_ds_s, point(2 + i), yaw[2 + i])
            add(step.t_s_s, point(2 + i), yaw[2 + i])
        return np.array(times), np.array(weights), np.array(yaws), np.array(growths)

    @cached_property
    def _segments(self) -> tuple[np.ndarray, ...]:
        """What :meth:`zmp_rectangles` reads per keyframe k (the one at or before a time):
        its time [s], the span of the segment to the next one [s] (1 where the track holds),
        whether the track moves over it, the yaw at k [rad] and the shortest turn to the
        next keyframe [rad], and the rows (point weights, growth) of k and of the next
        keyframe, side by side (keyframes, 2, points + 2)."""
        key_t, key_w, key_yaw, key_growth = self._keyframes
        k = np.arange(len(key_t))
        nxt = np.minimum(k + 1, len(key_t) - 1)
        finite = np.isfinite(key_t) & (nxt > k)
        span = np.where(finite, key_t[nxt] - np.where(finite, key_t, 0.0), 0.0)
        moving = finite & (span > 0)
        delta = np.remainder(key_yaw[nxt] - key_yaw + math.pi, 2.0 * math.pi) - math.pi
        rows = np.hstack([key_w, key_growth])
        pairs = np.stack([rows, rows[nxt]], axis=1)
        return key_t, np.where(moving, span, 1.0), moving, key_yaw, delta, pairs

    def zmp_rectangles(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The sliding ZMP rectangle of (27)-(28) at ``times_s``: ``(W, yaw, growth)``.

        ``W`` (len(times), n_points): the rectangle centre at ``times_s[k]`` is
        ``W[k] @ points_xy()``. ``yaw`` [rad]: its orientation, interpolated between
        contacts in double support, the support sole's in single support. ``growth`` [m]:
        see :meth:`zmp_growth`. Before the first keyframe and after the last one the track
        holds. Between two keyframes all three are interpolated linearly in time.
        """
        key_t, span, moving, key_yaw, delta, pairs = self._segments
        t = np.asarray(times_s, dtype=float)
        if t.ndim == 0:
            t = t.reshape(1)
        idx = np.searchsorted(key_t, t, side="right")
        idx -= 1
        np.maximum(idx, 0, out=idx)  # the keyframe at or before t (the first one before it)
        on = moving[idx]
        alpha = np.zeros(t.shape)  # the fraction of the segment elapsed
        np.subtract(t, key_t[idx], out=alpha, where=on)
        np.divide(alpha, span[idx], out=alpha, where=on)
        np.minimum(np.maximum(alpha, 0.0, out=alpha), 1.0, out=alpha)
        both = pairs[idx]
        rows = (1.0 - alpha)[:, None] * both[:, 0] + alpha[:, None] * both[:, 1]
        n = self.n_points
        return rows[:, :n], key_yaw[idx] + alpha * delta[idx], rows[:, n:]

    def zmp_track(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre weights and yaw of the sliding ZMP rectangle; see :meth:`zmp_rectangles`."""
        w, yaw, _ = self.zmp_rectangles(times_s)
        return w, yaw

    def zmp_growth(self, times_s: np.ndarray) -> np.ndarray:
        """Growth of the ZMP rectangle's half size (x, y) [m] in its own frame, (K, 2).

        Standing, the ZMP may be anywhere between the two soles: the rectangle centred at
        their midpoint grows by half their lateral distance and shrinks by half their
        forward offset, so that it stays inside the double-support polygon. The growth
        fades linearly over the double support that leaves or reaches a stance. Zero in
        walking phases: the sliding rectangle of (27).
        """
        return self.zmp_rectangles(times_s)[2]

    def contacts_at(self, t_s: float) -> list[Contact]:
        """Soles on the ground at time ``t_s`` according to the plan's phase times."""
        s = self.stance
        if not self.steps or (self.starts_from_stance and t_s < self.steps[0].t_ds_s):
            return [Contact(Foot.LEFT, s.left, 0), Contact(Foot.RIGHT, s.right, 1)]
        if t_s < self.steps[0].t_s_s:
            return [self._contact(0)]
        last = len(self.steps) - 1
        for i in range(1, last + 1):
            if t_s < self.steps[i - 1].t_s_s:  # single support on contact i-1
                return [self._contact(i - 1)]
            if t_s < self.steps[i].t_ds_s or (self.ends_standing and i == last):
                return [self._contact(i - 1), self._contact(i)]
        return [self._contact(last)]

    def _contact(self, i: int) -> Contact:
        step = self.steps[i]
        return Contact(step.foot, step.pose, 2 + i)

    def next_step_index(self, t_s: float) -> int | None:
        """Index of the first step that has not touched down at ``t_s`` (None if none).

        Step 0 (from stance) is already on the ground; step ``i >= 1`` touches down at
        t_s^{i-1}.
        """
        for i in range(1, len(self.steps)):
            if self.steps[i - 1].t_s_s > t_s:
                return i
        return None

    def with_landed_step(self, t_s: float, contacts) -> FootstepPlan:
        """This plan with its coming step where it landed: if the foot of step j (touching
        down at t_s^{j−1}, lifting at t_ds^{j−1}) is among ``contacts`` (SoleContact) since a
        time after its lift-off, step j takes that sole's measured pose; phase times unchanged.
        Otherwise this plan.

        A sole lands before the plan's touchdown (40-60 ms on flat ground, up to 150 ms on
        an obstacle, docs/terrain-diagnosis.md): until t_s^{j−1} the step is still a coming
        one for the feasibility solver and the IS-MPC, which would otherwise plan the ZMP onto
        where the sole was meant to be, not where it is."""
        j = self.next_step_index(t_s)
        if j is None:
            return self
        step, lift_off_s = self.steps[j], self.steps[j - 1].t_ds_s
        for contact in contacts:
            if contact.foot is step.foot and lift_off_s < contact.since_s <= t_s:
                steps = list(self.steps)
                steps[j] = replace(step, pose=contact.pose)
                return replace(self, steps=tuple(steps))
        return self

    @property
    def end_s(self) -> float:
        """Time after which the plan is standing again (inf if it does not end standing)."""
        if not self.steps:
            return -math.inf
        return self.steps[-1].t_ds_s if self.ends_standing else math.inf

    def final_stance(self) -> Stance:
        """The stance at the end of a plan that ends standing (or the initial one)."""
        if not self.steps:
            return self.stance
        a, b = self.steps[-2], self.steps[-1]
        left, right = (a, b) if a.foot is Foot.LEFT else (b, a)
        return Stance(left=left.pose, right=right.pose)


_PLAN_FIELDS = tuple(f.name for f in fields(FootstepPlan))
"""The dataclass fields of a plan (what :meth:`FootstepPlan._unchecked` copies)."""
