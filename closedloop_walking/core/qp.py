"""A dense QP, ``min ½ xᵀHx + gᵀx  s.t.  Ax = b,  l <= Cx <= u``, solved by proxsuite with
the workspace kept across calls (warm start), and the error that carries a failed problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import proxsuite

_UNBOUNDED = 1e20
_max_reduce = np.maximum.reduce  # np.max without its Python wrapper (the same reduction)
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_MAX_ITER_REACHED = proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
_DAQP = []  # the daqp module, imported on first use (only the solvers that use it pay for it)


def _daqp():
    if not _DAQP:
        import daqp  # noqa: PLC0415

        _DAQP.append(daqp)
    return _DAQP[0]


@dataclass(frozen=True)
class QpProblem:
    """Matrices of one QP; ``save``/``load`` as ``.npz`` for regression tests."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741 - the solver's name for the lower bound
    u: np.ndarray

    def save(self, path: str | Path) -> None:
        np.savez(path, H=self.H, g=self.g, A=self.A, b=self.b, C=self.C, l=self.l, u=self.u)

    @staticmethod
    def load(path: str | Path) -> QpProblem:
        with np.load(path) as data:
            return QpProblem(**{key: data[key] for key in ("H", "g", "A", "b", "C", "l", "u")})

    def residual(self, x: np.ndarray) -> float:
        """Largest violation of the constraints at ``x``."""
        eq = _max_reduce(np.abs(self.A @ x - self.b), axis=None, initial=0.0)
        cx = self.C @ x
        below, above = np.maximum(self.l - cx, 0.0), np.maximum(cx - self.u, 0.0)
        ineq = _max_reduce(below + above, axis=None, initial=0.0)
        return float(max(eq, ineq))


class InfeasibleQpError(RuntimeError):
    """The solver found no solution; ``problem`` is the QP it was given."""

    def __init__(self, message: str, problem: QpProblem, status: str, residual: float):
        super().__init__(f"{message}: {status}, constraint residual {residual:.3g}")
        self.problem = problem
        self.status = status
        self.residual = residual


class DenseQp:
    """proxsuite's dense solver with fixed dimensions, warm-started from the last solution."""

    def __init__(
        self,
        n: int,
        n_eq: int,
        n_in: int,
        eps_abs: float = 1e-9,
        tolerance: float = 1e-7,
        max_iter: int = 200,
    ):
        self.n, self.n_eq, self.n_in = n, n_eq, n_in
        self.tolerance = tolerance
        self.dual_tolerance = 1e-5
        self._qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        self._qp.settings.eps_abs = eps_abs
        self._qp.settings.eps_rel = 0.0
        self._qp.settings.max_iter = max_iter  # well-posed problems converge in < 20
        self._qp.settings.max_iter_in = min(max_iter, 50)  # bounds the cost of a failure
        self._qp.settings.verbose = False
        self._initialized = False

    def solve(self, problem: QpProblem, name: str = "QP") -> np.ndarray:
        """Solve ``problem``; raise :class:`InfeasibleQpError` unless solved within tolerance."""
        p = problem
        lower = np.maximum(p.l, -_UNBOUNDED)
        upper = np.minimum(p.u, _UNBOUNDED)
        if not self._initialized:
            # a cold start: asking proxsuite to warm start before any solve crashes it
            self._qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            self._qp.init(p.H, p.g, p.A, p.b, p.C, lower, upper)
        else:
            self._qp.update(p.H, p.g, p.A, p.b, p.C, lower, upper)
        self._qp.solve()
        if not self._initialized:
            self._qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
            self._initialized = True
        results = self._qp.results
        info = results.info
        status = info.status
        x = np.array(results.x)
        finite = _all_finite(x)
        # proxsuite's primal residual is QpProblem.residual's, computed by the solver (the
        # two agree to ~1e-15 on the IS-MPC's and the whole-body QPs); NaN fails below
        residual = info.pri_res if finite else float("inf")
        # proxsuite may stop at its iteration cap with a feasible, practically optimal point
        # (dual residual ~1e-7 on the IS-MPC's scale): use it; anything else is a failure.
        solved = status == _SOLVED or (
            status == _MAX_ITER_REACHED and info.dua_res <= self.dual_tolerance
        )
        if status != _SOLVED:
            self._initialized = False  # the workspace is in a poor state: next problem cold
        if not (solved and residual <= self.tolerance):
            residual = p.residual(x) if finite else float("inf")
            raise InfeasibleQpError(f"{name} failed", p, str(status).split(".")[-1], residual)
        return x

    def reset(self) -> None:
        """Start the next problem cold, with a new preconditioner. Call it when the problem
        changes scale (the preconditioner of ``init`` is kept by warm updates: kept across
        the IS-MPC's standing/walking switch it costs ~30x more iterations)."""
        self._initialized = False

    @property
    def last_iterations(self) -> int:
        return int(self._qp.results.info.iter)


