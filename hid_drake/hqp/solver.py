"""The hierarchical QP cascade of Herzog et al. 2014, Sect. II-B (Eqs. 5-11).

See the package docstring (``hid_drake/hqp/__init__.py``) for the math, the tolerances and
the backend choice.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np
from pydrake.solvers import MathematicalProgram, MathematicalProgramResult

from .backends import Backend, make_equality_qp_solver
from .level import Level, ValidatedLevel, trusted_level, validate_level
from .result import HqpResult, LevelResult

__all__ = ["HierarchicalQpSolver", "HqpWarmStart"]

_perf = time.perf_counter
# Own rows within this (relative) distance of their bound count as active when the
# hard attempt decides whether the level's slacks are zero; must exceed the
# backends' accuracy on active rows (Clarabel: ~1e-7..1e-6).
_INACTIVE_MARGIN = 1e-5


@dataclass(frozen=True)
class HqpWarmStart:
    """The working sets a cascade ended with (``HqpResult.warm_start``).

    Per level index: the rows of the level's hard QP held active (``hard_sets``),
    whether the level's own rows bound so that its slack QP was needed
    (``slack_mode``), and the slack QP's working sets (``working_sets``).  It is
    only a starting guess for the active-set iterations of the next call with the
    same ``structure`` (number of variables and the level sizes); the answer is
    the KKT point those iterations reach, whatever they started from.  Treat it as
    immutable (``solve`` copies what it reads; each call returns a new one); it is
    deep-copyable, so it can live in a Drake Context's abstract state.
    """

    structure: tuple
    hard_sets: Mapping[int, np.ndarray]
    slack_mode: Mapping[int, bool]
    working_sets: Mapping[int, tuple]


@dataclass
class _CallState:
    """Scratch of one ``solve`` call: the working sets being updated, counters."""

    hard_sets: dict
    slack_mode: dict
    working_sets: dict
    counts: dict
    last_qp: object = None

    @staticmethod
    def start(warm_start, structure) -> "_CallState":
        if warm_start is None or warm_start.structure != structure:
            return _CallState({}, {}, {}, {})
        return _CallState({(structure, r): W.copy() for r, W in warm_start.hard_sets.items()},
                          {(structure, r): v for r, v in warm_start.slack_mode.items()},
                          {(structure, r): (S.copy(), K.copy())
                           for r, (S, K) in warm_start.working_sets.items()}, {})

    def finish(self, structure) -> HqpWarmStart:
        return HqpWarmStart(
            structure,
            {key[1]: W for key, W in self.hard_sets.items()},
            {key[1]: v for key, v in self.slack_mode.items()},
            {key[1]: SK for key, SK in self.working_sets.items()})


class _QpProgram:
    """Program of one level with inequality rows.

    With slacks (``slack=True``), variables x = [u (z), v (m)]::

        cost        0.5 u' Qu u + bu' u + c  +  v' v                (Eq. 10)
        constraint  [G  -I] x <= -h        own rows,     G = V A Zt (Eq. 11, first line)
                    [Cz  0] x <= ub_c      carried rows, Cz = C Zt  (Eq. 11, the rest)

    Without slacks (the "hard" attempt, see ``feasible_level_fast_path``), x = u and the
    own rows are hard: G u <= -h.
    """

    def __init__(self, z: int, m: int, mc: int, slack: bool = True):
        self.z, self.m, self.mc, self.slack = z, m, mc, slack
        ms = m if slack else 0
        prog = MathematicalProgram()
        self.u = prog.NewContinuousVariables(z, "u")
        self.v = prog.NewContinuousVariables(ms, "v") if ms else None
        self.prog = prog
        self.cost_u = prog.AddQuadraticCost(np.zeros((z, z)), np.zeros(z), 0.0, self.u,
                                            is_convex=True)
        if ms:
            prog.AddQuadraticCost(2.0 * np.eye(ms), np.zeros(ms), 0.0, self.v,
                                  is_convex=True)
        rows = m + mc
        self.A = np.zeros((rows, z + ms))
        if ms:
            self.A[:m, z:] = -np.eye(m)
        self.lb = np.full(rows, -np.inf)
        self.ub = np.zeros(rows)
        self.x0 = np.zeros(z + ms)
        xs = np.concatenate([self.u, self.v]) if ms else self.u
        self.constraint = prog.AddLinearConstraint(self.A, self.lb, self.ub, xs)
        self.result = MathematicalProgramResult()
        self.num_vars = z + ms


class _ActiveSetProgram:
    """Equality-constrained QP over u used by the ``active_set`` backend.

    cost       0.5 u' Q u + b' u   (Q, b from the equality rows and the violated own rows)
    equality   Cz_K u = ub_K        (the carried rows in the working set K; the row count
                                     changes in place with ``UpdateCoefficients``)
    """

    def __init__(self, z: int, constrained: bool):
        prog = MathematicalProgram()
        self.u = prog.NewContinuousVariables(z, "u")
        self.prog = prog
        self.cost = prog.AddQuadraticCost(np.eye(z), np.zeros(z), 0.0, self.u,
                                          is_convex=True)
        # Drake ignores a constraint added with zero rows even after it is resized, so
        # the program without working-set rows is a separate one.
        self.eq = (prog.AddLinearEqualityConstraint(np.eye(1, z), np.zeros(1), self.u)
                   if constrained else None)
        self.result = MathematicalProgramResult()


class _EqProgram:
    """Unconstrained least-squares program over the p = rank coordinates of one level."""

    def __init__(self, p: int):
        prog = MathematicalProgram()
        self.p = prog.NewContinuousVariables(p, "p")
        self.prog = prog
        self.cost = prog.AddQuadraticCost(np.eye(p), np.zeros(p), 0.0, self.p,
                                          is_convex=True)
        self.result = MathematicalProgramResult()


class HierarchicalQpSolver:
    """Strictly prioritised least-squares solution of a stack of :class:`Level` s.

    Args:
        num_variables: n, the size of y.
        backend: QP solver used for levels with inequality rows: ``"clarabel"``
            (default), ``"osqp"``, ``"scs"``, ``"clp"``, ``"ipopt"``, ``"snopt"``.
        backend_options: solver options overriding the defaults in
            :data:`hid_drake.hqp.backends.BACKENDS` (e.g. ``{"eps_abs": 1e-6}`` for OSQP).
        rank_tolerance: a singular value s_i of W_r B_r Z_{r-1} counts in the rank iff
            s_i > rank_tolerance * max(s_max, 1) (relative to the largest singular value of
            the level, with an absolute floor at ``rank_tolerance`` for tiny rows).  The
            directions below it stay in the nullspace; lower levels moving along them can
            change this level's residual by at most ~rank_tolerance * |du|.
        slack_tolerance: after solving level r, its slacks v_r* = max(0, V_r(A_r y + a_r))
            are recomputed from the returned y and carried to the lower levels as
            V_r(A_r y + a_r) <= v_r* + slack_tolerance * (1 + |V_r a_r|) (Eq. 9), so
            u = 0 is always feasible for the lower levels despite solver inaccuracy.  Each
            carried row of a higher level may therefore degrade by up to this amount.
        equality_fast_path: for levels with only equalities, first solve the unconstrained
            least-squares program with Drake's EqualityConstrainedQPSolver and keep it when
            it satisfies every carried inequality (then it is the optimum); otherwise solve
            the full QP with the backend.
        feasible_level_fast_path: for levels with inequality rows, first solve the QP
            without slack variables (own rows hard, z instead of z + m variables).  Its
            solution is kept when it is provably optimal for the slack QP: the equality
            residual is ~0 (||w|| <= hard_tolerance (1 + ||w(u=0)||)), or no own row is
            active (all V(Ay+a) < -hard_tolerance).  Typical for the physics level, which
            is feasible.  When the attempt fails, the slack QP is solved and the attempt is
            skipped for that level for the next 20 calls.
        hard_tolerance: see ``feasible_level_fast_path``.
        regularization: Tikhonov weight on u in every level's QP, relative to the
            largest Hessian entry: cost + reg (1 + max H_ii) |u|^2 (default 1e-10).  It
            picks the smallest change of y along directions no row of the level touches
            (else a solver may return a huge point there) and shifts costs by ~reg |u|^2.
        fallback_backend: QP backend of ``backend="active_set"`` for cold starts and
            when the working-set guess does not verify.
        active_set_max_iterations: working-set updates tried before falling back.
        max_cached_programs: LRU bound of the program cache.

    Programs are cached by their sizes (see the package docstring); ``num_program_builds``
    counts how many were built.
    """

    def __init__(self, num_variables: int, backend: str = "clarabel",
                 backend_options: Optional[Dict[str, object]] = None,
                 rank_tolerance: float = 1e-9, slack_tolerance: float = 1e-8,
                 equality_fast_path: bool = True,
                 feasible_level_fast_path: bool = True, hard_tolerance: float = 1e-8,
                 fallback_backend: str = "clarabel", active_set_max_iterations: int = 10,
                 regularization: float = 1e-10,
                 max_cached_programs: int = 256, active_set_fast_path: bool = True):
        n = int(num_variables)
        if n <= 0:
            raise ValueError(f"num_variables must be positive, got {num_variables}")
        if not (rank_tolerance > 0 and np.isfinite(rank_tolerance)):
            raise ValueError(f"rank_tolerance must be positive, got {rank_tolerance}")
        if not (slack_tolerance >= 0 and np.isfinite(slack_tolerance)):
            raise ValueError(f"slack_tolerance must be >= 0, got {slack_tolerance}")
        self.num_variables = n
        self._active_set = backend == "active_set"
        if self._active_set:
            self.backend = _ActiveSetBackend(fallback_backend, backend_options)
            self._qp_backend = self.backend.fallback
        else:
            self.backend = Backend(backend, backend_options)
            self._qp_backend = self.backend
        self.active_set_max_iterations = int(active_set_max_iterations)
        self.active_set_fast_path = bool(active_set_fast_path)
        self._call: Optional[_CallState] = None  # per-call scratch, None between calls
        self.regularization = float(regularization)
        self.rank_tolerance = float(rank_tolerance)
        self.slack_tolerance = float(slack_tolerance)
        self.equality_fast_path = bool(equality_fast_path)
        self.feasible_level_fast_path = bool(feasible_level_fast_path)
        self.hard_tolerance = float(hard_tolerance)
        self.max_cached_programs = int(max_cached_programs)
        self._eq_solver = make_equality_qp_solver()
        self._programs: "OrderedDict[tuple, object]" = OrderedDict()
        self._eye = np.eye(n)
        self.num_program_builds = 0

    # ------------------------------------------------------------------ programs
    @property
    def num_cached_programs(self) -> int:
        return len(self._programs)

    def _get_program(self, key, factory):
        prog = self._programs.get(key)
        if prog is None:
            prog = factory()
            self.num_program_builds += 1
            self._programs[key] = prog
            while len(self._programs) > self.max_cached_programs:
                self._programs.popitem(last=False)
        else:
            self._programs.move_to_end(key)
        return prog

    def prepare(self, levels: Sequence[Level]) -> None:
        """Build every program the cascade can need for the structure of ``levels``
        and run each backend path once, so that no later call pays for a first
        build or a backend's first-use initialisation (~0.1 s measured) — call it
        before a control loop starts. The programs are scratch (their coefficients
        are overwritten before every use): results do not depend on having prepared."""
        saved = (self.active_set_fast_path, self.feasible_level_fast_path, self.equality_fast_path)
        try:
            # each pass forces one path for every level: the hard attempt, then the
            # slack QP, then the default (active-set) path
            for flags in ((False, True, False), (False, False, False), saved):
                self.active_set_fast_path, self.feasible_level_fast_path, self.equality_fast_path = flags
                self.solve(levels)
        finally:
            self.active_set_fast_path, self.feasible_level_fast_path, self.equality_fast_path = saved

    # ------------------------------------------------------------------ solve
    def solve(self, levels: Sequence[Level], warm_start: Optional["HqpWarmStart"] = None,
              validate: bool = True) -> HqpResult:
        """Solves the cascade; ``levels`` are ordered highest priority first.

        A pure function of its arguments: ``warm_start`` (None = cold, or the
        ``result.warm_start`` of an earlier call, of this or any other instance)
        only seeds the active-set working sets; a warm start of another structure
        (other level sizes) is ignored. The returned ``result.warm_start`` holds the
        working sets this call ended with, and nothing else is remembered.

        ``validate=False`` is the path of a trusted builder (the controller's
        `hid_drake.hierarchy.build_levels`): shapes, types and weight signs are not
        checked (see :func:`hid_drake.hqp.level.trusted_level`), but NaN / inf still
        raise the same ValueError as with full validation.
        """
        t_start = _perf()
        n = self.num_variables
        check = validate_level if validate else trusted_level
        vls = [check(lv, i, n) for i, lv in enumerate(levels)]
        structure = (n,) + tuple((L.m, L.k) for L in vls)
        if warm_start is not None and not isinstance(warm_start, HqpWarmStart):
            raise ValueError(f"warm_start must be an HqpWarmStart or None, got "
                             f"{type(warm_start).__name__}")
        self._call = _CallState.start(warm_start, structure)
        try:
            result = self._solve(vls, structure, t_start)
        finally:
            call, self._call = self._call, None
        result.warm_start = call.finish(structure)
        result.fast_path_counts = call.counts
        return result

    def _solve(self, vls, structure, t_start) -> HqpResult:
        n = self.num_variables
        num_levels = len(vls)

        # Carried inequalities of all levels, stacked once: rows of level j are
        # C[off_j:off_j+m_j]; cb holds their bounds v_j* + tol once level j is solved.
        offsets = [0]
        for L in vls:
            offsets.append(offsets[-1] + L.m)
        C = np.vstack([L.VA for L in vls]) if num_levels else np.zeros((0, n))
        Cc = np.concatenate([L.Va for L in vls]) if num_levels else np.zeros(0)
        cb = np.zeros(C.shape[0])

        y = np.zeros(n)
        Z = None  # None means identity (Z_0 = I)
        z = n
        level_y: List[Optional[np.ndarray]] = [None] * num_levels
        infos: List[dict] = [None] * num_levels
        failed_level = None
        status = "success"

        for r, L in enumerate(vls):
            t0 = _perf()
            if failed_level is not None:
                infos[r] = dict(status="skipped", time=0.0, rank=0, z=z)
                continue
            if z == 0:
                infos[r] = dict(status="determined", time=0.0, rank=0, z=0)
                level_y[r] = y
                continue
            off = offsets[r]
            m, k = L.m, L.k
            # --- Eq. (8): rotate the nullspace basis by the SVD of W_r B_r Z_{r-1}.
            if k:
                M = L.WB if Z is None else L.WB @ Z
                r_eq = L.WB @ y + L.Wb
                U, s, Vt = np.linalg.svd(M, full_matrices=True)
                smax = s[0] if s.size else 0.0
                rank = int(np.count_nonzero(s > self.rank_tolerance * max(smax, 1.0)))
                Zt = Vt.T if Z is None else Z @ Vt.T
                c = U.T @ r_eq
                ns = s.size
                d = np.zeros(z)
                d[:ns] = s
                g = np.zeros(z)
                g[:ns] = c[:ns]
                const = float(c @ c)
            else:
                rank = 0
                Zt = self._eye if Z is None else Z
                d = g = None
                const = 0.0
            info = dict(rank=rank)
            guess_y = None

            u = None
            if m == 0 and rank == 0:
                # Nothing of this level depends on the free directions: cost is constant.
                u = np.zeros(z)
                info.update(status="trivial", solver="none")
            elif m == 0 and (off == 0 or self.equality_fast_path):
                u, ok, msg = self._solve_equality(rank, d, g, z)
                if u is None:
                    failed_level, status = r, self._fail_status(r, L, "EqConstrainedQP", msg)
                    info.update(status="failed", solver="EqConstrainedQP", message=msg)
                elif off:
                    Cz = C[:off] @ Zt[:, :rank]
                    hc = C[:off] @ y + Cc[:off]
                    ub_c = np.maximum(cb[:off] - hc, 0.0)
                    if not (Cz @ u[:rank] <= ub_c).all():
                        u = None  # an inequality of a higher level is active: full QP
                if u is not None and failed_level is None:
                    info.update(status="solved_equality_qp", solver="EqConstrainedQP")
            key = (structure, r)
            fast = self.active_set_fast_path and failed_level is None
            if (u is None and fast and (m or off)
                    and not self._call.slack_mode.get(key, False)):
                u, iters, how = self._solve_hard_active_set(key, L, y, Zt, z, m, off, rank,
                                                            C, Cc, cb, d, g, r_eq if k
                                                            else None)
                if u is not None:
                    info.update(status="solved_active_set", solver="active_set_hard",
                                iterations=iters)
                self._count(how)
            else:
                how = ""
            if u is None and failed_level is None and (
                    self._active_set or (fast and m and self._call.slack_mode.get(key, False))):
                u, iters = self._solve_active_set(structure, r, L, y, Zt, z, m, off, C, Cc,
                                                  cb, d, g, rank)
                if u is not None:
                    info.update(status="solved", solver="active_set", iterations=iters)
                if fast and not self._active_set:
                    self._count("slack_ok" if u is not None else "slack_fail")
            if (u is None and failed_level is None and m and self.feasible_level_fast_path
                    and not self._active_set):
                u = self._try_hard(structure, r, L, y, Zt, z, m, off, C, Cc, cb, d, g,
                                   const, guess_y, r_eq if k else None, rank)
                if u is not None:
                    info.update(status="solved_hard", solver=self._qp_backend.name)
            if u is None and failed_level is None:
                u, msg, iters = self._solve_qp(L, y, Zt, z, m, off, C, Cc, cb, d, g, const,
                                               guess_y, rank=rank)
                info.update(solver=self._qp_backend.name, iterations=iters)
                if u is None:
                    failed_level = r
                    status = self._fail_status(r, L, self._qp_backend.name, msg)
                    info.update(status="failed", message=msg)
                else:
                    info.update(status="solved")
                    if self._active_set or fast:
                        self._seed_working_sets(structure, r, L, y, Zt, m, off, u)
            if fast and u is not None and (m or off) and info.get("solver") not in (
                    "active_set_hard", "active_set"):
                # the backend solved this level: seed the next call's working sets
                self._seed_hard_set(key, L, y, Zt, u, m, off, C, Cc, cb,
                                    keep=how == "hard_iterations")
            if failed_level == r:
                info.update(time=_perf() - t0, z=z)
                infos[r] = info
                continue

            y = y + Zt @ u
            if m:
                # Robustness: recompute the optimal slacks exactly from the returned y.
                h = L.VA @ y + L.Va
                cb[off:off + m] = np.maximum(h, 0.0) + self.slack_tolerance * (
                    1.0 + np.abs(L.Va))
            Z = Zt[:, rank:]
            z -= rank
            level_y[r] = y
            info.update(time=_perf() - t0, z=z)
            infos[r] = info

        # --- report every level at the final y.
        results = []
        for r, L in enumerate(vls):
            info = infos[r]
            v = np.maximum(L.VA @ y + L.Va, 0.0)
            w = L.WB @ y + L.Wb
            cost = float(v @ v + w @ w)
            if info["status"] == "determined" or level_y[r] is y:
                opt = cost
            elif level_y[r] is not None:
                ys = level_y[r]
                vs = np.maximum(L.VA @ ys + L.Va, 0.0)
                ws = L.WB @ ys + L.Wb
                opt = float(vs @ vs + ws @ ws)
            else:
                opt = float("nan")
            results.append(LevelResult(
                index=r, name=L.name, status=info["status"], inequality_slack=v,
                equality_residual=w, cost=cost, optimal_cost=opt,
                solve_time=info.get("time", 0.0), rank=info.get("rank", 0),
                nullspace_dim=info.get("z", 0), solver=info.get("solver", ""),
                iterations=info.get("iterations"), message=info.get("message", "")))

        success = failed_level is None
        return HqpResult(y=y, levels=results, success=success, status=status,
                         solve_time=_perf() - t_start, failed_level=failed_level,
                         backend=self.backend.name, program_builds=self.num_program_builds)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _fail_status(r, L, solver, msg):
        return f"level {r} ({L.name!r}) failed: {solver}: {msg}"

    def _solve_equality(self, rank, d, g, z):
        """min sum_i (d_i p_i + g_i)^2 over the p = rank leading coordinates."""
        ep = self._get_program(("eq", rank), lambda: _EqProgram(rank))
        dp = d[:rank]
        ep.cost.evaluator().UpdateCoefficients(np.diag(2.0 * dp * dp), 2.0 * dp * g[:rank],
                                               0.0, True)
        try:
            self._eq_solver.Solve(ep.prog, None, None, ep.result)
        except RuntimeError as exc:  # pragma: no cover - defensive
            return None, False, str(exc)
        if not ep.result.is_success():
            return None, False, str(ep.result.get_solution_result())
        p = ep.result.GetSolution(ep.p)
        if not np.isfinite(p).all():
            return None, False, "non-finite solution"
        u = np.zeros(z)
        u[:rank] = p
        return u, True, ""

    def _solve_active_set(self, structure, r, L, y, Zt, z, m, off, C, Cc, cb, d, g,
                          rank=0):
        """Primal-dual active-set solution of the level's slack QP with Drake's
        EqualityConstrainedQPSolver; returns (u, iterations) or (None, iterations).

        Eliminating the slacks, the level's QP (Eqs. 10, 11) is
            min_u ||D u + g||^2 + sum_i max(0, G_i u + h_i)^2   s.t.  Cz u <= ub.
        With a guess S of the violated own rows and K of the active carried rows this is
        the equality-constrained QP
            min_u ||D u + g||^2 + ||G_S u + h_S||^2             s.t.  Cz_K u = ub_K,
        whose solution is the optimum iff its KKT conditions hold for the inequality
        problem: G_i u + h_i >= 0 on S and <= 0 off S, Cz u <= ub off K, and the
        multipliers on K have the sign of an active upper bound.  Otherwise S is reset to
        the violated rows (semi-smooth Newton step), the most violated carried row joins
        K and the multiplier of the wrong sign leaves it; after
        ``active_set_max_iterations`` the caller falls back to the QP backend.  The sets of
        the previous call (same sizes) are the warm start.
        """
        tol = self.hard_tolerance * 1e-1
        G = L.VA @ Zt if m else None
        h = L.VA @ y + L.Va if m else None
        if off:
            Cz = C[:off] @ Zt
            ub = np.maximum(cb[:off] - (C[:off] @ y + Cc[:off]), 0.0)
        key = (structure, r)
        prev = self._call.working_sets.get(key)
        if prev is not None:
            S, K = prev[0].copy(), prev[1].copy()
        elif m == 0 and off == 0:
            S, K = np.zeros(0, bool), np.zeros(0, bool)
        else:
            return None, 0  # cold: the backend solves it and seeds the working sets
        if d is not None:
            Q0 = np.diag(self._hessian_diagonal(d, rank))
            b0 = 2.0 * d * g
        else:
            Q0 = self.regularization * np.eye(z)
            b0 = np.zeros(z)
        for it in range(1, self.active_set_max_iterations + 1):
            if m and S.any():
                GS = G[S]
                Q = Q0 + 2.0 * GS.T @ GS
                b = b0 + 2.0 * GS.T @ h[S]
            else:
                Q, b = Q0.copy(), b0
            # Drake's EqualityConstrainedQPSolver is unreliable on a singular Hessian (it
            # returned |u| ~ 1e15 along flat directions): Q0 holds the Tikhonov term on
            # the directions no equality row touches (see _hessian_diagonal).
            has_k = bool(off) and bool(K.any())
            ap = self._get_program(("as", z, has_k), lambda: _ActiveSetProgram(z, has_k))
            res = ap.result
            ap.cost.evaluator().UpdateCoefficients(Q, b, 0.0, True)
            if has_k:
                ap.eq.evaluator().UpdateCoefficients(Cz[K], ub[K])
            try:
                self._eq_solver.Solve(ap.prog, None, None, res)
            except RuntimeError:
                return None, it
            if not res.is_success():
                return None, it
            u = res.GetSolution(ap.u)
            if not np.isfinite(u).all():
                return None, it
            if has_k:  # verify the working set really holds (else: fall back)
                ek = Cz[K] @ u - ub[K]
                if (np.abs(ek) > 1e-7 * (1.0 + np.abs(ub[K]))).any():
                    return None, it
            changed = False
            if m:
                rr = G @ u + h
                scale = 1.0 + np.abs(h)
                newS = np.where(S, rr >= -tol * scale, rr > tol * scale)
                if (newS != S).any():
                    S = newS
                    changed = True
            if off:
                viol = Cz @ u - ub
                viol[K] = -np.inf
                add = viol > tol * (1.0 + ub)
                if has_k:
                    lam = res.GetDualSolution(ap.eq)
                    # the shadow price of an active upper bound is <= 0
                    drop = lam > tol * (1.0 + np.abs(lam).max())
                    if drop.any():
                        K[np.flatnonzero(K)[drop]] = False
                        changed = True
                if add.any():
                    K |= add
                    changed = True
            if not changed:
                self._store_working_sets(key, S, K)
                return u, it
        return None, self.active_set_max_iterations

    def _hessian_diagonal(self, d, rank):
        """Diagonal Hessian of the level's equality cost in the rotated basis, 2 d_i^2,
        plus the Tikhonov term reg (1 + max 2 d^2) on the directions i >= rank only.

        Those are the directions the level's equalities do not determine (they become the
        nullspace Z_r); the term picks the smallest change of y along them.  On the ranked
        directions it is NOT added: there it would bias the level's own optimum by
        ~reg max(d^2) / d_i^2, i.e. by 1e-4 relative for the controller's physics level
        (singular values spread over ~1e3), which left a 1e-3 N Newton-Euler residual.
        """
        q = 2.0 * d * d
        q[rank:] += self.regularization * (1.0 + (q.max() if q.size else 0.0))
        return q

    def _count(self, how):
        counts = self._call.counts
        counts[how] = counts.get(how, 0) + 1

    def _solve_hard_active_set(self, key, L, y, Zt, z, m, off, rank, C, Cc, cb, d, g,
                               r_eq):
        """Warm-started primal-dual active-set solution of the level's HARD QP
        (own rows hard, no slack variables), in numpy; returns (u, iterations, how).

        The QP is  min_u ||D u + g||^2 + reg |u_flat|^2  s.t.  G u <= -h (own),
        Cz u <= ub (carried).  The working set W (rows held as equalities) starts from
        the previous call of the same structure and level (empty when cold); each
        iteration solves the equality-constrained QP (Schur complement of the diagonal
        Hessian, ``_eqp``), then adds the most violated row and drops the most negative
        multiplier.  It stops at a KKT point: every row feasible within
        1e-3 hard_tolerance (1 + |bound|) (rounding only: the controller's lower level is
        so sensitive to the physics rows that 1e-9 relative violations moved tau by 0.05 N m
        between the full and decomposed formulations), every multiplier >= 0.

        That point is the optimum of the level's slack QP (Eqs. 10, 11) with v = 0 when
        (a) its equality residual is ~0 (||w|| <= hard_tolerance (1 + ||w(u=0)||): a lower
        bound of the cost) or (b) the multipliers mu of the own rows are ~0: by weak
        duality every point of the slack QP costs at least f_hard - ||mu||^2 / 4, and the
        slack optimum moves by O(mu); the hard point is accepted when
        max |mu| <= hard_tolerance (1 + sqrt(f_hard)).  (A looser bound, ||mu||^2 / 4 <=
        hard_tolerance (1 + f_hard), let the two controller formulations settle 0.05 N m
        apart on a weakly penalised direction.)
        Otherwise (or after ``active_set_max_iterations`` EQP solves, or on a singular
        working set) it returns u = None and the caller uses the slack paths.
        """
        A = self._stack_rows(L, Zt, m, off, C)
        h = L.VA @ y + L.Va if m else np.zeros(0)
        bound = np.empty(m + off)
        bound[:m] = -h
        if off:
            hc = C[:off] @ y + Cc[:off]
            np.maximum(cb[:off] - hc, 0.0, out=bound[m:])
        if d is not None:
            q = self._hessian_diagonal(d, rank)
            b = 2.0 * d * g
        else:
            q = np.full(z, self.regularization)
            b = np.zeros(z)
        W = self._call.hard_sets.get(key)
        max_it = self.active_set_max_iterations
        if W is None or W.shape != (m + off,):
            # cold: from the empty working set, with the same iteration budget as a warm
            # start, so that cold and warm calls reach the same KKT point
            W = np.zeros(m + off, bool)
        else:
            W = W.copy()
        # exact arithmetic: only rounding errors are tolerated (a looser tolerance lets
        # the lower levels exploit violations of this row, see the docstring)
        tol = 1e-3 * self.hard_tolerance * (1.0 + np.abs(bound))
        w_ok = self.hard_tolerance * (1.0 + math.sqrt(r_eq @ r_eq)) if L.k else 0.0
        for it in range(1, max_it + 1):
            w = None
            u, lam = _eqp(q, b, A[W], bound[W], rank)
            if u is None:
                return None, it, "hard_singular"
            viol = A @ u - bound - tol
            viol[W] = -np.inf
            i_add = int(viol.argmax()) if viol.size else -1
            add = i_add >= 0 and viol[i_add] > 0.0
            j_drop = -1
            if lam.size:
                j = int(lam.argmin())
                if lam[j] < -1e-8 * np.abs(lam).max():
                    j_drop = int(np.flatnonzero(W)[j])
            if j_drop >= 0 and not add and L.k:
                # primal feasible with a zero equality residual: optimal whatever the
                # multipliers (the cost's lower bound is reached); they would only
                # refine the tie-break along the flat directions
                w = L.WB @ (y + Zt @ u) + L.Wb
                if math.sqrt(w @ w) <= w_ok:
                    j_drop = -1
            if add:
                W[i_add] = True
            if j_drop >= 0:
                W[j_drop] = False
            if add or j_drop >= 0:
                continue
            self._call.hard_sets[key] = W
            # (a) zero equality cost reached
            if L.k:
                if w is None:
                    w = L.WB @ (y + Zt @ u) + L.Wb
                if math.sqrt(w @ w) <= w_ok:
                    return u, it, "hard_ok"
                f_hard = float(w @ w)
            else:
                f_hard = 0.0
            # (b) the own rows do not bind
            mu = lam[:int(np.count_nonzero(W[:m]))]
            if not mu.size or np.abs(mu).max() <= self.hard_tolerance * (1.0 + np.sqrt(f_hard)):
                return u, it, "hard_ok"
            self._call.slack_mode[key] = True  # own rows bind: the slack QP is needed
            return None, it, "hard_binding"
        # keep the progress: the next call (nearly the same problem) continues from W
        # (an interior-point backend's point is no good guess along flat directions)
        self._call.hard_sets[key] = W
        return None, max_it, "hard_iterations"

    def _stack_rows(self, L, Zt, m, off, C):
        A = np.empty((m + off, Zt.shape[1]))
        if m:
            np.matmul(L.VA, Zt, out=A[:m])
        if off:
            np.matmul(C[:off], Zt, out=A[m:])
        return A

    def _seed_hard_set(self, key, L, y, Zt, u, m, off, C, Cc, cb, keep=False):
        """After a backend solve: working set of the next call = rows active at u; the
        slack paths are used next time iff an own row has a positive slack."""
        yn = y + Zt @ u
        tol = 1e-6  # backend accuracy (Clarabel's points violate active rows by ~1e-7)
        W = np.zeros(m + off, bool)
        slack = False
        if m:
            rr = L.VA @ yn + L.Va
            sc = tol * (1.0 + np.abs(L.Va))
            W[:m] = np.abs(rr) <= sc
            slack = bool((rr > sc).any())
        if off:
            hc = C[:off] @ yn + Cc[:off]
            W[m:] = hc >= cb[:off] - tol * (1.0 + np.abs(cb[:off]))
        if not keep or key not in self._call.hard_sets:
            self._call.hard_sets[key] = W
        self._call.slack_mode[key] = slack

    def _store_working_sets(self, key, S, K):
        self._call.working_sets[key] = (S, K)

    def _seed_working_sets(self, structure, r, L, y, Zt, m, off, u):
        """Working sets for the next call from the backend's solution of this level:
        S = own rows with a positive slack, K = carried rows with a nonzero multiplier."""
        qp = self._call.last_qp
        tol = self.hard_tolerance
        if m:
            rr = L.VA @ (y + Zt @ u) + L.Va
            S = rr > tol * (1.0 + np.abs(L.Va))
        else:
            S = np.zeros(0, bool)
        K = np.zeros(off, bool)
        if off:
            try:
                lam = qp.result.GetDualSolution(qp.constraint)[m:]
            except (RuntimeError, ValueError):
                return
            K = lam < -tol * (1.0 + np.abs(lam).max())
        self._store_working_sets((structure, r), S, K)

    def _try_hard(self, structure, r, L, y, Zt, z, m, off, C, Cc, cb, d, g, const,
                  guess_y, r_eq, rank=0):
        """The level's QP without slacks (own rows hard); returns u if it is optimal.

        The slack QP's optimum is the hard one (with v = 0) when (a) the hard QP reaches a
        zero equality cost (a lower bound), or (b) none of the own rows is active at the
        hard optimum (then they could be dropped, and the relaxation's optimum has v = 0).
        Otherwise (or if the hard QP is infeasible) returns None and the slack QP is solved.
        """
        u, msg, _ = self._solve_qp(L, y, Zt, z, m, off, C, Cc, cb, d, g, const, guess_y,
                                   slack=False, rank=rank)
        if u is not None:
            y_h = y + Zt @ u
            rows = L.VA @ y_h + L.Va
            feasible = (rows <= self.hard_tolerance * (1.0 + np.abs(L.Va))).all()
            if off:  # do not trust the backend's status alone (Clarabel may report
                # success on an infeasible problem): check the carried rows too
                hc = C[:off] @ y_h + Cc[:off]
                feasible &= bool((hc <= cb[:off] + self.hard_tolerance).all())
            w = L.WB @ y_h + L.Wb
            w0 = 0.0 if r_eq is None else float(np.linalg.norm(r_eq))
            if feasible and np.linalg.norm(w) <= self.hard_tolerance * (1.0 + w0):
                return u
            # (b) needs every own row CLEARLY inactive: interior-point backends return
            # active rows ~1e-7..1e-6 inside their bound, so a row closer than
            # _INACTIVE_MARGIN counts as active (then the slack QP decides).
            if feasible and (rows < -_INACTIVE_MARGIN * (1.0 + np.abs(L.Va))).all():
                return u
        return None

    def _solve_qp(self, L: ValidatedLevel, y, Zt, z, m, off, C, Cc, cb, d, g, const,
                  guess_y, slack=True, rank=0):
        kind = "qp" if slack else "hard"
        qp = self._get_program((kind, z, m, off), lambda: _QpProgram(z, m, off, slack))
        # cost on u: sum_i (d_i u_i + g_i)^2 = 0.5 u' diag(2 d^2) u + (2 d g)' u + |c|^2
        # + reg |u|^2: without it the directions of u that no row of this level touches
        # are flat and a solver may return any (even huge, ~1e5) point along them, which
        # ruins the conditioning of every lower level.  The term picks the smallest change
        # of y there and perturbs the level cost by reg |u|^2.
        if d is not None:
            q = self._hessian_diagonal(d, rank)
            qp.cost_u.evaluator().UpdateCoefficients(np.diag(q), 2.0 * d * g, const, True)
        else:
            qp.cost_u.evaluator().UpdateCoefficients(
                self.regularization * np.eye(z), np.zeros(z), 0.0, True)
        A, ub = qp.A, qp.ub
        if m:
            np.matmul(L.VA, Zt, out=A[:m, :z])
            h = L.VA @ y + L.Va
            ub[:m] = -h
        if off:
            Cz = C[:off] @ Zt
            A[m:, :z] = Cz
            hc = C[:off] @ y + Cc[:off]
            # carried rows: V_j(A_j y + a_j) <= v_j* + tol; never tighter than at u = 0.
            np.maximum(cb[:off] - hc, 0.0, out=ub[m:])
        qp.constraint.evaluator().UpdateCoefficients(A, qp.lb, ub)

        x0 = None
        if guess_y is not None and self._qp_backend.uses_initial_guess:
            x0 = qp.x0
            u0 = Zt.T @ (guess_y - y)
            x0[:z] = u0
            if m and slack:
                x0[z:] = np.maximum(A[:m, :z] @ u0 + h, 0.0)
        res = qp.result
        self._call.last_qp = qp
        be = self._qp_backend
        try:
            be.solver.Solve(qp.prog, x0, be.options, res)
            if not res.is_success() and be.retry_options is not None and slack:
                # second attempt with looser tolerances (the carried slacks are
                # recomputed from y anyway, so a less accurate optimum stays consistent)
                be.solver.Solve(qp.prog, x0, be.retry_options, res)
        except RuntimeError as exc:
            return None, str(exc), None
        iters = _iterations(res)
        if not res.is_success():
            return None, str(res.get_solution_result()), iters
        u = res.GetSolution(qp.u)
        if not np.isfinite(u).all():
            return None, "non-finite solution", iters
        return u, "", iters


class _ActiveSetBackend:
    """``backend="active_set"``: EqualityConstrainedQPSolver + a fallback QP backend."""

    uses_initial_guess = False

    def __init__(self, fallback: str, options):
        if fallback == "active_set":
            raise ValueError("fallback_backend must be a QP backend, not 'active_set'")
        self.name = "active_set"
        self.fallback = Backend(fallback, options)


def _eqp_lexicographic(q, b, A, c, rank):
    """The reg -> 0 limit of ``_eqp`` when the Tikhonov term sits on u[rank:] only.

    With a finite term the equality-constrained QP trades the level's equality residual
    against reg |u_flat|^2 (a bias ~reg / min d_i^2, 1e-4 relative on the controller's
    physics level).  When the working-set rows restricted to the flat coordinates, A_f,
    have full row rank, the limit is exact and cheap: the ranked coordinates take their
    unconstrained optimum p = -b_p / q_p, and the flat ones the minimum-norm solution of
    A_f f = c - A_p p.  The multipliers are those of the regularised problem at that
    point (reg f + A_f' lam = 0).  Returns None when A_f is (nearly) rank deficient.
    """
    Af = A[:, rank:]
    Sf = Af @ Af.T
    try:
        # condition number check (Sf is a Gram matrix: cond = largest / smallest
        # eigenvalue): a working-set row that (nearly) misses the flat directions
        ev = np.linalg.eigvalsh(Sf)
    except np.linalg.LinAlgError:
        return None
    if not ev[0] * 1e10 >= ev[-1]:
        return None
    u = np.empty(q.size)
    u[:rank] = -b[:rank] / q[:rank]
    f0 = -b[rank:] / q[rank:]
    r = c - A[:, :rank] @ u[:rank] - Af @ f0
    mu = np.linalg.solve(Sf, r)
    u[rank:] = f0 + Af.T @ mu
    lam = -q[rank:].max() * mu  # reg f + Af' lam = 0 for the flat part (q_flat = reg)
    if not (np.isfinite(u).all() and np.isfinite(lam).all()):
        return None
    return u, lam


def _eqp(q, b, A, c, rank=None):
    """min 0.5 u' diag(q) u + b' u  s.t.  A u = c  (q > 0), by the Schur complement.

    Returns (u, lam) with diag(q) u + b + A' lam = 0 (lam >= 0 at the optimum of the
    inequality QP for rows A u <= c), or (None, None) when the working set is singular
    (dependent or inconsistent rows) or the solution is not finite.
    """
    qi = 1.0 / q
    if A.shape[0] == 0:
        return -qi * b, np.zeros(0)
    if rank is not None and rank < q.size:
        out = _eqp_lexicographic(q, b, A, c, rank)
        if out is not None:
            return out
    AH = A * qi
    S = AH @ A.T
    rhs = -(c + AH @ b)
    try:
        lam = np.linalg.solve(S, rhs)
    except np.linalg.LinAlgError:
        return None, None
    u = -qi * (b + A.T @ lam)
    if not (np.isfinite(u).all() and np.isfinite(lam).all()):
        return None, None
    # a nearly singular S (dependent rows) gives a point off the working set: refuse it
    if (np.abs(A @ u - c) > 1e-9 * (1.0 + np.abs(c))).any():
        return None, None
    return u, lam


def _iterations(res) -> Optional[int]:
    try:
        det = res.get_solver_details()
    except Exception:  # noqa: BLE001 - details type differs per backend
        return None
    for attr in ("iter", "iterations", "iter_count"):
        if hasattr(det, attr):
            try:
                return int(getattr(det, attr))
            except (TypeError, ValueError):
                return None
    return None
