"""The numpy cascade the compiled core (hid_drake/core/cascade.cpp) was ported from:
a test and benchmark oracle only, not part of the library. Herzog et al. 2014,
Sect. II-B (Eqs. 5-11).

One algorithm per level, one acceptance test, one fallback; see the package
docstring (``hid_drake/hqp/__init__.py``) for the math and the tolerances.
"""

from __future__ import annotations

import math
import time
from typing import Dict, Optional, Sequence

import numpy as np
from pydrake.solvers import MathematicalProgram

from hid_drake.hqp.backends import Backend
from hid_drake.hqp.level import Level, ValidatedLevel, trusted_level, validate_level
from hid_drake.hqp.result import HqpResult, LevelQp, LevelResult
# the warm start and the level programs are the library's own (only the algorithm is old)
from hid_drake.hqp.solver import HqpWarmStart, _LevelProgram

__all__ = ["HierarchicalQpSolver"]

_perf = time.perf_counter


class HierarchicalQpSolver:
    """Strictly prioritised least-squares solution of a stack of :class:`Level` s.

    Args:
        num_variables: n, the size of y.
        rank_tolerance: a singular value s_i of W_r B_r Z_{r-1} counts in the rank iff
            s_i > rank_tolerance * max(s_max, 1); the rest stays in the nullspace.
        slack_tolerance: carried inequalities (Eq. 9) hold V(Ay + a) <= v* + tol with
            tol = slack_tolerance * (1 + |V a|); an own row with v* above that becomes
            an equality of the lower levels (it cannot leave its bound without raising
            its level's optimal cost).
        kkt_tolerance: the one tolerance of the active-set method and of its
            acceptance test (relative feasibility and multiplier sign).
        max_iterations: working-set changes per level before the fallback solves it.
        fallback: QP backend (a Drake solver) of the level's MathematicalProgram
            when the active-set method does not reach a KKT point: "clarabel".
        fallback_options: solver options overriding those of ``fallback``.
    """

    def __init__(self, num_variables: int, *, rank_tolerance: float = 1e-9,
                 slack_tolerance: float = 1e-8, kkt_tolerance: float = 1e-9,
                 max_iterations: int = 100, fallback: str = "clarabel",
                 fallback_options: Optional[Dict[str, object]] = None):
        n = int(num_variables)
        if n <= 0:
            raise ValueError(f"num_variables must be positive, got {num_variables}")
        for name, value in (("rank_tolerance", rank_tolerance),
                            ("kkt_tolerance", kkt_tolerance)):
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive, got {value}")
        if not (slack_tolerance >= 0 and math.isfinite(slack_tolerance)):
            raise ValueError(f"slack_tolerance must be >= 0, got {slack_tolerance}")
        if int(max_iterations) < 1:
            raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
        self.num_variables = n
        self.rank_tolerance = float(rank_tolerance)
        self.slack_tolerance = float(slack_tolerance)
        self.kkt_tolerance = float(kkt_tolerance)
        self.max_iterations = int(max_iterations)
        self.fallback = Backend(fallback, fallback_options)
        # Scratch: programs built once per shape; their coefficients are overwritten
        # before every use, so they never carry information from one call to the next.
        self._programs: Dict[tuple, _LevelProgram] = {}
        self.num_program_builds = 0

    # ------------------------------------------------------------------ programs
    def level_program(self, qp: LevelQp) -> MathematicalProgram:
        """The MathematicalProgram of a level (``result.levels[r].qp``), with the
        level's coefficients: to inspect it or solve it with any Drake solver."""
        return self._program(qp).prog

    def _program(self, qp: LevelQp) -> _LevelProgram:
        key = (qp.hessian_diagonal.size, qp.A.shape[0])
        program = self._programs.get(key)
        if program is None:
            program = self._programs[key] = _LevelProgram(*key)
            self.num_program_builds += 1
        program.update(np.diag(qp.hessian_diagonal), qp.linear, qp.constant, qp.A, qp.c)
        return program

    def prepare(self, levels: Sequence[Level]) -> None:
        """Build (and run once) the fallback program of every level of this
        structure, so that a control loop never pays for a first build (~0.1 s)."""
        result = self.solve(levels)
        for lv in result.levels:
            if lv.qp is not None:
                program = self._program(lv.qp)
                self.fallback.solver.Solve(program.prog, None, self.fallback.options,
                                           program.result)

    # ------------------------------------------------------------------ solve
    def solve(self, levels: Sequence[Level], warm_start: Optional[HqpWarmStart] = None,
              validate: bool = True) -> HqpResult:
        """Solves the cascade; ``levels`` are ordered highest priority first.

        A pure function of its arguments: ``warm_start`` (None, or the
        ``result.warm_start`` of an earlier call of any instance) only seeds the
        working sets; one of another structure is ignored. ``validate=False`` is
        the path of a trusted builder (`hid_drake.hierarchy.build_levels`): shapes
        are not checked, NaN / inf still raise ValueError naming level and field.
        """
        t_start = _perf()
        n = self.num_variables
        check = validate_level if validate else trusted_level
        vls = [check(lv, i, n) for i, lv in enumerate(levels)]
        structure = (n,) + tuple((L.m, L.k) for L in vls)
        if warm_start is not None and not isinstance(warm_start, HqpWarmStart):
            raise ValueError(f"warm_start must be an HqpWarmStart or None, got "
                             f"{type(warm_start).__name__}")
        seeds = warm_start.working_sets if (warm_start is not None
                                            and warm_start.structure == structure) else {}
        offsets = np.cumsum([0] + [L.m for L in vls])

        y = np.zeros(n)
        Z = np.eye(n)                 # orthonormal basis of the free directions (Eq. 8)
        carried = np.zeros((0, n))    # rows V_j A_j carried from solved levels (Eq. 9) ...
        bound = np.zeros(0)           # ... as carried @ y <= bound
        carried_ids = np.zeros(0, int)  # their global row index (for the working sets)
        infos, level_y, level_x, working_sets = [], [], [], {}
        failed_level, status = None, "success"

        for r, L in enumerate(vls):
            t0 = _perf()
            if failed_level is not None or Z.shape[1] == 0:
                infos.append(dict(status="skipped" if failed_level is not None else "determined"))
                level_y.append(None if failed_level is not None else y)
                level_x.append(None)
                continue
            qp, Zr, rows_y, keep = self._level_qp(L, y, Z, carried, bound, carried_ids,
                                                  offsets[r], top=r == 0)
            info = dict(rank=qp.rank, qp=qp)
            multipliers = np.zeros(qp.A.shape[0])
            if qp.A.shape[0] == 0 and qp.rank == 0:
                x, how, iterations = np.zeros(qp.hessian_diagonal.size), "trivial", 0
            else:
                x, active, lam, iterations = self._active_set(qp, seeds.get(r))
                how = "solved"
                if x is None:
                    x, active, message = self._solve_fallback(qp)
                    how = "solved_fallback"
                    if x is None:
                        failed_level = r
                        status = f"level {r} ({L.name!r}) failed: {self.fallback.name}: {message}"
                        infos.append(dict(info, status="failed", message=message,
                                          iterations=iterations, time=_perf() - t0))
                        level_y.append(None), level_x.append(None)
                        continue
                else:
                    multipliers[active] = lam
                working = np.zeros(offsets[r + 1], bool)
                working[qp.row_ids[active]] = True
                working_sets[r] = working
            y = y + Zr[:, :qp.num_p] @ x[:qp.num_p]
            if r + 1 < len(vls):  # what the lower levels inherit
                Z, carried, bound, carried_ids = self._carry(
                    L, y, Zr[:, qp.rank:], qp, rows_y, multipliers, carried[keep], bound[keep],
                    carried_ids[keep], offsets[r])
            else:
                Z = Zr[:, qp.rank:]
            info.update(status=how, iterations=iterations, time=_perf() - t0,
                        nullspace_dim=Z.shape[1])
            infos.append(info)
            level_y.append(y)
            level_x.append(x)

        results = [self._report(r, L, infos[r], y, level_y[r]) for r, L in enumerate(vls)]
        return HqpResult(y=y, levels=results, success=failed_level is None, status=status,
                         solve_time=_perf() - t_start, failed_level=failed_level,
                         backend="active_set", program_builds=self.num_program_builds,
                         warm_start=HqpWarmStart(structure, working_sets),
                         level_solutions=level_x)

    # ------------------------------------------------------------------ one level
    def _level_qp(self, L: ValidatedLevel, y, Z, carried, bound, carried_ids, own_offset,
                  top=False):
        """The level's QP in the rotated nullspace basis (Eqs. 8, 10, 11).

        With the SVD W B Z = U S V', the basis Zr = Z V makes the equality cost
        diagonal: sum_i (s_i p_i + (U' w0)_i)^2. The QP is over x = [p (z); v (m)]:
        Hessian diag(2 s_i^2 on the rank directions, 0 on the others, 2 on v),
        rows [V A Zr, -I] x <= -(V A y + V a) (own, Eq. 11 first line) and
        [C Zr, 0] x <= max(bound - C y, 0) (carried, Eq. 11 the rest, never tighter
        than at x = 0, so x = 0 with v = max(own rows, 0) is always feasible).
        Carried rows with no component left in the nullspace always hold and are
        dropped (``keep``). Returns (qp, Zr, the full-y row of each QP row, keep).
        """
        z, m = Z.shape[1], L.m
        h = np.zeros(z + m)
        b = np.zeros(z + m)
        h[z:] = 2.0
        constant, rank, Zr = 0.0, 0, Z
        first = top  # the top level: Z = I, y = 0
        if L.k:
            w0 = L.WB @ y + L.Wb
            # the complete V is needed (its last columns span the nullspace), the complete
            # U is not: |U' w0| = |w0| gives the constant
            U, s, Vt = np.linalg.svd(L.WB if first else L.WB @ Z, full_matrices=L.k < z)
            smax = s[0] if s.size else 0.0
            rank = int(np.count_nonzero(s > self.rank_tolerance * max(smax, 1.0)))
            Zr = Vt.T if first else Z @ Vt.T
            g = U[:, :rank].T @ w0
            h[:rank] = 2.0 * s[:rank] ** 2
            b[:rank] = 2.0 * s[:rank] * g
            constant = float(w0 @ w0)
        Cz = carried @ Zr
        keep = np.einsum("ij,ij->i", Cz, Cz) > (1e-12 * (1.0 + np.abs(carried).max(initial=0.0))) ** 2
        mc = int(np.count_nonzero(keep))
        A = np.zeros((m + mc, z + m))
        c = np.empty(m + mc)
        if m:
            np.matmul(L.VA, Zr, out=A[:m, :z])
            A[np.arange(m), z + np.arange(m)] = -1.0
            np.negative(L.VA @ y + L.Va, out=c[:m])
        if mc:
            A[m:, :z] = Cz[keep]
            np.maximum(bound[keep] - carried[keep] @ y, 0.0, out=c[m:])
        row_ids = np.concatenate([own_offset + np.arange(m), carried_ids[keep]])
        rows_y = np.vstack([L.VA, carried[keep]])
        return LevelQp(h, b, constant, A, c, z, m, rank, row_ids), Zr, rows_y, keep

    def _carry(self, L, y, Z, qp, rows_y, multipliers, carried, bound, carried_ids, offset):
        """Eq. 9 after a level: what the lower levels inherit.

        A row held active with a positive multiplier is active in EVERY optimum of
        the level (the KKT multipliers of a convex QP serve every optimal point), so
        the lower levels move in its nullspace: this includes every violated own row
        (multiplier 2 v* > 0). The other own rows are carried as V(Ay + a) <= v* + tol
        with v* = max(0, V(Ay + a)) and tol = slack_tolerance (1 + |V a|); carried
        rows stay carried. Returns (Z, carried, bound, carried_ids) for the next level.
        """
        m = L.m
        residual = L.VA @ y + L.Va
        tol = self.slack_tolerance * (1.0 + np.abs(L.Va))
        binding = multipliers > self.kkt_tolerance * (1.0 + np.abs(multipliers).max(initial=0.0))
        binding[:m] |= residual > tol
        if binding.any() and Z.shape[1]:
            _, s, Vt = np.linalg.svd(rows_y[binding] @ Z, full_matrices=True)
            smax = s[0] if s.size else 0.0
            rank = int(np.count_nonzero(s > self.rank_tolerance * max(smax, 1.0)))
            Z = Z @ Vt[rank:].T
        own_free, carried_free = ~binding[:m], ~binding[m:]
        carried = np.vstack([carried[carried_free], L.VA[own_free]])
        bound = np.concatenate([bound[carried_free],
                                (np.maximum(residual, 0.0) + tol - L.Va)[own_free]])
        carried_ids = np.concatenate([carried_ids[carried_free],
                                      offset + np.flatnonzero(own_free)])
        return Z, carried, bound, carried_ids

    def _active_set(self, qp: LevelQp, seed):
        """Primal active-set method on the level QP; returns (x, active rows, their
        multipliers, iterations) at a KKT point, or (None, None, None, iterations).

        Iterates stay feasible: from a feasible x with working set W (rows held at
        their bound), step towards the minimiser of the QP on W (`_eqp`, flat
        coordinates moved as little as possible); the first row the step would
        cross (smallest index on ties: Bland's rule, no cycling at degenerate
        points) stops it and joins W; a step of rounding-error length blocks
        nothing. At the minimiser, the row with the most negative multiplier leaves
        W; none left means a KKT point. The start is the
        previous working set's minimiser when it is feasible (one check on a
        control loop), else x = (0, max(own rows, 0)), always feasible.
        The KKT test (the one acceptance test): every row within
        kkt_tolerance (1 + |c|) of feasible and every multiplier >= -kkt_tolerance
        (1 + max|lam|); stationarity and complementarity hold by construction.
        Finally the flat coordinates are put at their minimum-norm value on the
        final working set when that stays feasible, so the answer depends on the
        working set reached, not on the path.
        """
        A, c = qp.A, qp.c
        rows = A.shape[0]
        tol_feasible = self.kkt_tolerance * (1.0 + np.abs(c))
        lam_tol = self.kkt_tolerance
        x = None
        if seed is not None and rows:
            W = seed[qp.row_ids]
            solved = _eqp(qp, W, None)
            if solved is not None and not (A @ solved[0] - c > tol_feasible).any():
                x, lam = solved
                if not lam.size or lam.min() >= -lam_tol * (1.0 + np.abs(lam).max()):
                    return x, W, lam, 1  # the previous working set is still optimal
        if x is None:
            # the always-feasible start, with the seed rows that are active there
            x = np.zeros(qp.hessian_diagonal.size)
            x[qp.num_p:] = np.maximum(-c[:qp.num_v], 0.0)  # v = max(own rows, 0)
            W = np.zeros(rows, bool)
            if seed is not None and rows:
                W = seed[qp.row_ids] & (np.abs(A @ x - c) <= tol_feasible)
        row_norms = np.sqrt(np.einsum("ij,ij->i", A, A))
        for iteration in range(1, self.max_iterations + 1):
            solved = _eqp(qp, W, x)
            if solved is None and iteration == 1 and W.any():
                W[:] = False  # seeded rows that are dependent here: start from none
                solved = _eqp(qp, W, x)
            if solved is None:
                return None, None, None, iteration
            target, lam = solved
            d = target - x
            moving = A @ d
            room = c - A @ x
            # a row blocks the step when the step really moves towards it (in exact
            # arithmetic a working-set combination never does: A_W d = 0); a step of
            # rounding-error length (x already the minimiser on W, e.g. at a vertex)
            # moves towards nothing: taking its direction seriously made a row enter
            # and leave W forever
            length = math.sqrt(d @ d)
            if length <= 1e-12 * (1.0 + math.sqrt(x @ x)):
                blocking = np.zeros(rows, bool)
            else:
                blocking = (~W) & (moving > 1e-8 * row_norms * length)
            step, block = 1.0, -1
            if blocking.any():
                ratios = np.full(rows, np.inf)
                ratios[blocking] = np.maximum(room[blocking], 0.0) / moving[blocking]
                block = int(ratios.argmin())  # first minimum: Bland's rule
                if ratios[block] < 1.0:
                    step = ratios[block]
                else:
                    block = -1
            x = x + step * d
            if block >= 0:
                W[block] = True
                continue
            # at the minimiser on W: optimal unless a multiplier is negative
            if lam.size:
                j = int(lam.argmin())
                if lam[j] < -self.kkt_tolerance * (1.0 + np.abs(lam).max()):
                    W[np.flatnonzero(W)[j]] = False
                    continue
            if (A @ x - c > tol_feasible).any():
                return None, None, None, iteration
            final = _eqp(qp, W, None)  # minimum-norm flat coordinates on W
            if final is not None and not (A @ final[0] - c > tol_feasible).any():
                x, lam = final
            return x, W, lam, iteration
        return None, None, None, self.max_iterations

    def _solve_fallback(self, qp: LevelQp):
        """The level's MathematicalProgram solved by the fallback backend."""
        program = self._program(qp)
        backend = self.fallback
        try:
            backend.solver.Solve(program.prog, None, backend.options, program.result)
        except RuntimeError as exc:
            return None, None, str(exc)
        if not program.result.is_success():
            return None, None, str(program.result.get_solution_result())
        x = program.result.GetSolution(program.x)
        if not np.isfinite(x).all():
            return None, None, "non-finite solution"
        active = qp.A @ x >= qp.c - 1e-7 * (1.0 + np.abs(qp.c))
        return x, active, ""

    def _report(self, r, L, info, y, y_level) -> LevelResult:
        v = np.maximum(L.VA @ y + L.Va, 0.0)
        w = L.WB @ y + L.Wb
        cost = float(v @ v + w @ w)
        if y_level is None:
            optimal = float("nan")
        elif y_level is y:
            optimal = cost
        else:
            vs = np.maximum(L.VA @ y_level + L.Va, 0.0)
            ws = L.WB @ y_level + L.Wb
            optimal = float(vs @ vs + ws @ ws)
        status = info["status"]
        return LevelResult(
            index=r, name=L.name, status=status, inequality_slack=v, equality_residual=w,
            cost=cost, optimal_cost=optimal, solve_time=info.get("time", 0.0),
            rank=info.get("rank", 0), nullspace_dim=info.get("nullspace_dim", 0),
            solver=("active_set" if status == "solved" else
                    self.fallback.name if status in ("solved_fallback", "failed") else ""),
            iterations=info.get("iterations"), message=info.get("message", ""),
            qp=info.get("qp"))