def _all_finite(x: np.ndarray) -> bool:
    """Every entry finite: a finite sum has finite terms (a sum that overflows falls to the
    check per entry)."""
    return math.isfinite(np.add.reduce(x)) or bool(np.isfinite(x).all())


class ActiveSetQp:
    """DAQP's dual active-set method for small, strictly convex QPs (``H`` positive definite).

    An active-set method ends on the exact optimum of its final working set (no tolerance
    trade-off, no iteration cap to tune) and is a pure function of the problem: the same QP
    gives the same bits in any process. For the feasibility solver's QPs (up to ~50
    variables, slack weights 1e6 next to timing weights 1e-4) it takes ~25 µs where
    proxsuite's proximal method took from 0.1 ms to 100 ms, warm or cold.
    """

    _DAQP_INF = 1e30
    _EQUALITY = 5  # DAQP's sense flag of an equality row
    _OPTIMAL = (1, 2)  # optimal, soft optimal

    def __init__(self, iter_limit: int = 1000):
        self.iter_limit = iter_limit
        self.last_iterations = 0

    def solve(self, problem: QpProblem, name: str = "QP") -> np.ndarray:
        """Solve ``problem``; raise :class:`InfeasibleQpError` unless DAQP reports it optimal."""
        p = problem
        rows = np.vstack([p.A, p.C]) if len(p.b) else p.C
        upper = np.concatenate([p.b, np.minimum(p.u, self._DAQP_INF)])
        lower = np.concatenate([p.b, np.maximum(p.l, -self._DAQP_INF)])
        sense = np.zeros(len(upper), dtype=np.int32)
        sense[: len(p.b)] = self._EQUALITY
        return self.solve_rows(p.H, p.g, np.ascontiguousarray(rows), lower, upper, sense, name, p)

    def solve_rows(
        self,
        H: np.ndarray,  # noqa: N803 - the QP's name for the Hessian
        g: np.ndarray,
        rows: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        sense: np.ndarray,
        name: str = "QP",
        problem: QpProblem | None = None,
    ) -> np.ndarray:
        """``min ½ xᵀHx + gᵀx  s.t.  lower <= rows x <= upper`` already in DAQP's form, passed
        as they are (no copy: C-contiguous float64, bounds within ±1e30, ``sense`` int32 with
        DAQP's flags, 0 for an inequality); DAQP changes none of them, so a caller can keep
        them preallocated. A failure carries ``problem``, by default a copy of these arrays
        as an inequality QP (a caller's workspace is overwritten by its next QP)."""
        daqp = _daqp()
        x, _, flag, info = daqp.solve(H, g, rows, upper, lower, sense, iter_limit=self.iter_limit)
        self.last_iterations = int(info["iterations"])
        x = np.asarray(x, dtype=float)
        if flag not in self._OPTIMAL or not _all_finite(x):
            if problem is None:
                empty = np.zeros((0, len(g)))
                problem = QpProblem(
                    H.copy(), g.copy(), empty, np.zeros(0), rows.copy(), lower.copy(), upper.copy()
                )
            residual = problem.residual(x) if np.isfinite(x).all() else float("inf")
            raise InfeasibleQpError(f"{name} failed", problem, f"DAQP exit flag {flag}", residual)
        return x
