"""ActiveSetQp (DAQP) against QPs with known solutions."""

import numpy as np
import pytest

from closedloop_walking.core.qp import ActiveSetQp, InfeasibleQpError, QpProblem


def _problem(h, g, a=None, b=None, c=None, lower=None, upper=None) -> QpProblem:
    n = len(g)
    a = np.zeros((0, n)) if a is None else np.atleast_2d(a)
    b = np.zeros(0) if b is None else np.atleast_1d(b)
    c = np.zeros((0, n)) if c is None else np.atleast_2d(c)
    lower = np.full(len(c), -1e20) if lower is None else np.asarray(lower, dtype=float)
    upper = np.full(len(c), 1e20) if upper is None else np.asarray(upper, dtype=float)
    return QpProblem(np.asarray(h, float), np.asarray(g, float), a, b, c, lower, upper)


def test_box_constrained_least_squares_is_the_clip():
    """min ‖x − a‖² s.t. l <= x <= u is clip(a, l, u)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        target = rng.normal(size=5) * 2.0
        lower, upper = -np.abs(rng.normal(size=5)), np.abs(rng.normal(size=5))
        x = ActiveSetQp().solve(_problem(2 * np.eye(5), -2 * target, c=np.eye(5),
                                         lower=lower, upper=upper))  # fmt: skip
        np.testing.assert_allclose(x, np.clip(target, lower, upper), atol=1e-12)


def test_equality_constrained_least_squares_is_the_projection():
    """min ‖x − a‖² s.t. 1ᵀx = s: x = a + (s − 1ᵀa)/n · 1 (projection on a hyperplane)."""
    target, total = np.array([1.0, -3.0, 0.5, 2.0]), 0.3
    x = ActiveSetQp().solve(_problem(2 * np.eye(4), -2 * target, a=np.ones(4), b=total))
    np.testing.assert_allclose(x, target + (total - target.sum()) / 4, atol=1e-12)


def test_one_active_inequality_matches_the_kkt_solution():
    """min ½xᵀHx + gᵀx s.t. cᵀx >= d with the unconstrained optimum outside: the KKT system
    with the row active."""
    h = np.array([[4.0, 1.0], [1.0, 2.0]])
    g = np.array([1.0, 1.0])
    c, d = np.array([1.0, 1.0]), 2.0
    kkt = np.block([[h, -c[:, None]], [c[None, :], np.zeros((1, 1))]])
    expected = np.linalg.solve(kkt, np.concatenate([-g, [d]]))[:2]
    x = ActiveSetQp().solve(_problem(h, g, c=c, lower=[d]))
    np.testing.assert_allclose(x, expected, atol=1e-12)


def test_the_same_problem_gives_the_same_bits():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 6))
    problem = _problem(m @ m.T + np.eye(6), rng.normal(size=6), c=rng.normal(size=(8, 6)),
                       lower=-np.ones(8), upper=np.ones(8))  # fmt: skip
    first = ActiveSetQp().solve(problem)
    assert all(np.array_equal(first, ActiveSetQp().solve(problem)) for _ in range(5))


def test_an_infeasible_problem_raises_with_the_problem():
    """x >= 1 and x <= −1 together: no solution, the error carries the QP."""
    problem = _problem([[2.0]], [0.0], c=[[1.0], [1.0]], lower=[1.0, -1e20], upper=[1e20, -1.0])
    with pytest.raises(InfeasibleQpError) as error:
        ActiveSetQp().solve(problem, "test QP")
    assert error.value.problem is problem and "test QP" in str(error.value)
