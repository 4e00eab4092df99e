"""The data of one block coordinate descent solve of the feasibility solver: its QP
workspaces, its reference problem and its iterates (Sec. IV-D, (51)-(52))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from closedloop_walking.core.feasibility_chain import _Chain
from closedloop_walking.core.qp import ActiveSetQp


@dataclass
class _Workspace:
    """One QP size: its solver and matrices (constant blocks filled once), in DAQP's form
    (``lower <= c x <= upper``, ``sense`` 0: inequalities), passed to it without copies;
    ``h_diag`` is a view of the diagonal of ``h``. Both QPs of a block (stages 0 and 2, 1
    and 3) share one: ``owner`` is the :class:`_Problem` whose constant rows (bounds, (29),
    (49)) it holds, written by its first QP; ``views``: the QP's own views of its blocks."""

    qp: ActiveSetQp
    h: np.ndarray
    g: np.ndarray
    c: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    sense: np.ndarray
    h_diag: np.ndarray
    owner: object = None
    views: tuple = ()


@dataclass(eq=False, slots=True)
class _Problem:
    """Reference and constant data of one BCD solve; n free contacts, V free times."""

    chain: _Chain
    target: np.ndarray  # N̄ p_u (4,)
    target_list: list  # the same, as floats
    m_hat: np.ndarray  # reference μ of the free times (V,)
    m_hat_list: list  # the same, as floats
    xy_hat: np.ndarray  # reference positions (n, 2) [m]
    steps_hat: _Steps  # the reference positions as the start of the BCD
    td_scale: np.ndarray  # the one non-zero of each row of td_r: td_r @ μ = td_scale μ[td_col]
    td_col: np.ndarray  # its column in each row (the layout's)
    neg_td_r: np.ndarray  # −td_r; td_r @ μ: μ of the touchdown of each free contact (n, V)
    f_hat: np.ndarray  # reference max(1 − μ^{i,0}/μ^{i−1,0}, f_min) of (52) (n,)
    f_min: float  # 1 − e^{−ω T_min}, T_min = _STEP_WEIGHT_MIN_T_S: the floor of f and f̂
    m_lo: np.ndarray  # lower bounds on μ from the boxes on the times (V,)
    m_hi: np.ndarray  # upper bounds (V,)
    kin_rows: np.ndarray  # (29) rows on the positions (2n, 2n)
    kin_lower: np.ndarray  # (2n,) [m]
    kin_upper: np.ndarray  # (2n,) [m]
    # timings QP blocks fixed by the reference (μ̂ scales ν = μ / μ̂), built once per solve
    nu_box: np.ndarray  # (2, V)
    pair_rows: np.ndarray  # (49) (2 pairs, V)
    time_h: np.ndarray  # (V,): the diagonal Hessian of the μ terms of (51) in ν
    time_g: np.ndarray  # (V,)
    td_before: np.ndarray  # td_r shifted (n, V)
    step_k: np.ndarray  # K_s / f̂² (n,)
    neg_xy_hat: np.ndarray  # −P̂_f flattened (2n,) [m]


@dataclass(eq=False, slots=True)
class _Iterate:
    """The free phase ends θ [s] of one BCD iterate and what (44), (51) and (52) need of
    them, computed once for the QPs, the line searches and the region that use them: μ of
    the free ends ``m``, of the piece starts ``mu`` and Δμ_k ``dmu``, the step weights
    K_s^i (1 − μ^{i,0}/μ^{i−1,0})², the timing terms of (51), and Σ_k Δμ_k of the pieces'
    half sizes, centre constants and centre weights (O_u of (44) is affine in P_f)."""

    theta: np.ndarray
    m: np.ndarray
    mu: np.ndarray
    dmu: np.ndarray
    weights: np.ndarray
    time_cost: float
    half: np.ndarray
    centre_c: np.ndarray
    centre_w: np.ndarray
    td: np.ndarray  # μ^{i,0} of the touchdown of each free contact (n,)
    before: np.ndarray  # μ^{i−1,0}: that of the one before (1, t⁰, for the first) (n,)
    f0: np.ndarray  # 1 − μ^{i,0}/μ^{i−1,0} before the floor (n,)


@dataclass(eq=False, slots=True)
class _Steps:
    """The step positions P_f (n, 2) [m] of one BCD iterate and ‖p_f^i − p̂_f^i‖² (n,) [m²]
    of (51), which the timings QP and its line search read for every candidate."""

    xy: np.ndarray
    squares: np.ndarray
    centres: np.ndarray | None = None  # the pieces' centres (P, 2) [m], once a QP needs them
