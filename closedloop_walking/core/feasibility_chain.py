"""Chain layout of the feasibility solver: the pieces of O(t) after t⁰, the free phase
ends and their bounds (43), (45)-(49), built once per plan shape (Sec. IV-B/D)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from closedloop_walking.core.footsteps import FootstepPlan, SolePose

if TYPE_CHECKING:
    from closedloop_walking.core.feasibility_solver import FeasibilitySolver
from closedloop_walking.core.feasibility_region import double_support_rectangle, inscribed_half_size
from closedloop_walking.core.feasibility_types import (
    _MIN_REMAINING_S,
    _PHASES,
    FeasibilityError,
    FeasibilityParams,
)


# ---------------------------------------------------------------------------- plan layout
@dataclass(frozen=True, eq=False)
class _Layout:
    """What the *shape* of a plan at t⁰ fixes of :class:`_Chain`, built once per shape and
    solver: the phase at t⁰ and its contact c, the step count, ``ends_standing`` and
    ``starts_from_stance`` (:meth:`FeasibilitySolver._layout`). The control loop re-plans
    one shape for a whole phase, so only the plan's values are read each Δt.

    Times (:func:`_time_expressions`): the variables ``var_keys``, the unit coefficients
    ``ds_a``/``s_a``; the steps whose t_ds/t_s is a variable (``ds_free``/``s_free``, their
    constant is 0); the rigid tail (times from ``first_tail`` on minus the last variable's
    reference ``anchor``). (48)/(49): ``box_sources`` (variable, kind "ds"/"s"/"start" and
    step of its past start, min [s], max [s]; ``box_bounded``: those variables);
    ``pair_arrays`` (a, b, e^{−ω min}, e^{−ω max}) and ``pair_rows`` (their unit entries) of
    the pairs of variables, ``pair_flat_index`` the flat indices of their entries of μ_a
    (rows ``pair_row_index`` and the next ones). Pieces
    (:func:`_pieces`): ``node_a``, ``centre_w``; the later pieces' starts mix
    ``s_c[piece_prev]`` and ``ds_c[piece_next]`` by ``1 − a`` and ``a``; their half sizes
    ``half_tail``; ``centre_beta``: the weights of contact c in the pieces of step c + 1 (the
    only fixed contact among the later pieces). (52) and (29): the ``touchdown`` contacts
    (before each free one; ``touchdown_point``: their plan points), ``td_coef`` =
    ``s_a[touchdown]`` (one unit entry per row, in column ``td_col``), ``odd`` (the feet
    alternate), and the (row, column) of the kinematic rows' entries.
    """

    phase: str
    support: int | None
    free: tuple[int, ...] = ()
    var_keys: tuple[tuple[int, str], ...] = ()
    ds_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    s_a: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    ds_free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    s_free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    anchor: tuple[int, str] | None = None
    first_tail: int = 0
    box_sources: tuple = ()
    box_bounded: tuple[int, ...] = ()
    pair_arrays: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0), np.zeros(0))
    pair_rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    pair_row_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    pair_flat_index: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    node_a: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    centre_w: np.ndarray = field(default_factory=lambda: np.zeros((1, 0)))
    piece_prev: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), dtype=int))
    piece_next: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), dtype=int))
    a: np.ndarray = field(default_factory=lambda: np.zeros(0))
    one_minus_a: np.ndarray = field(default_factory=lambda: np.zeros(0))
    half_tail: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    centre_beta: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    touchdown: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    touchdown_point: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    td_coef: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    td_col: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    odd: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    kin_index: tuple = (np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    moving_ds: tuple[bool, ...] = ()
    moving_s: tuple[bool, ...] = ()
    moving_fixed: tuple[int, ...] = ()

    @property
    def n_vars(self) -> int:
        return len(self.var_keys)

    @property
    def first_piece(self) -> int:
        """Index of the first piece of step c + 1 (after the first constraint, and the
        single support on c that follows a current double support)."""
        return 2 if self.phase == "double" else 1


def _layout(shape: tuple, params: FeasibilityParams, bounds: dict, omega: float, square_half):
    """The :class:`_Layout` of ``shape`` = (phase, c, steps, ends_standing,
    starts_from_stance)."""
    phase, c, n_steps, ends_standing, starts_from_stance = shape
    if phase in ("standing", "final"):  # one constraint forever: the region is that rectangle
        return _Layout(phase, c)
    times = _time_expressions(phase, c, n_steps, params.timing_steps)
    durations = _time_bounds(times, n_steps, starts_from_stance, bounds, omega)
    pieces = _pieces(phase, c, n_steps, ends_standing, times, params.n_ds, square_half)
    return _Layout(phase, c, **times, **durations, **pieces, **_step_rows(c, n_steps, times))


def _time_expressions(phase: str, c: int, n_steps: int, timing_steps: int) -> dict:
    """Free: the end of the current phase and the phase ends of the next ``timing_steps``
    steps. Later phase ends keep their durations after the last free one (rigid tail).
    Earlier ones are past and stay."""
    last = n_steps - 1
    keys = ([(c, "ds")] if phase == "double" else []) + [(c, "s")]
    keys += [(i, k) for i in range(c + 1, min(last, c + timing_steps) + 1) for k in ("ds", "s")]
    var_keys = tuple(key for key in keys if key != (last, "s"))
    v = len(var_keys)
    ds_a, s_a = np.zeros((last + 1, v)), np.zeros((last + 1, v))
    for index, (i, kind) in enumerate(var_keys):
        (ds_a if kind == "ds" else s_a)[i, index] = 1.0
    first_tail = c + timing_steps + 1  # rigid tail: the reference time minus the last free one's
    if first_tail <= last:
        ds_a[first_tail:, v - 1] = 1.0
        s_a[first_tail:last, v - 1] = 1.0
    s_a[-1] = ds_a[-1]  # the last contact's single support end is derived from its t_ds
    return {
        "free": tuple(range(c + 1, n_steps)),
        "var_keys": var_keys,
        "ds_a": ds_a,
        "s_a": s_a,
        "ds_free": np.array([i for i, k in var_keys if k == "ds"], dtype=int),
        "s_free": np.array([i for i, k in var_keys if k == "s"], dtype=int),
        "anchor": var_keys[-1],
        "first_tail": first_tail,
        "moving_ds": tuple(bool(x) for x in ds_a.any(axis=1)),
        "moving_s": tuple(bool(x) for x in s_a.any(axis=1)),
        "moving_fixed": tuple(
            i for i in range(c + 1) if ds_a[i].any() or s_a[i].any()
        ),  # steps on the ground (up to c) with a free phase end
    }


def _time_bounds(times: dict, n_steps: int, starts_from_stance: bool, bounds, omega) -> dict:
    """(48)/(49) on every duration that ends at a free time: a past start gives a box on the
    free end (:func:`_chain_times`), a free start a pair; no free time before t⁰ (μ <= 1 of
    (51))."""
    var_keys, last = times["var_keys"], n_steps - 1
    index = {key: k for k, key in enumerate(var_keys)}
    until = var_keys[-1][0]

    def role(key):  # variable index, past time (kind, step), or None (derived, tail, none)
        if key in index:
            return index[key]
        if key == (-1, "s"):
            return ("start", -1) if starts_from_stance else None
        i, kind = key
        return (kind, i) if 0 <= i <= until and key != (last, "s") else None

    sources, pairs = [], []
    for _, _, start, end, (lo, hi) in _durations(n_steps, starts_from_stance, bounds, until):
        a, b = role(start), role(end)
        if not isinstance(b, int):
            continue  # past, or inside the rigid tail (constant durations)
        if isinstance(a, tuple):
            sources.append((b, a[0], a[1], lo, hi))
        elif isinstance(a, int):
            pairs.append((a, b, lo, hi))
    pairs = np.array(pairs, dtype=float).reshape(-1, 4)
    a, b = pairs[:, 0].astype(int), pairs[:, 1].astype(int)
    rows = 2 * np.arange(len(a))
    pair_rows = np.zeros((2 * len(a), len(var_keys)))
    pair_rows[rows, b] = pair_rows[rows + 1, b] = 1.0
    width = len(var_keys)
    return {
        "box_sources": tuple(sources),
        "box_bounded": tuple(sorted({source[0] for source in sources})),
        "pair_arrays": (a, b, np.exp(-omega * pairs[:, 2]), np.exp(-omega * pairs[:, 3])),
        "pair_rows": pair_rows,
        "pair_row_index": rows,
        "pair_flat_index": (rows * width + a, (rows + 1) * width + a),
    }


def _pieces(phase, c, n_steps, ends_standing, times, n_ds: int, square_half) -> dict:
    """Pieces of O(t) after t⁰: the first constraint, then (45) and the tail (46).

    Every later step i contributes N_ds + 1 pieces starting at (1 − a) t_s^{i−1} + a t_ds^i,
    a = 0, 1/N_ds, ..., (N_ds − 1)/N_ds, 1, centred at (1 − α) p^{i−1} + α p^i with α = a,
    or α = a/2 on the tail (46). Here the parts fixed by the shape: how the starts depend on
    θ and the centres on P_f; :func:`_build_chain` adds the plan's values.
    """
    last, ds_a, s_a = n_steps - 1, times["ds_a"], times["s_a"]
    v, n = len(times["var_keys"]), len(times["free"])
    weights = np.zeros((n_steps, n))
    weights[c + 1 :] = np.eye(n)
    node_a, centre_w = [np.zeros(v)], [np.zeros(n)]
    if phase == "double":  # single support on contact c, already on the ground
        node_a.append(ds_a[c])
        centre_w.append(weights[c])
    i = np.arange(c + 1, last + 1)
    a = np.append(np.arange(n_ds) / n_ds, 1.0)
    alpha = np.tile(a, (len(i), 1))
    if ends_standing and len(i):
        alpha[-1] *= 0.5
    b, beta = (1 - a)[None, :, None], (1 - alpha)[:, :, None]
    later_a = b * s_a[i - 1, None] + a[None, :, None] * ds_a[i, None]
    later_w = beta * weights[i - 1, None] + alpha[:, :, None] * weights[i, None]
    return {
        "node_a": np.vstack([node_a, later_a.reshape(alpha.size, v)]),
        "centre_w": np.vstack([centre_w, later_w.reshape(alpha.size, n)]),
        "piece_prev": (i - 1)[:, None],
        "piece_next": i[:, None],
        "a": a,
        "one_minus_a": 1 - a,
        "half_tail": np.tile(square_half, (alpha.size, 1)),
        "centre_beta": beta[0] if len(i) else np.zeros((0, 1)),
    }


def _step_rows(c: int, n_steps: int, times: dict) -> dict:
    """Index arrays of (52) (the touchdown of each free contact, at t_s^{i−1}) and of the
    (29) rows R(ψ^{i−1})ᵀ (p^i − p^{i−1}): per free contact k, the 2 × 2 block R(ψ^{i−1})ᵀ on
    its own columns and −R(ψ^{i−1})ᵀ on the previous free contact's (from k = 1)."""
    n = n_steps - 1 - c
    touchdown = np.arange(c, n_steps - 1)  # contact i lands at t_s^{i−1}
    k = np.arange(n)
    rows = [2 * k, 2 * k, 2 * k + 1, 2 * k + 1]  # entries (0, 0), (0, 1), (1, 0), (1, 1)
    cols = [2 * k, 2 * k + 1, 2 * k, 2 * k + 1]
    rows += [r[1:] for r in rows]
    cols += [q[1:] - 2 for q in cols]
    td_coef = times["s_a"][touchdown]
    td_col = td_coef.argmax(axis=1) if td_coef.size else np.zeros(n, dtype=int)
    if not np.array_equal(td_coef, np.eye(td_coef.shape[1])[td_col]):  # by construction
        raise AssertionError("a touchdown time is not one free phase end")
    return {
        "touchdown": touchdown,
        "touchdown_point": touchdown + 2,
        "td_coef": td_coef,
        "td_col": td_col,
        "odd": k % 2 == 1,
        "kin_index": (np.concatenate(rows), np.concatenate(cols)),
    }


