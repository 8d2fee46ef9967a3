"""Result types of the hierarchical QP cascade."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

__all__ = ["LevelQp", "LevelResult", "HqpResult"]


@dataclass(frozen=True, eq=False)
class LevelQp:
    """One level's QP as solved (Eqs. 10, 11, in the rotated nullspace basis).

    Over x = [u (rank); p_flat (num_p - rank); v (num_v)]: minimise
    0.5 x' diag(hessian_diagonal) x + linear' x + constant subject to A x <= c.
    The free directions of the higher levels are split by the level's equalities
    into ``rank`` ranked ones and flat ones (zero curvature); u = T p_ranked are the
    ranked coordinates scaled by the equalities (T = ``ranked_factor``, upper
    triangular; None: the identity), which makes the Hessian diagonal; v are the
    slacks of the level's own inequalities. ``row_ids``: the global index (over all
    levels' inequality rows) of each row of A.

    `HierarchicalQpSolver.level_program` makes it a MathematicalProgram over the
    orthonormal coordinates x_p = [p_ranked; p_flat; v] (`program_data`; Hessian
    T' diag(h) T on p_ranked), which every solver handles well; `from_program` maps
    that program's solution back to x.
    """
    hessian_diagonal: np.ndarray
    linear: np.ndarray
    constant: float
    A: np.ndarray
    c: np.ndarray
    num_p: int
    num_v: int
    rank: int
    row_ids: np.ndarray
    ranked_factor: Optional[np.ndarray] = None

    def cost(self, x: np.ndarray) -> float:
        """The level's cost ||v||^2 + ||w||^2 at x (the QP objective)."""
        return float(0.5 * x @ (self.hessian_diagonal * x) + self.linear @ x + self.constant)

    def program_data(self):
        """(Q, b, A_p): the QP over x_p, min 0.5 x_p' Q x_p + b' x_p + constant
        s.t. A_p x_p <= c, the same QP as over x = `from_program` (x_p)."""
        h, b, A = self.hessian_diagonal, self.linear, self.A
        Q = np.diag(h)
        T, r = self.ranked_factor, self.rank
        if T is None or T.size == 0 or r == 0:
            return Q, b, A
        Q[:r, :r] = T.T @ (h[:r, None] * T)
        b = b.copy()
        b[:r] = T.T @ b[:r]
        A = A.copy()
        A[:, :r] = self.A[:, :r] @ T
        return Q, b, A

    def from_program(self, x_program: np.ndarray) -> np.ndarray:
        """x (the level coordinates) of a point x_p of the program of `program_data`."""
        x = np.array(x_program, dtype=float)
        T, r = self.ranked_factor, self.rank
        if T is not None and T.size and r:
            x[:r] = T @ x[:r]
        return x


@dataclass
class LevelResult:
    """Outcome of one priority level.

    ``inequality_slack`` (v_i*, >= 0, zero where the row holds), ``equality_residual``
    (w_i* = W_i (B_i y + b_i)) and ``cost`` (||v_i*||^2 + ||w_i*||^2) are evaluated at the
    FINAL y of the cascade, i.e. at what the controller applies.  ``optimal_cost`` is the
    same quantity at the level's own solution y_i*; ``cost - optimal_cost`` is how much the
    lower levels worsened this level (bounded by the solver's slack tolerance).

    ``status`` is one of

    * ``"solved"``: the active-set method reached a KKT point of the level's QP
      (``solver`` is ``"active_set"``);
    * ``"solved_fallback"``: it did not (iteration cap or a singular working set), and
      the level's MathematicalProgram was solved by the fallback backend;
    * ``"trivial"``: nothing to optimise (no rows, or no row depends on the free nullspace);
    * ``"determined"``: the nullspace of the higher levels' equalities is empty, y is fully
      determined, the level was not solved and is reported at the final y;
    * ``"failed"``: the fallback backend failed at this level too (see ``message``);
    * ``"skipped"``: below a failed level; reported at the returned y.
    """

    index: int
    name: str
    status: str
    inequality_slack: np.ndarray
    equality_residual: np.ndarray
    cost: float
    optimal_cost: float
    solve_time: float = 0.0
    rank: int = 0
    nullspace_dim: int = 0
    solver: str = ""
    iterations: Optional[int] = None
    message: str = ""
    qp: Optional[LevelQp] = None

    @property
    def success(self) -> bool:
        return self.status not in ("failed", "skipped")

    @property
    def max_inequality_slack(self) -> float:
        s = self.inequality_slack
        return float(s.max()) if s.size else 0.0

    @property
    def equality_residual_norm(self) -> float:
        w = self.equality_residual
        return math.sqrt(w @ w)  # np.linalg.norm's formula without its wrapper

    @property
    def cost_drift(self) -> float:
        """cost at the final y minus the level's own optimal cost (>= 0 up to tolerances)."""
        return float(self.cost - self.optimal_cost)


@dataclass
class HqpResult:
    """Outcome of :meth:`HierarchicalQpSolver.solve`.

    On a backend failure at level r, ``y`` is the solution of the levels above
    (y*_{r-1}), ``success`` is False, ``failed_level`` is r and ``status`` names it.
    """

    y: np.ndarray
    levels: List[LevelResult]
    success: bool
    status: str
    solve_time: float
    failed_level: Optional[int] = None
    backend: str = ""
    program_builds: int = 0
    timings: dict = field(default_factory=dict)
    #: the working sets to pass as ``warm_start`` to the next call (`HqpWarmStart`)
    warm_start: object = None
    #: per level, the solution x = [p; v] of its QP (``levels[r].qp``), or None
    level_solutions: list = field(default_factory=list)
    #: per level, always (also without ``levels``): status, ||v*||, ||w*|| at the final y
    level_names: list = field(default_factory=list)
    level_status: list = field(default_factory=list)
    inequality_slack_norms: Optional[np.ndarray] = None
    equality_residual_norms: Optional[np.ndarray] = None

    def stats(self) -> List[dict]:
        """Per-level residual/slack statistics as plain dicts (for logging/diagnostics)."""
        return [
            dict(index=lv.index, name=lv.name, status=lv.status, cost=lv.cost,
                 optimal_cost=lv.optimal_cost, cost_drift=lv.cost_drift,
                 max_inequality_slack=lv.max_inequality_slack,
                 num_violated_inequalities=int(np.count_nonzero(lv.inequality_slack > 0)),
                 equality_residual_norm=lv.equality_residual_norm, rank=lv.rank,
                 nullspace_dim=lv.nullspace_dim, solve_time=lv.solve_time,
                 solver=lv.solver, iterations=lv.iterations)
            for lv in self.levels
        ]

    def summary(self) -> str:
        """A human-readable table of :meth:`stats`."""
        lines = [f"HQP {self.status} ({self.backend}, {1e3 * self.solve_time:.3f} ms)",
                 f"{'#':>2} {'name':<16} {'status':<18} {'cost':>11} {'drift':>9} "
                 f"{'max v':>9} {'|w|':>9} {'rank':>4} {'null':>4} {'ms':>7}"]
        for s in self.stats():
            lines.append(
                f"{s['index']:>2} {s['name'][:16]:<16} {s['status']:<18} {s['cost']:>11.4g} "
                f"{s['cost_drift']:>9.2g} {s['max_inequality_slack']:>9.3g} "
                f"{s['equality_residual_norm']:>9.3g} {s['rank']:>4} {s['nullspace_dim']:>4} "
                f"{1e3 * s['solve_time']:>7.3f}")
        return "\n".join(lines)

    def __getitem__(self, index: int) -> LevelResult:
        return self.levels[index]
