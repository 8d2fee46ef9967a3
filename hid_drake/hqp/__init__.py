"""Hierarchical QP cascade (Herzog et al., ICRA 2014, Sect. II-B, Eqs. 5-11).

Pure math: only numpy and ``pydrake.solvers`` (no Drake systems).

Problem
-------
Levels i = 1..L (highest priority first) hold rows ``A_i y + a_i <= 0`` and
``B_i y + b_i = 0`` with diagonal weights V_i, W_i (Eqs. 3, 4, 6, 7).  Level r solves
(Eqs. 8-11)::

    min_{u, v}  ||v||^2 + ||W_r (B_r (y*_{r-1} + Z_{r-1} u) + b_r)||^2
    s.t.        V_r (A_r (y*_{r-1} + Z_{r-1} u) + a_r) <= v
                V_j (A_j (y*_{r-1} + Z_{r-1} u) + a_j) <= v_j* + tol_j      for all j < r

and sets y*_r = y*_{r-1} + Z_{r-1} u*.  The result is the lexicographic optimum: no lower
level can worsen a higher level's cost (beyond the tolerances below).

Implementation notes
--------------------
* Nullspace (Eq. 8), computed incrementally: with the SVD W_r B_r Z_{r-1} = U S V^T, the
  level is solved in the rotated basis Zt = Z_{r-1} V (same space, orthonormal columns), in
  which the equality cost is diagonal: sum_i (s_i u_i + (U^T w)_i)^2.  Then
  Z_r = Zt[:, rank:], i.e. Z_r = Z_{r-1} null(W_r B_r Z_{r-1}).  The rank counts
  s_i > rank_tolerance * max(s_max, 1) (default 1e-9); rank-deficient stacks are normal.
  When the nullspace becomes empty, the remaining levels are fully determined: they are
  reported (status ``"determined"``) at the final y and not solved.
* Carried slacks (Eq. 9) are recomputed exactly from the returned y after each level,
  v_r* = max(0, V_r (A_r y + a_r)), and carried with tol = slack_tolerance * (1 + |V_r a_r|)
  (default 1e-8).  In addition each carried bound is never tighter than its value at u = 0,
  so u = 0 is always feasible for every lower level even when a backend returned a slightly
  infeasible point; the possible drift of a higher level is then the sum of the backends'
  feasibility errors (reported as ``LevelResult.cost_drift``).
* Program caching: each level is a ``MathematicalProgram`` over x = [u (z), v (m)] with one
  QuadraticCost on u, a fixed one on v, and one LinearConstraint holding the level's own
  rows and the carried rows.  It is cached under the key (z, m, m_carried), i.e. the level
  sizes AND the nullspace dimension z of the higher levels (a different rank changes z, so
  the key includes it rather than padding Z, which would add useless variables).  Levels of
  equal sizes share a program; a later solve with the same sizes only calls
  ``UpdateCoefficients`` (``num_program_builds`` counts builds).  The backend solver and
  its ``SolverOptions`` are persistent; ``solver.Solve(prog, guess, options, result)`` is
  called on the instance.
* Equality-only levels (``equality_fast_path``): the unconstrained least-squares program
  over the rank leading coordinates is solved with Drake's EqualityConstrainedQPSolver; if
  the point satisfies every carried inequality it is optimal; otherwise the full QP runs.
* Warm start: the previous call's y*_r of each level (same level sizes) is projected onto
  the current nullspace, u0 = Zt^T (y_prev_r - y*_{r-1}), and passed as initial guess.
  Drake 1.51.1's OSQP wrapper uses it; Clarabel (interior point) ignores it.

* Regularisation: every level QP gets + 1e-10 (1 + max H_ii) |u_i|^2 on the directions
  i >= rank its equalities do not determine (the next nullspace).  Without it those
  directions are flat and Clarabel returned |y| ~ 1e5 along them, after which the lower
  levels' tolerances were meaningless (found by the reference test).  It is NOT put on
  the ranked directions: there it biased the level's own optimum by ~reg max(s)^2/s_i^2
  (1e-4 relative with the controller's physics level, singular values 0.06 .. 53), the
  cause of its 1e-3 N Newton-Euler residual.  The active-set fast path takes the
  reg -> 0 limit exactly (the physics residual is now ~1e-12).

Default path: warm-started active set (``active_set_fast_path=True``)
--------------------------------------------------------------------
For every level with inequality rows (own or carried), before any backend: a primal-dual
active-set method on the level's HARD QP (own rows hard, no slack variables), in numpy
(Schur complement of the diagonal Hessian; measured 15 us per equality-constrained solve
against 50 us through a MathematicalProgram with Drake's EqualityConstrainedQPSolver).
The working set is the previous call's (same structure, same level), so on a control
loop one solve usually verifies it.  The KKT point is accepted as the level's optimum
only if it is (a) feasible with a zero equality residual (then optimal whatever its
multipliers: the cost's lower bound is reached) or (b) a KKT point whose own-row
multipliers are ~0 (then the slack QP's optimum has v = 0).  Otherwise the level falls
back to the previous machinery: the semi-smooth active set on the slack QP when the last
solution had positive own slacks, then Clarabel (hard attempt, slack QP, retry with looser
tolerances), whose solution seeds the next working set.  Failure reporting is unchanged
(a level can only fail in the backend).

Measured (2-core shared machine, same run each): the real controller's HQP
(``benchmarks/bench_controller.py``, push scenario, replayed states) takes the fast path
on 100 % of the levels of 1001 ticks for both formulations: median 2.8 -> 0.43 ms
(decomposed) and 3.3 -> 0.48 ms (full), with per-level costs equal to or below those
of a tight-tolerance Clarabel cascade.  On the benchmark's fake biped the task levels
bind (accelerations beyond the limits), their slack QP goes to Clarabel: Table II warm
2.6 -> 1.3 ms, Table III warm 2.9 -> 2.7 ms; cold (independent random instances, no
working set) the cheap 3-iteration probe costs +10-20 % (2.5 -> 2.8 ms, 3.0 -> 3.6 ms).
* ``backend="active_set"`` (experimental): solves a level as an equality-constrained QP
  (Drake's EqualityConstrainedQPSolver) on the previous call's working sets (violated own
  rows, active carried rows), accepts it only when the KKT conditions of the slack QP hold,
  and otherwise falls back to ``fallback_backend`` (Clarabel), whose solution seeds the
  working sets of the next call.

Backend choice (default ``"clarabel"``)
---------------------------------------
Measured with ``benchmarks/bench_hqp.py --accuracy`` (2-core machine, Drake 1.51.1) on
hierarchies with the sizes of the paper's Tables II and III (n = 32):

============  ======  =============  ==============  ==================================
backend       table   median cold/   max rel. cost   failures (300 solves)
                      warm [ms]      error vs tight
============  ======  =============  ==============  ==================================
clarabel      II      2.5 / 2.4      5e-9            0
clarabel      III     3.0 / 3.0      2.5e-6          0 (3 before the retry with looser
                                                     tolerances)
osqp          II      13.5 / 3.5     1.4e-4          0
osqp          III     21-30 / 36-115 --              135-189 (iteration limit)
scs           II      3.5 / 3.5      6e-8            0
scs           III     253 / 305      7e-5            0
active_set    II      2.9 / 3.2      2e-9            0
active_set    III     2.9 / 2.7      2.7e-6          0
============  ======  =============  ==============  ==================================

Clarabel (interior point) is the only backend that is both accurate (the carried slacks
need it) and robust on these problems; OSQP is fast only when warm started (its Drake
wrapper does use the initial guess: iterations drop ~3x), but at the accuracy the cascade
needs it hits its iteration limit on the lower levels of Table III.  SCS is inaccurate and
slow on the 5-level problem; CLP (QP is unsupported officially), IPOPT and SNOPT are 2-10x
slower.  Time is dominated by the backend's ``Solve`` (~75-85 %: Clarabel spends
~0.17 ms in setup and ~0.1 ms per iteration on a level with 32+44 variables; 5-13
iterations); numpy (SVD, products) and the Drake call/update overhead are the rest.  The
paper's targets (Table II <= 0.3 ms, Table III <= 0.7 ms) are NOT met by the backend
alone (~8x and ~4x off); the table above is measured with ``active_set_fast_path=False``.
"""

from .level import Level
from .result import HqpResult, LevelResult
from .solver import HierarchicalQpSolver, HqpWarmStart
from .backends import BACKENDS

__all__ = ["Level", "HierarchicalQpSolver", "HqpWarmStart", "HqpResult", "LevelResult", "BACKENDS"]