@dataclass(eq=False, slots=True)
class _Chain:
    """The plan at t⁰ as functions of the decision variables: its :class:`_Layout` and the
    plan's values.

    Times: θ (V,) are the free phase ends [s]; plan time ``(i, "ds"|"s")`` is
    ``const + coef @ θ`` (``ds_c``, ``ds_a``, ``s_c``, ``s_a``). Positions: the ``free``
    steps (n,). Pieces k = 0..P−1 of O(t): start ``node_c[k] + node_a[k] @ θ`` (piece k
    ends where k+1 starts, the last one never), half sizes ``half[k]`` in the N̄ frame,
    centre ``centre_c[k] + centre_w[k] @ P_f``. ``box``: per variable [earliest, latest] [s].
    """

    layout: _Layout
    located: tuple[str, int | None]
    t0: float
    yaw: float
    normals: np.ndarray
    first_centre: np.ndarray
    first_half: np.ndarray
    ds_c: np.ndarray
    s_c: np.ndarray
    node_c: np.ndarray
    half: np.ndarray
    centre_c: np.ndarray
    box: list
    half4: np.ndarray | None = None  # ½(dx, dy, dx, dy) of every piece (P, 4), once needed
    normals_t: np.ndarray | None = None  # N̄ᵀ (a view)
    normals3: np.ndarray | None = None  # N̄[:, None, :] (4, 1, 2) (a view)

    phase = property(lambda self: self.layout.phase)
    support = property(lambda self: self.layout.support)
    free = property(lambda self: self.layout.free)
    var_keys = property(lambda self: self.layout.var_keys)
    n_vars = property(lambda self: self.layout.n_vars)
    ds_a = property(lambda self: self.layout.ds_a)
    s_a = property(lambda self: self.layout.s_a)
    node_a = property(lambda self: self.layout.node_a)
    centre_w = property(lambda self: self.layout.centre_w)


