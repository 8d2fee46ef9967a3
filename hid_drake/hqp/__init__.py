"""Hierarchical QP cascade (Herzog et al., ICRA 2014, Sect. II-B, Eqs. 5-11).

Pure math: only numpy and ``pydrake.solvers`` (no Drake systems).

Problem
-------
Levels i = 1..L (highest priority first) hold rows ``A_i y + a_i <= 0`` and
``B_i y + b_i = 0`` with diagonal weights V_i, W_i (Eqs. 3, 4, 6, 7). Level r solves
(Eqs. 8-11), over the directions Z left free by the levels above::

    min_{u, v}  ||v||^2 + ||W_r (B_r (y*_{r-1} + Z u) + b_r)||^2
    s.t.        V_r (A_r (y*_{r-1} + Z u) + a_r) <= v
                carried rows of the levels above (Eq. 9)

and y*_r = y*_{r-1} + Z u*. The result is the lexicographic optimum: no lower level
can worsen a higher level's cost (beyond ``slack_tolerance``).

One algorithm per level (`HierarchicalQpSolver`)
------------------------------------------------
* Nullspace (Eq. 8): the column-pivoted QR (W_r B_r Z)^T P = Q R gives the rank r
  (|R_ii| > rank_tolerance max(|R_00|, 1)) and the rotated basis Zr = Z Q, in which
  W_r B_r Zr = P [R_1^T 0]; the QR R_1^T = Q_2 T then gives the level's equality cost
  ||u + g||^2 + const in the scaled coordinates u = T p_ranked (g = Q_2^T P^T w0).
  The other directions are "flat": the level's cost does not depend on them. (QR,
  not an SVD: the same subspaces and costs for less work, see the README's
  performance section; the rank rule compares |R_ii| instead of singular values.)
* The level QP over x = [u; p_flat; v] then has a DIAGONAL Hessian: 2 on the ranked
  coordinates u and on the slacks v, exactly 0 on the flat directions. It is solved
  by a primal active-set method whose equality-constrained steps are exact: the flat
  coordinates take the minimum-norm value the working rows need (the limit of a
  vanishing Tikhonov term; a finite one biases the level's optimum, because flat
  directions carry torques and forces of 10^2..10^3 and a 1e-8 term outweighs a
  1e-5 residual). Iterates stay feasible, ties are broken by the smallest index
  (Bland's rule), and the working set of the previous call is the warm start: on a
  control loop one equality-constrained solve usually verifies it. At the end the flat
  coordinates are put at their minimum-norm value on the final working set, so the
  answer depends on the working set reached, not on the path or the warm start.
* One acceptance test: every row feasible within kkt_tolerance (1 + |c|), every
  multiplier >= -kkt_tolerance (1 + max|lam|) (default 1e-9). When the method does not
  reach it (iteration cap, singular working set), the level's MathematicalProgram
  (built once per shape, updated with UpdateCoefficients, over the orthonormal
  coordinates [p_ranked; p_flat; v], which interior-point solvers handle better than
  the scaled u; see `HierarchicalQpSolver.level_program`) is solved by Clarabel: the
  one fallback.
* Carried rows (Eq. 9): after level r, a row held active with a positive multiplier is
  active in every optimum of the level (a convex QP's multipliers serve every optimal
  point), so the lower levels move in its nullspace; this includes every violated own
  row (multiplier 2 v* > 0). The other own rows are carried as
  V(Ay + a) <= v* + slack_tolerance (1 + |V a|), never tighter than at the current
  point, so x = 0 is always feasible for every lower level. This also removes the
  degeneracy that carried-but-fixed rows cause.
* Pure function: ``solve(levels, warm_start)`` keeps no history; the working sets are
  returned as ``result.warm_start`` (`HqpWarmStart`) and passed back by the caller (the
  controller keeps them in its Context).
"""

from .level import Level
from .result import HqpResult, LevelQp, LevelResult
from .solver import HierarchicalQpSolver, HqpWarmStart
from .backends import BACKENDS

__all__ = ["Level", "HierarchicalQpSolver", "HqpWarmStart", "HqpResult", "LevelQp", "LevelResult", "BACKENDS"]
