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

Backend choice
--------------
See ``benchmarks/bench_hqp.py``.  BACKEND_CHOICE_NOTES below records the measurement.
"""

from .level import Level
from .result import HqpResult, LevelResult
from .solver import HierarchicalQpSolver
from .backends import BACKENDS

__all__ = ["Level", "HierarchicalQpSolver", "HqpResult", "LevelResult", "BACKENDS"]