def _build_chain(plan: FootstepPlan, t0: float, solver: FeasibilitySolver) -> _Chain:
    """Locate the phase at t⁰, the first constraint, then the plan's values on the layout of
    its shape: the times (:func:`_chain_times`) and the pieces' starts, sizes and centres."""
    zmp_half = solver.zmp_half
    located = phase, c = _locate(plan, t0)
    steps = plan.steps
    if phase == "standing":
        stance = plan.final_stance() if steps else plan.stance
        first = double_support_rectangle(stance.left, stance.right, zmp_half)
    elif phase == "single" or phase == "final":
        pose = steps[c].pose
        first = (pose.xy, pose.yaw_rad, zmp_half.copy())
    else:
        first = double_support_rectangle(_previous_pose(plan, c), steps[c].pose, zmp_half)
    if phase == "double" and c == len(steps) - 1 and plan.ends_standing:
        phase = "final"  # the last double support, then standing on the same two soles
    layout = solver._layout((phase, c, len(steps), plan.ends_standing, plan.starts_from_stance))
    yaw, first_centre, first_half = float(first[1]), np.asarray(first[0], dtype=float), first[2]
    normals, normals_t, normals3 = solver._normals(yaw)
    first_half = np.asarray(first_half)
    if phase in ("standing", "final"):
        empty = np.zeros(0)
        return _Chain(
            layout, located, t0, yaw, normals, first_centre, first_half, empty, empty,
            np.array([t0]), first_half[None], first_centre[None], [],
            normals_t=normals_t, normals3=normals3,
        )  # fmt: skip
    ds_c, s_c, box = _chain_times(layout, plan, t0)
    k0 = layout.first_piece
    node_c = np.empty(len(layout.node_a))
    node_c[0] = t0
    half = np.empty((len(node_c), 2))
    half[0], half[k0:] = first_half, layout.half_tail
    centre_c = np.zeros((len(node_c), 2))
    centre_c[0] = first_centre
    xy_c = first_centre if phase == "single" else steps[c].xy  # single: the same sole
    if k0 == 2:  # single support on contact c, already on the ground, after the current DS
        node_c[1] = ds_c[c]
        half[1] = inscribed_half_size(zmp_half, steps[c].pose.yaw_rad - yaw)
        centre_c[1] = xy_c
    # (43): later pieces start at (1 − a) t_s^{i−1} + a t_ds^i; only contact c is fixed there
    later = layout.one_minus_a * s_c[layout.piece_prev] + layout.a * ds_c[layout.piece_next]
    node_c[k0:] = later.ravel()
    centre_c[k0 : k0 + len(layout.centre_beta)] = layout.centre_beta * xy_c
    return _Chain(
        layout, located, t0, yaw, normals, first_centre, first_half, ds_c, s_c, node_c, half,
        centre_c, box, normals_t=normals_t, normals3=normals3,
    )  # fmt: skip


