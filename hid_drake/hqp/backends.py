"""QP backends of Drake's pip wheel for the cascade's fallback, with their default settings.

Each backend is a persistent ``pydrake.solvers`` solver instance plus a prebuilt
``SolverOptions``; ``Solve(prog, initial_guess, options, result)`` is called on it directly
(never ``pydrake.solvers.Solve``, which re-chooses a solver on every call).

Warm starting (checked on Drake 1.51.1 by comparing iteration counts with and without an
initial guess, see ``benchmarks/bench_hqp.py --check-warm-start``):

* ``osqp``: uses the primal initial guess (iterations per Table II cascade on a slowly
  varying trajectory: 2150 cold -> 614 warm; 75 -> 25 on a single random QP).
* ``clarabel``: interior point method, ignores it (13.9 iterations either way).
* ``scs``, ``clp``: not measured to use it.  ``snopt``, ``ipopt``: NLP solvers, they use
  it, but are far too slow for this use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict

from pydrake.solvers import (
    ClarabelSolver,
    ClpSolver,
    IpoptSolver,
    OsqpSolver,
    ScsSolver,
    SnoptSolver,
    SolverOptions,
)

__all__ = ["BACKENDS", "Backend"]


@dataclass
class BackendSpec:
    factory: Callable
    default_options: Dict[str, object] = field(default_factory=dict)
    uses_initial_guess: bool = False
    # options of a second attempt when the first fails (looser tolerances)
    retry_options: Dict[str, object] = field(default_factory=dict)


# Tolerances are tightened from the solvers' defaults because the optimal slacks of each
# level are carried as constraints into every lower level: a sloppy solve at level r makes
# the lower levels optimise over a wrong (too loose) optimal set.
BACKENDS: Dict[str, BackendSpec] = {
    "clarabel": BackendSpec(ClarabelSolver, {
        "tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9,
        "tol_ktratio": 1e-8,
    }, uses_initial_guess=False, retry_options={
        "tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8, "tol_ktratio": 1e-6}),
    "osqp": BackendSpec(OsqpSolver, {
        "eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": 1, "max_iter": 20000,
        "polish_refine_iter": 5, "warm_starting": 1, "verbose": 0,
        # every level QP is bounded below (sum of squares): never report unboundedness
        "eps_dual_inf": 1e-15,
    }, uses_initial_guess=True, retry_options={"eps_abs": 1e-5, "eps_rel": 1e-5,
                                               "max_iter": 50000}),
    "scs": BackendSpec(ScsSolver, {"eps_abs": 1e-7, "eps_rel": 1e-7},
                       uses_initial_guess=False),
    "clp": BackendSpec(ClpSolver, {}, uses_initial_guess=False),
    "snopt": BackendSpec(SnoptSolver, {}, uses_initial_guess=True),
    "ipopt": BackendSpec(IpoptSolver, {"tol": 1e-10, "print_level": 0},
                         uses_initial_guess=True),
}


class Backend:
    """A persistent solver instance with its options (built once per cascade solver)."""

    def __init__(self, name: str, options: Dict[str, object] | None = None):
        if name not in BACKENDS:
            raise ValueError(f"unknown backend {name!r}; choose one of {sorted(BACKENDS)}")
        spec = BACKENDS[name]
        self.name = name
        self.solver = spec.factory()
        if not self.solver.available() or not self.solver.enabled():
            raise ValueError(f"backend {name!r} is not available/enabled in this Drake build")
        self.uses_initial_guess = spec.uses_initial_guess
        merged = dict(spec.default_options)
        merged.update(options or {})
        self.option_values = merged
        self.options = self._make_options(merged)
        self.retry_options = None
        if spec.retry_options:
            retry = dict(merged)
            retry.update(spec.retry_options)
            self.retry_options = self._make_options(retry)

    def _make_options(self, values):
        options = SolverOptions()
        sid = self.solver.solver_id()
        for key, value in values.items():
            if isinstance(value, bool):
                value = int(value)
            options.SetOption(sid, key, value)
        return options
