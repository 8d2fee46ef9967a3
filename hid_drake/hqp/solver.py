"""The hierarchical QP cascade of Herzog et al. 2014, Sect. II-B (Eqs. 5-11).

The cascade runs in the compiled core (``hid_drake/core/cascade.cpp``, bound as
``hid_drake._core.Cascade``): one algorithm per level, one acceptance test, one
fallback, and a last minimum-norm step that makes y unique; see the package
docstring (``hid_drake/hqp/__init__.py``) for the math and the tolerances.
This module is its Python face: validation of the levels, the warm start, each
level as a Drake ``MathematicalProgram`` (for inspection, for the fallback and
for the reference backend that solves every level with a Drake solver), and the
result objects.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Dict, Mapping, Optional, Sequence

import numpy as np
from pydrake.solvers import MathematicalProgram, MathematicalProgramResult

from hid_drake import _core

from .backends import BACKENDS, Backend
from .level import Level, validate_level, trusted_level
from .result import HqpResult, LevelQp, LevelResult

__all__ = ["HierarchicalQpSolver", "HqpWarmStart", "NATIVE"]

_perf = time.perf_counter

#: the backend name of the compiled active-set method
NATIVE = "native"

_STATUS = {
    _core.LevelStatus.solved: "solved",
    _core.LevelStatus.solved_fallback: "solved_fallback",
    _core.LevelStatus.trivial: "trivial",
    _core.LevelStatus.determined: "determined",
    _core.LevelStatus.failed: "failed",
    _core.LevelStatus.skipped: "skipped",
}


@dataclass(frozen=True)
class HqpWarmStart:
    """The working sets a cascade ended with (``HqpResult.warm_start``).

    ``working_sets[r]`` marks, over the inequality rows of levels 0..r (level
    order, own rows of each level in order), the rows held active at level r's
    optimum. It only seeds the active-set iterations of the next call with the
    same ``structure`` (number of variables and level sizes): the answer does not
    depend on it (the cascade's last step is the minimum-norm y of what the levels
    leave free). It is immutable (a read-only mapping of read-only arrays), so a
    deep copy is the object itself: a Drake Context copies its abstract state on
    every update.
    """

    structure: tuple
    working_sets: Mapping[int, np.ndarray]

    def __post_init__(self):
        frozen = {}
        for r, working in self.working_sets.items():
            working = np.asarray(working, dtype=bool)
            if working.flags.writeable:  # a read-only bool array is kept as it is
                working = working.copy()
                working.flags.writeable = False
            frozen[int(r)] = working
        object.__setattr__(self, "working_sets", MappingProxyType(frozen))

    def __deepcopy__(self, memo):
        return self

    def __reduce__(self):
        return HqpWarmStart, (self.structure, dict(self.working_sets))


class _LevelProgram:
    """A level's QP as a MathematicalProgram over x_p (`LevelQp.program_data`):

        min  0.5 x_p' Q x_p + b' x_p + constant      s.t.   A_p x_p <= c

    built once per (number of variables, number of rows) and updated in place with
    UpdateCoefficients.
    """

    def __init__(self, num_x: int, num_rows: int):
        prog = MathematicalProgram()
        self.x = prog.NewContinuousVariables(num_x, "x")
        self.cost = prog.AddQuadraticCost(np.eye(num_x), np.zeros(num_x), 0.0, self.x,
                                          is_convex=True)
        self.lower = np.full(num_rows, -np.inf)
        self.constraint = (prog.AddLinearConstraint(np.zeros((num_rows, num_x)), self.lower,
                                                    np.zeros(num_rows), self.x)
                           if num_rows else None)
        self.prog = prog
        self.result = MathematicalProgramResult()

    def update(self, Q, b, constant, A, c) -> None:
        self.cost.evaluator().UpdateCoefficients(Q, b, constant, True)
        if self.constraint is not None:
            self.constraint.evaluator().UpdateCoefficients(A, self.lower, c)


class HierarchicalQpSolver:
    """Strictly prioritised least-squares solution of a stack of :class:`Level` s.

    Args:
        num_variables: n, the size of y.
        rank_tolerance: a singular value s_i of W_r B_r Z_{r-1} counts in the rank iff
            s_i > rank_tolerance * max(s_max, 1); the rest stays in the nullspace.
        slack_tolerance: carried inequalities (Eq. 9) hold V(Ay + a) <= v* + tol with
            tol = slack_tolerance * (1 + |V a|); an own row with v* above that becomes
            an equality of the lower levels.
        kkt_tolerance: the one tolerance of the active-set method and of its
            acceptance test (relative feasibility and multiplier sign).
        max_iterations: working-set changes per level before the fallback solves it.
        fallback: Drake solver (`BACKENDS`) of the level's MathematicalProgram when
            the active-set method does not reach a KKT point: "clarabel".
        fallback_options: solver options overriding those of ``fallback``.
        backend: ``"native"`` (the compiled active-set method, default) or a Drake
            solver name of `BACKENDS`: then EVERY level's MathematicalProgram is
            solved by that solver (the reference path; slow).
        minimum_norm_step: the cascade's last step, min ||y|| over what the levels
            leave free (y is then unique; False only to study its effect).
    """

    def __init__(self, num_variables: int, *, rank_tolerance: float = 1e-9,
                 slack_tolerance: float = 1e-8, kkt_tolerance: float = 1e-9,
                 max_iterations: int = 100, fallback: str = "clarabel",
                 fallback_options: Optional[Dict[str, object]] = None,
                 backend: str = NATIVE, minimum_norm_step: bool = True):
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
        if backend != NATIVE and backend not in BACKENDS:
            raise ValueError(f"backend must be {NATIVE!r} or one of {sorted(BACKENDS)}, "
                             f"got {backend!r}")
        self.num_variables = n
        self.rank_tolerance = float(rank_tolerance)
        self.slack_tolerance = float(slack_tolerance)
        self.kkt_tolerance = float(kkt_tolerance)
        self.max_iterations = int(max_iterations)
        self.backend = backend
        self.fallback = Backend(fallback if backend == NATIVE else backend, fallback_options)
        # the reference path: every level goes to the Drake solver (one iteration of the
        # native method never suffices there, so it is not tried at all)
        self._cascade = _core.Cascade(
            n, rank_tolerance=self.rank_tolerance, slack_tolerance=self.slack_tolerance,
            kkt_tolerance=self.kkt_tolerance,
            max_iterations=self.max_iterations if backend == NATIVE else 0,
            minimum_norm_step=bool(minimum_norm_step))
        # Scratch: programs built once per shape; their coefficients are overwritten
        # before every use, so they never carry information from one call to the next.
        self._programs: Dict[tuple, _LevelProgram] = {}
        self.num_program_builds = 0

    # ------------------------------------------------------------------ programs
    def level_program(self, qp: LevelQp) -> MathematicalProgram:
        """The MathematicalProgram of a level (``result.levels[r].qp``) over the
        orthonormal coordinates x_p (`LevelQp.program_data`), with the level's
        coefficients: to inspect it or solve it with any Drake solver
        (``qp.from_program`` maps its solution to the level coordinates)."""
        return self._program(qp).prog

    def _program(self, qp: LevelQp) -> _LevelProgram:
        key = (qp.hessian_diagonal.size, qp.A.shape[0])
        program = self._programs.get(key)
        if program is None:
            program = self._programs[key] = _LevelProgram(*key)
            self.num_program_builds += 1
        Q, b, A = qp.program_data()
        program.update(Q, b, qp.constant, A, qp.c)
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

    def _solve_program(self, h, b, constant, A, c, num_p, num_v, rank, T):
        """The fallback callback of the core: the level's MathematicalProgram solved by
        the Drake backend; (x, active rows) in the level coordinates, or a message."""
        qp = LevelQp(h, b, constant, A, c, num_p, num_v, rank, None, T)
        program = self._program(qp)
        backend = self.fallback
        try:
            backend.solver.Solve(program.prog, None, backend.options, program.result)
        except RuntimeError as exc:
            return str(exc)
        if not program.result.is_success():
            return str(program.result.get_solution_result())
        x = qp.from_program(program.result.GetSolution(program.x))
        if not np.isfinite(x).all():
            return "non-finite solution"
        active = A @ x >= c - 1e-7 * (1.0 + np.abs(c))
        return x, active

    def solve_level_qp(self, qp: LevelQp, seed: Optional[np.ndarray] = None):
        """The level's algorithm alone (the compiled active-set method) on one level QP:
        (x, working rows, their multipliers, iterations), or (None, None, None,
        iterations) when it reaches no KKT point. ``seed``: a working set over the global
        inequality rows (as in `HqpWarmStart`), read at ``qp.row_ids``."""
        return self._cascade.solve_level_qp(
            qp.hessian_diagonal, qp.linear, qp.constant, qp.A, qp.c, qp.num_p, qp.num_v,
            qp.rank, None if seed is None else np.asarray(seed, dtype=bool)[qp.row_ids])

    # ------------------------------------------------------------------ solve
    def solve(self, levels: Sequence[Level], warm_start: Optional[HqpWarmStart] = None,
              validate: bool = True, details: bool = True) -> HqpResult:
        """Solves the cascade; ``levels`` are ordered highest priority first.

        A pure function of its arguments: ``warm_start`` (None, or the
        ``result.warm_start`` of an earlier call of any instance) only seeds the
        working sets; one of another structure is ignored, and y does not depend on
        it. ``validate=False`` is the path of a trusted builder
        (`hid_drake.hierarchy.build_levels`): shapes are checked by the core only,
        NaN / inf raise ValueError naming level and field. ``details=False`` (the
        control loop) skips the per-level `LevelResult` objects: ``result.levels``
        is empty, the per-level statuses and norms are in ``result.level_status``,
        ``inequality_slack_norms`` and ``equality_residual_norms``.
        """
        t_start = _perf()
        n = self.num_variables
        check = validate_level if validate else trusted_level
        vls = [check(lv, i, n) for i, lv in enumerate(levels)]
        structure = (n,) + tuple((L.m, L.k) for L in vls)
        failed = self._cascade.solve(
            [(L.name, _c_array(L.VA), _c_array(L.Va), _c_array(L.WB), _c_array(L.Wb))
             for L in vls],
            _seeds(warm_start, structure, len(vls)), self._solve_program)
        return self._result(failed, [L.name for L in vls], structure, t_start, details)

    def solve_written(self, writer, level_names: Sequence[str], structure: tuple,
                      warm_start: Optional[HqpWarmStart] = None,
                      details: bool = False) -> HqpResult:
        """Solves the cascade on the rows a compiled ``_core.TaskRowWriter`` last wrote
        (the built-in tasks' rows, `hid_drake.inverse_dynamics`): the same cascade and
        result as `solve` on those levels, without the levels passing through Python.
        ``structure``: (num_variables, (rows of A, rows of B) per level), as in
        `HqpWarmStart`."""
        t_start = _perf()
        failed = self._cascade.solve_written(
            writer, _seeds(warm_start, structure, len(level_names)), self._solve_program)
        return self._result(failed, level_names, structure, t_start, details)

    def _result(self, failed: int, level_names: Sequence[str], structure: tuple,
                t_start: float, details: bool) -> HqpResult:
        """The `HqpResult` of the cascade's last solve."""
        cascade = self._cascade
        codes, slack_norms, residual_norms, working = cascade.summary()
        statuses = [_STATUS[code] for code in codes]
        failed_level = None if failed < 0 else failed
        status = "success"
        if failed_level is not None:
            status = (f"level {failed} ({level_names[failed]!r}) failed: {self.fallback.name}: "
                      f"{cascade.report(failed).message}")
        result = HqpResult(
            y=cascade.y, levels=[], success=failed_level is None, status=status,
            solve_time=_perf() - t_start, failed_level=failed_level,
            backend="active_set" if self.backend == NATIVE else self.backend,
            program_builds=self.num_program_builds,
            warm_start=HqpWarmStart(structure, {r: _read_only(w) for r, w in enumerate(working)
                                                if w is not None}),
            level_solutions=[], level_names=list(level_names), level_status=statuses,
            inequality_slack_norms=slack_norms, equality_residual_norms=residual_norms)
        if details:
            for r, name in enumerate(level_names):
                rep = cascade.report(r)
                st = statuses[r]
                qp = None
                if st in ("solved", "solved_fallback", "trivial", "failed"):
                    qp = LevelQp(*cascade.level_qp(r))
                solved = st in ("solved", "solved_fallback", "trivial")
                result.levels.append(LevelResult(
                    index=r, name=name, status=st, inequality_slack=rep.inequality_slack,
                    equality_residual=rep.equality_residual, cost=rep.cost,
                    optimal_cost=rep.optimal_cost, rank=rep.rank,
                    nullspace_dim=rep.nullspace_dim,
                    solver=("active_set" if st == "solved" and self.backend == NATIVE else
                            self.fallback.name if st in ("solved", "solved_fallback", "failed")
                            else ""),
                    iterations=rep.iterations, message=rep.message, qp=qp))
                result.level_solutions.append(rep.x if solved else None)
        return result


def _seeds(warm_start: Optional[HqpWarmStart], structure: tuple, num_levels: int) -> list:
    """The working set of each level that seeds its solve (None: cold): ``warm_start``'s
    when it was made for this ``structure``, else none."""
    if warm_start is not None and not isinstance(warm_start, HqpWarmStart):
        raise ValueError(f"warm_start must be an HqpWarmStart or None, got "
                         f"{type(warm_start).__name__}")
    seeds = warm_start.working_sets if (warm_start is not None
                                        and warm_start.structure == structure) else {}
    return [seeds.get(r) for r in range(num_levels)]


def _read_only(a: np.ndarray) -> np.ndarray:
    """A fresh array of the core's, made read-only in place (no copy)."""
    a.flags.writeable = False
    return a


def _c_array(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous float64 array (the core reads the caller's memory)."""
    if a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)
