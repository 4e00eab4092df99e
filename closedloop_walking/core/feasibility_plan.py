"""The output plan of the feasibility solver: built from the phase ends and positions,
repaired into (48) and checked against (29)/(48), with its active constraints (Sec. IV-A/D)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from closedloop_walking.core.errors import require_finite
from closedloop_walking.core.feasibility_chain import _Chain, _locate
from closedloop_walking.core.feasibility_region import _add_reduce, _max_reduce, _min_reduce
from closedloop_walking.core.feasibility_types import (
    _ACTIVE_TOL,
    _KIN_TOL_M,
    _MIN_REMAINING_S,
    _PHASES,
    _TOL_M,
    _TOL_S,
    ActiveConstraints,
    FeasibilityError,
    FeasibilityResult,
)
from closedloop_walking.core.footsteps import Foot, Footstep, FootstepPlan, SolePose


class PlanEdits:
    """Plan building and checks of the feasibility solver
    (:class:`~closedloop_walking.core.feasibility_solver.FeasibilitySolver`, which derives
    from this class: the methods read its bounds, box and memos)."""

    def _plan(self, chain: _Chain, plan: FootstepPlan, theta, xy):
        """The plan with the new positions and times (past times kept bit for bit), and its
        phase times (t_ds, t_s) [s] as arrays (a time that does not move is ``const + 0``)."""
        layout = chain.layout
        times = chain.ds_c + chain.ds_a @ theta, chain.s_c + chain.s_a @ theta
        t_ds, t_s = times[0].tolist(), times[1].tolist()
        moving_ds, moving_s = layout.moving_ds, layout.moving_s
        first = layout.free[0] if layout.free else len(plan.steps)
        steps = list(plan.steps[:first])
        moved = zip(plan.steps[first:], xy.tolist(), strict=True)
        for i, (step, (x, y)) in enumerate(moved, start=first):
            steps.append(Footstep(
                step.foot, SolePose(x, y, step.pose.yaw_rad),
                t_ds[i] if moving_ds[i] else step.t_ds_s,
                t_s[i] if moving_s[i] else step.t_s_s,
            ))  # fmt: skip
        for i in layout.moving_fixed:  # the current contact's phase ends may move
            step = steps[i]
            ds = t_ds[i] if moving_ds[i] else step.t_ds_s
            s = t_s[i] if moving_s[i] else step.t_s_s
            steps[i] = Footstep(step.foot, step.pose, ds, s)
        new_plan = FootstepPlan(  # replace(plan, steps=...) without its field lookups
            plan.stance, plan.start_s, tuple(steps), plan.ends_standing, plan.starts_from_stance
        )
        return new_plan, times

    def _repair(self, plan: FootstepPlan, t0: float, located=None, phase_times=None):
        """The plan with every future duration clamped into (48) by a forward pass (the
        current phase ending after t⁰); the same object when nothing needs it. ``located``:
        :func:`_locate` of the plan at t⁰ and ``phase_times`` its (t_ds, t_s), if known."""
        phase, c = located or _locate(plan, t0)
        if phase in ("standing", "final") or self._durations_hold(plan, phase, c, phase_times):
            return plan
        steps, last = plan.steps, len(plan.steps) - 1
        times = {(i, k): (s.t_ds_s if k == "ds" else s.t_s_s)
                 for i, s in enumerate(steps) for k in ("ds", "s")}  # fmt: skip
        times[(-1, "s")] = plan.start_s
        new = dict(times)
        (ds_lo, ds_hi), (ss_lo, ss_hi), (st_lo, st_hi) = (self.bounds[p] for p in _PHASES)
        keys = ([(c, "ds")] if phase == "double" else []) + [(c, "s")]
        keys += [(i, k) for i in range(c + 1, last + 1) for k in ("ds", "s")]
        for i, kind in keys:
            if (i, kind) == (last, "s"):
                new[(i, kind)] = new[(i, "ds")] + (times[(i, "s")] - times[(i, "ds")])
                continue
            has_before = i > 0 or plan.starts_from_stance
            if kind == "ds":
                start = (i - 1, "s")
                lo, hi = ds_lo, ds_hi
                if i != last:
                    lo, hi = max(lo, st_lo - ss_hi), min(hi, st_hi - ss_lo)
            else:
                start = (i, "ds")
                lo, hi = ss_lo, ss_hi
                if has_before:
                    ds = new[(i, "ds")] - new[(i - 1, "s")]
                    lo, hi = max(lo, st_lo - ds), min(hi, st_hi - ds)
            duration = times[(i, kind)] - times[start]
            value = times[(i, kind)]
            if new[start] != times[start] or not (lo - _TOL_S <= duration <= hi + _TOL_S):
                value = new[start] + min(max(duration, lo), hi)
            if (i, kind) == keys[0] and value != times[keys[0]]:
                value = max(value, t0 + _MIN_REMAINING_S)  # the current phase, if overdue
            new[(i, kind)] = value
        if all(new[key] == times[key] for key in keys):
            return plan
        return replace(plan, steps=tuple(
            replace(s, t_ds_s=new[(i, "ds")], t_s_s=new[(i, "s")]) for i, s in enumerate(steps)
        ))  # fmt: skip

    def _durations_hold(self, plan: FootstepPlan, phase: str, c: int, phase_times=None) -> bool:
        """Whether every duration that :meth:`_repair` would clamp is inside (48), within half
        its tolerance (then the forward pass, which also bounds a double support by the step
        bounds less the single support's, would change nothing): the durations of
        :meth:`_duration_checks`, all at once."""
        t_ds, t_s = phase_times or plan.phase_times()
        n = len(t_ds)
        found = self._duration_memo.get((phase, c, n, plan.starts_from_stance))
        end, start, lo, hi = found or self._duration_checks(phase, c, n, plan.starts_from_stance)
        times = np.concatenate((t_ds, t_s, (plan.start_s,)))
        d = times[end] - times[start]  # NaN-free: (48) fails on NaN below, as min/max did
        return bool(np.logical_and.reduce((d >= lo) & (d <= hi)))

    def _duration_checks(self, phase: str, c: int, n: int, starts_from_stance: bool):
        """Indices (end, start) into (t_ds (n), t_s (n), start_s) of the durations checked by
        :meth:`_durations_hold`, and their bounds (48) widened by half the tolerance: the
        double supports from that of the current phase (from the next one in single
        support), the single supports and steps from the current contact's on, none that
        starts before the plan (a plan under way); by the shape, once."""
        key = (phase, c, n, starts_from_stance)
        found = self._duration_memo.get(key)
        if found is None:
            tol = 0.5 * _TOL_S
            ends, starts, los, his = [], [], [], []

            def add(end, start, phase_name):
                lo, hi = self.bounds[phase_name]
                ends.append(end), starts.append(start), los.append(lo - tol), his.append(hi + tol)

            def before(i):  # index of t_s^{i−1}, or of the plan's start (None: no start)
                if i > 0:
                    return n + i - 1
                return 2 * n if starts_from_stance else None

            for i in range(c if phase == "double" else c + 1, n):
                if before(i) is not None:
                    add(i, before(i), "double_support")
            for i in range(c, n - 1):
                add(n + i, i, "single_support")
            for i in range(c, n - 1):
                if before(i) is not None:
                    add(n + i, before(i), "step")
            found = (np.array(ends, dtype=int), np.array(starts, dtype=int), np.array(los),
                     np.array(his))  # fmt: skip
            self._duration_memo[key] = found
        return found

    def _step_offsets(self, plan: FootstepPlan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R(ψ^{i−1})ᵀ (p^i − p^{i−1}) for steps i = 1..S−1, and its bounds (29)-(31) [m]."""
        xy, yaw = plan.points_xy()[2:], plan.points_yaw()[2:]
        d = xy[1:] - xy[:-1]
        c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        after_right = np.array([step.foot is Foot.RIGHT for step in plan.steps[:-1]])[:, None]
        lo = np.where(after_right, self._kinematic[Foot.RIGHT][0], self._kinematic[Foot.LEFT][0])
        hi = np.where(after_right, self._kinematic[Foot.RIGHT][1], self._kinematic[Foot.LEFT][1])
        return local, lo, hi

    def _kinematics_hold(self, chain: _Chain, plan: FootstepPlan) -> bool:
        """(29)-(31) for every contact not yet on the ground."""
        if not chain.free:
            return True
        local, lo, hi = self._step_offsets(plan)
        future = slice(chain.free[0] - 1, None)
        return bool(np.all(local[future] >= lo[future] - _KIN_TOL_M) and
                    np.all(local[future] <= hi[future] + _KIN_TOL_M))  # fmt: skip

    def _check_plan(self, plan: FootstepPlan) -> None:
        """Finite times and positions; consecutive soles neither crossed nor overlapping
        (:func:`_crossed_or_overlapping`)."""
        xy, yaw = plan.points_xy(), plan.points_yaw()
        t_ds, t_s = plan.phase_times()
        start_s = plan.start_s if plan.starts_from_stance and plan.steps else 0.0
        # a finite sum has finite terms (an overflowing one falls to the checks per entry)
        total = _add_reduce(xy, axis=None) + _add_reduce(yaw) + _add_reduce(t_ds)
        if not math.isfinite(total + _add_reduce(t_s) + start_s):
            finite = np.isfinite(xy).all() and np.isfinite(yaw).all() and math.isfinite(start_s)
            if not (finite and np.isfinite(t_ds).all() and np.isfinite(t_s).all()):
                require_finite("footstep positions", xy)  # raises, naming what is not finite
                require_finite("footstep yaws", yaw)
                times = [t for s in plan.steps for t in (s.t_ds_s, s.t_s_s)]
                times += [start_s] if plan.starts_from_stance else []
                require_finite("phase times", times)
        pairs, following, following_left, sign, (at, after) = self._contact_pairs(plan)
        xy_a, yaw_a = xy[at], yaw[at]  # slices when the pairs are consecutive points
        d = xy[after] - xy_a
        width = self.sole_size[1] * (1.0 - 1e-9)
        # the side of _crossed_or_overlapping (where(left, side, −side) = side × ±1): both
        # checks pass when every pair is at least a sole width to its side
        side = (np.cos(yaw_a) * d[:, 1] - np.sin(yaw_a) * d[:, 0]) * sign  # the same bits
        if not side.size or _min_reduce(side) >= width:
            return
        crossed, overlap = _crossed_or_overlapping(
            xy_a, yaw_a, xy[following], yaw[following], following_left, self.sole_size[1]
        )
        if not (crossed.any() or overlap.any()):
            return
        for name, bad in (("crosses", crossed), ("overlaps", overlap)):
            if np.any(bad):
                k = int(pairs[np.argmax(bad)]) + 1
                what = "stance right sole" if k == 1 else f"step {k - 2}"
                raise FeasibilityError(f"self-intersecting plan: the {what} {name} the sole "
                                       "before it")  # fmt: skip

    def _contact_pairs(self, plan: FootstepPlan) -> tuple[np.ndarray, ...]:
        """Plan points k with (k, k + 1) consecutive contacts of opposite feet, the points
        k + 1, whether they are left soles (and that as ±1), and indices of both (slices when
        the k are consecutive); by the plan's shape (its steps alternate feet), once."""
        key = (len(plan.steps), plan.steps[0].foot if plan.steps else None)
        key += (plan.starts_from_stance,)
        found = self._pairs.get(key)
        if found is None:
            left = np.array([True, False] + [s.foot is Foot.LEFT for s in plan.steps])
            pairs = np.flatnonzero(left[1:] != left[:-1])  # (k, k + 1): consecutive contacts
            if not plan.starts_from_stance:
                pairs = pairs[pairs >= 2]  # a plan under way: its stance is not its past
            following_left = left[pairs + 1]
            sign = np.where(following_left, 1.0, -1.0)
            index = (pairs, pairs + 1)
            if len(pairs) and np.array_equal(pairs, np.arange(pairs[0], pairs[-1] + 1)):
                first, end = int(pairs[0]), int(pairs[-1]) + 1
                index = (slice(first, end), slice(first + 1, end + 1))
            found = self._pairs[key] = (pairs, pairs + 1, following_left, sign, index)
        return found

    def _result(self, plan, new_plan, t0, dcm, before, after, costs, fractions, failed):
        slack = np.maximum(after.violation_m(dcm), 0.0)
        return FeasibilityResult(
            plan=new_plan,
            changed=new_plan is not plan,
            feasible=bool(_max_reduce(slack) <= _TOL_M),
            region_before=before,
            region_after=after,
            slack_m=slack,
            _find_active=lambda: self._active(new_plan, t0, slack),
            costs=costs,
            step_fractions=fractions,
            failed_qps=failed,
        )

    def _active(self, plan: FootstepPlan, t0: float, slack: np.ndarray) -> ActiveConstraints:
        """Stability rows with slack; (29) and (48) bounds met within 1 µm / 1 µs."""
        kinematic, timing = [], []
        if len(plan.steps) > 1:
            local, lo, hi = self._step_offsets(plan)
            future = np.array([s.t_s_s > t0 for s in plan.steps[:-1]])[:, None]
            for name, bound in (("min", lo), ("max", hi)):
                hits = np.argwhere(future & (np.abs(local - bound) <= _ACTIVE_TOL))
                kinematic += [(int(i) + 1, "xy"[a], name) for i, a in hits]
        kinematic.sort()
        t_ds = np.array([s.t_ds_s for s in plan.steps])
        t_s = np.array([s.t_s_s for s in plan.steps])
        before = np.append(plan.start_s if plan.starts_from_stance else np.nan, t_s[:-1])
        inner = np.arange(len(t_s)) < len(t_s) - 1  # the last contact has no single support
        spans = {
            "double_support": (t_ds - before, t_ds > t0),
            "single_support": (t_s - t_ds, inner & (t_s > t0)),
            "step": (t_s - before, inner & (t_s > t0)),
        }
        for phase, (duration, future) in spans.items():
            for name, bound in zip(("min", "max"), self.bounds[phase], strict=True):
                hits = np.flatnonzero(future & (np.abs(duration - bound) <= _ACTIVE_TOL))
                timing += [(int(i), phase, name) for i in hits]
        timing.sort()
        rows = tuple(int(r) for r in np.flatnonzero(slack > _TOL_M))
        return ActiveConstraints(rows, tuple(kinematic), tuple(timing))


def _crossed_or_overlapping(xy_a, yaw_a, xy_b, yaw_b, b_is_left, width_m):
    """For pairs of consecutive soles a -> b (arrays over pairs): b on the wrong side of a
    (the feet cross), or b's centre less than a sole width ``width_m`` to a's side (the
    soles overlap). (29)-(31) keep b at least l − dy_f/2 >= s_y to the side (checked by the
    robot configuration), so the solver's outputs always pass; they bound the centres
    only, and soles turned by Δψ may still touch at a corner (not checked)."""
    d = xy_b - xy_a
    side = -np.sin(yaw_a) * d[:, 0] + np.cos(yaw_a) * d[:, 1]
    side = np.where(b_is_left, side, -side)  # > 0 on the correct side
    return side <= 0.0, (side > 0.0) & (side < width_m * (1.0 - 1e-9))