def _eqp(qp: LevelQp, W: np.ndarray, reference):
    """The level QP with the rows W held as equalities, solved exactly.

    min 0.5 x' diag(h) x + b' x  s.t.  A_W x = c_W, where h > 0 on the "ranked"
    coordinates (rank directions and slacks) and h = 0 on the flat directions f.
    The flat coordinates cost nothing: they take the value nearest to those of
    ``reference`` (None: zero, the minimum-norm point, i.e. the limit of a
    vanishing Tikhonov term) that satisfies the rows. With A_W = [A_r, A_f] and
    the SVD A_f = U1 S1 V1', the ranked part solves the QP under the rows
    U2' A_r x_r = U2' c_W that the flat coordinates cannot satisfy (Schur
    complement, diagonal Hessian), and x_f = f0 + V1 S1^-1 U1' (c_W - A_r x_r - A_f f0).
    The multipliers are lam = U2 mu (A_f' lam = 0: exact stationarity). Returns
    (x, lam) or None when the rows are dependent or inconsistent.
    """
    h, b = qp.hessian_diagonal, qp.linear
    flat = np.zeros(h.size, bool)
    flat[qp.rank:qp.num_p] = True
    ranked = ~flat
    hr_inv = 1.0 / h[ranked]
    x = np.zeros(h.size)
    f0 = None if reference is None else reference[flat]
    if f0 is not None:
        x[flat] = f0
    xr0 = -hr_inv * b[ranked]
    if not W.any():
        x[ranked] = xr0
        return x, np.zeros(0)
    A = qp.A[W]
    c = qp.c[W]
    Ar, Af = A[:, ranked], A[:, flat]
    k = A.shape[0]
    if Af.shape[1]:
        U, s, Vt = np.linalg.svd(Af, full_matrices=True)
        smax = s[0] if s.size else 0.0
        # a working-row combination whose flat component is this small is left to the
        # ranked coordinates: meeting it with the flat ones takes 1/s times its residual,
        # exact for this level but ruinous for the lower ones (with 1e-8 the Table III
        # preset fell under a 100 N push: tests/test_balance.py)
        rank_f = int(np.count_nonzero(s > 1e-7 * max(smax, 1.0)))
    else:
        U, s, Vt, rank_f = np.eye(k), np.zeros(0), np.zeros((0, 0)), 0
    U2 = U[:, rank_f:]
    if U2.shape[1]:
        Ar2 = U2.T @ Ar
        AH = Ar2 * hr_inv
        S = AH @ Ar2.T
        try:
            mu = np.linalg.solve(S, -(U2.T @ c - Ar2 @ xr0))
        except np.linalg.LinAlgError:
            return None
        xr = xr0 - hr_inv * (Ar2.T @ mu)
        lam = U2 @ mu
    else:
        xr = xr0
        lam = np.zeros(k)
    x[ranked] = xr
    if rank_f:
        rhs = c - Ar @ xr if f0 is None else c - Ar @ xr - Af @ f0
        x[flat] += Vt[:rank_f].T @ ((U[:, :rank_f].T @ rhs) / s[:rank_f])
    if not (np.isfinite(x).all() and np.isfinite(lam).all()):
        return None
    # dependent or inconsistent working rows leave the point off its working set
    if (np.abs(A @ x - c) > 1e-7 * (1.0 + np.abs(c))).any():
        return None
    return x, lam
