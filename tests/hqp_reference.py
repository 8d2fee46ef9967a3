"""The brute-force reference of the hierarchical QP cascade and random hierarchies, for
tests/test_hqp.py and tests/test_hqp_active_set.py (a helper module, not a test module).

Each level is solved over the full y (no nullspace, no rotation), with every higher
level's optimum imposed explicitly (its equality residuals and inequality slacks held at
their optimal values within a tolerance), by a different Drake backend (SNOPT, an
active-set SQP method) than the cascade's default (Clarabel, interior point).
"""

from pathlib import Path

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SnoptSolver, SolverOptions

from hid_drake.hqp import Level

REF_TOL = 1e-7


def _rows(level, n):
    VA = np.zeros((0, n)) if level.A is None else np.asarray(level.A, float)
    Va = np.zeros(VA.shape[0]) if level.a is None else np.asarray(level.a, float)
    WB = np.zeros((0, n)) if level.B is None else np.asarray(level.B, float)
    Wb = np.zeros(WB.shape[0]) if level.b is None else np.asarray(level.b, float)
    if level.inequality_weights is not None:
        wv = np.asarray(level.inequality_weights, float)
        VA, Va = wv[:, None] * VA, wv * Va
    if level.equality_weights is not None:
        ww = np.asarray(level.equality_weights, float)
        WB, Wb = ww[:, None] * WB, ww * Wb
    return VA, Va, WB, Wb


def reference_costs(levels, n, tol=REF_TOL):
    """Brute force: level r over the full y with the optima of levels < r as constraints."""
    solver = SnoptSolver()
    opts = SolverOptions()
    for key in ("Major optimality tolerance", "Major feasibility tolerance",
                "Minor feasibility tolerance"):
        opts.SetOption(solver.solver_id(), key, 1e-9)
    clarabel, clarabel_opts = ClarabelSolver(), SolverOptions()
    for key, value in {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10,
                       "tol_ktratio": 1e-8, "max_iter": 500}.items():
        clarabel_opts.SetOption(clarabel.solver_id(), key, value)
    fixed = []  # (VA, bound, WB, w_lo, w_hi)
    costs = []
    for lv in levels:
        VA, Va, WB, Wb = _rows(lv, n)
        if VA.shape[0] + WB.shape[0] == 0:  # nothing to optimise
            costs.append(0.0)
            continue
        prog = MathematicalProgram()
        y = prog.NewContinuousVariables(n, "y")
        m = VA.shape[0]
        if WB.shape[0]:
            prog.AddQuadraticCost(2 * WB.T @ WB, 2 * WB.T @ Wb, Wb @ Wb, y, is_convex=True)
        if m:
            v = prog.NewContinuousVariables(m, "v")
            prog.AddQuadraticCost(2 * np.eye(m), np.zeros(m), 0.0, v, is_convex=True)
            prog.AddLinearConstraint(np.hstack([VA, -np.eye(m)]), np.full(m, -np.inf),
                                     -Va, np.concatenate([y, v]))
        for (CA, cb, CB, lo, hi) in fixed:
            if CA.shape[0]:
                prog.AddLinearConstraint(CA, np.full(CA.shape[0], -np.inf), cb, y)
            if CB.shape[0]:
                prog.AddLinearConstraint(CB, lo, hi, y)
        res = solver.Solve(prog, None, opts)
        if not res.is_success():
            # SNOPT's path depends on the CPU's BLAS kernels (info 41 on one trial on another
            # machine): the same program then goes to a second, interior-point method
            res = clarabel.Solve(prog, None, clarabel_opts)
        assert res.is_success(), res.get_solution_result()
        ys = res.GetSolution(y)
        vs = np.maximum(VA @ ys + Va, 0.0)
        ws = WB @ ys + Wb
        costs.append(float(vs @ vs + ws @ ws))
        fixed.append((VA, vs - Va + tol, WB, ws - Wb - tol, ws - Wb + tol))
    return np.array(costs)


# ----------------------------------------------------------------------------- generator
def random_hierarchy(rng, n=None, num_levels=None):
    """2-6 levels, mixed rows, rank-deficient stacks, infeasible and conflicting levels."""
    n = int(rng.integers(3, 9)) if n is None else n
    L = int(rng.integers(2, 7)) if num_levels is None else num_levels
    levels, all_eq, all_in = [], [], []
    for i in range(L):
        m = int(rng.integers(0, 5))
        k = int(rng.integers(0, 4))
        A = rng.standard_normal((m, n))
        a = rng.standard_normal(m) - 0.5
        B = rng.standard_normal((k, n))
        b = rng.standard_normal(k)
        kind = rng.integers(0, 5)
        if kind == 0 and k >= 2:  # rank-deficient within the level
            B[1] = 2.0 * B[0]
        if kind == 1 and all_eq:  # conflicts with (or duplicates) a higher equality
            src = all_eq[int(rng.integers(len(all_eq)))]
            B = np.vstack([B, src]) if k else src[None, :]
            b = np.concatenate([b, [rng.standard_normal()]])
        if kind == 2 and m >= 1:  # infeasible inequalities inside the level
            A = np.vstack([A, -A[0]])
            a = np.concatenate([a, [-a[0] + 1.0 + rng.uniform()]])
        if kind == 3 and all_in:  # conflicts with a higher inequality
            src = all_in[int(rng.integers(len(all_in)))]
            A = np.vstack([A, -src])
            a = np.concatenate([a, [2.0]])
        m, k = A.shape[0], B.shape[0]
        wv = rng.uniform(0.2, 2.0, m) if rng.uniform() < 0.5 else None
        ww = rng.uniform(0.2, 2.0, k) if rng.uniform() < 0.5 else None
        all_eq.extend(B)
        all_in.extend(A)
        levels.append(Level(A=A if m else None, a=a if m else None,
                            B=B if k else None, b=b if k else None,
                            inequality_weights=wv, equality_weights=ww, name=f"L{i}"))
    return n, levels


def _costs(result):
    return np.array([lv.cost for lv in result.levels])


# ----------------------------------------------------------------------------- tests
# max_iterations=1 sends every level with rows to the fallback (Clarabel on the
# level's MathematicalProgram): both paths are checked against the reference.


# ----------------------------------------------------------------------------- recorded
# closed-loop cascades of the controller (tests/data, made by tests/benchmarks/record_cascades.py)
DATA = Path(__file__).parent / "data" / "recorded_cascades.npz"
FIELDS = ("A", "a", "B", "b", "inequality_weights", "equality_weights")
HIERARCHIES = ("table1_stepping", "table2_balance", "table3_tracking")


def load_stacks(hierarchy, part):
    z = np.load(DATA)
    stacks = []
    for k in range(int(z[f"{hierarchy}/{part}/count"])):
        levels = []
        for j in range(int(z[f"{hierarchy}/{part}/{k}/levels"])):
            key = f"{hierarchy}/{part}/{k}/{j}"
            levels.append(Level(**{f: (z[f"{key}/{f}"] if f"{key}/{f}" in z else None)
                                   for f in FIELDS}, name=str(z[f"{key}/name"])))
        stacks.append(levels)
    return stacks