def _chain_times(layout: _Layout, plan: FootstepPlan, t0: float):
    """The constants ``ds_c``, ``s_c`` of the plan's times (``const + coef @ θ``) and the box
    [earliest, latest] [s] of each variable from (48) on durations that start in the past."""
    ds_c, s_c = plan.phase_times()
    reference = {"ds": ds_c.tolist(), "s": s_c.tolist()}  # the reference times [s]
    i_a, k_a = layout.anchor
    anchor_s = reference[k_a][i_a]
    ds_c[layout.ds_free], s_c[layout.s_free] = 0.0, 0.0  # the variables themselves
    last = len(ds_c) - 1
    if layout.first_tail <= last:
        ds_c[layout.first_tail :] -= anchor_s
        s_c[layout.first_tail : last] -= anchor_s
    held = 0.0 if plan.ends_standing else plan.steps[-1].t_s_s - plan.steps[-1].t_ds_s
    s_c[-1] = ds_c[-1] + held
    earliest = t0 + _MIN_REMAINING_S
    box = [[earliest, math.inf] for _ in range(layout.n_vars)]
    for b, kind, i, lo, hi in layout.box_sources:
        start = float(plan.start_s) if kind == "start" else reference[kind][i]
        box[b][0], box[b][1] = max(box[b][0], start + lo), min(box[b][1], start + hi)
    for b in layout.box_bounded:  # the others are [earliest, inf]
        limits = box[b]
        limits[1] = max(limits[1], limits[0])  # an overdue current phase ends now
    return ds_c, s_c, box


def _theta(chain: _Chain, plan: FootstepPlan) -> np.ndarray:
    """The plan's values of the free phase ends [s]."""
    steps = plan.steps
    return np.array([steps[i].t_ds_s if k == "ds" else steps[i].t_s_s for i, k in chain.var_keys])


def _free_xy(chain: _Chain, plan: FootstepPlan) -> np.ndarray:
    """The plan's positions of the free contacts (n, 2) [m]."""
    return plan.points_xy()[2 + len(plan.steps) - len(chain.free) :]


def _locate(plan: FootstepPlan, t0: float) -> tuple[str, int | None]:
    """The phase at t⁰, as :meth:`FootstepPlan.contacts_at`: ``standing`` (no plan, or
    after its end), ``double`` onto contact c (also while standing before the plan starts),
    ``single`` on c, or ``final``: on the last contact forever."""
    steps = plan.steps
    if not steps or t0 >= plan.end_s:
        return "standing", None
    if plan.starts_from_stance and t0 < steps[0].t_ds_s:
        return "double", 0
    last = len(steps) - 1
    for i in range(1, last + 1):
        if t0 < steps[i - 1].t_s_s:
            return "single", i - 1
        if t0 < steps[i].t_ds_s:
            return "double", i
    return "final", last


def _previous_pose(plan: FootstepPlan, c: int) -> SolePose:
    if c == 0:
        return plan.stance.sole(plan.steps[0].foot.other)
    return plan.steps[c - 1].pose


def _durations(n_steps: int, starts_from_stance: bool, bounds: dict, until: int | None = None):
    """(step, phase, start key, end key, (min, max)) of every duration bounded by (48), of
    steps up to ``until`` (all by default); key (−1, "s") is the plan's start. The last
    contact has no single support (it is the final stance, or held)."""
    last = n_steps - 1
    out = []
    for i in range(min(last, last if until is None else until) + 1):
        before = (i - 1, "s") if i > 0 or starts_from_stance else None
        if before is not None:
            out.append((i, "double_support", before, (i, "ds"), bounds["double_support"]))
        if i != last:
            out.append((i, "single_support", (i, "ds"), (i, "s"), bounds["single_support"]))
            if before is not None:
                out.append((i, "step", before, (i, "s"), bounds["step"]))
    return out


def _duration_bounds(steps) -> dict[str, tuple[float, float]]:
    """(48) as {phase: (min [s], max [s])}, checked: 0 < min <= max, and consistent (some
    double support leaves room for a single support inside the step bounds)."""
    bounds = {
        "double_support": (steps.double_support_min_s, steps.double_support_max_s),
        "single_support": (steps.single_support_min_s, steps.single_support_max_s),
        "step": (steps.step_min_s, steps.step_max_s),
    }
    for phase, (lo, hi) in bounds.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise FeasibilityError(
                f"{phase} duration bounds must satisfy 0 < min <= max (got [{lo}, {hi}] s)"
            )
    (ds_lo, ds_hi), (ss_lo, ss_hi), (st_lo, st_hi) = (bounds[p] for p in _PHASES)
    if max(ds_lo, st_lo - ss_hi) > min(ds_hi, st_hi - ss_lo):
        raise FeasibilityError(
            f"inconsistent duration bounds: no double support in [{ds_lo}, {ds_hi}] s leaves "
            f"a single support in [{ss_lo}, {ss_hi}] s inside a step of [{st_lo}, {st_hi}] s"
        )
    return bounds
