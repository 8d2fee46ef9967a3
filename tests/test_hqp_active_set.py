"""Tests of the warm-started active-set fast path of the HQP cascade (the default).

Its answers are compared with the Clarabel-only cascade (``active_set_fast_path=False``)
and the brute-force reference of ``tests/test_hqp.py``, on random hierarchies, on slowly
varying sequences (the controller's situation), and with a deliberately wrong working set.
"""

import dataclasses

import numpy as np
import pytest

from hid_drake.hqp import HierarchicalQpSolver, Level
from test_hqp import _costs, random_hierarchy, reference_costs  # tests/ is on sys.path


def _shifted(levels, t, scale=1e-3):
    return [Level(A=lv.A, a=None if lv.a is None else lv.a + scale * t, B=lv.B,
                  b=None if lv.b is None else lv.b + scale * t,
                  inequality_weights=lv.inequality_weights,
                  equality_weights=lv.equality_weights, name=lv.name) for lv in levels]


def _feasible_hierarchy(rng, n=8):
    """A physics-like first level (exactly satisfiable equalities, feasible inequalities,
    some active at the optimum) above conflicting task levels."""
    y0 = rng.standard_normal(n)
    B1 = rng.standard_normal((3, n))
    A1 = rng.standard_normal((6, n))
    a1 = -A1 @ y0 - rng.uniform(0.0, 0.3, 6)
    a1[:2] = -A1[:2] @ y0  # active at y0
    A2 = rng.standard_normal((3, n))
    return [Level(A=A1, a=a1, B=B1, b=-B1 @ y0, name="physics"),
            Level(A=A2, a=rng.standard_normal(3) - 1.0, B=rng.standard_normal((4, n)),
                  b=rng.standard_normal(4), name="tasks"),
            Level(B=np.eye(n), b=rng.standard_normal(n), name="regulariser")]


def test_fast_path_matches_clarabel_and_reference_on_random_hierarchies():
    rng = np.random.default_rng(101)
    used = 0
    for trial in range(25):
        n, levels = random_hierarchy(rng, n=6, num_levels=4)
        fast = HierarchicalQpSolver(n)
        slow = HierarchicalQpSolver(n, active_set_fast_path=False)
        warm = None
        for t in range(4):
            lv_t = _shifted(levels, t)
            res, ref = fast.solve(lv_t, warm), slow.solve(lv_t)
            warm = res.warm_start
            assert res.success, res.status
            used += sum(lv.status == "solved_active_set" for lv in res.levels)
            np.testing.assert_allclose(_costs(res), _costs(ref), rtol=2e-4, atol=2e-5,
                                       err_msg=f"{trial} {t}\n{res.summary()}\n"
                                               f"{ref.summary()}")
        np.testing.assert_allclose(_costs(res), reference_costs(lv_t, n), rtol=2e-4,
                                   atol=2e-5, err_msg=res.summary())
    assert used > 20


def test_fast_path_on_a_slowly_varying_feasible_hierarchy():
    """The controller's situation: the first level is feasible with zero cost, and the
    fast path solves every level after the first call, with the optimal costs."""
    rng = np.random.default_rng(5)
    levels = _feasible_hierarchy(rng)
    n = 8
    fast = HierarchicalQpSolver(n)
    slow = HierarchicalQpSolver(n, active_set_fast_path=False)
    statuses = []
    warm = None
    for t in range(30):
        lv_t = _shifted(levels, t, 1e-4)
        res, ref = fast.solve(lv_t, warm), slow.solve(lv_t)
        warm = res.warm_start
        statuses.append([lv.status for lv in res.levels])
        np.testing.assert_allclose(_costs(res), _costs(ref), rtol=1e-6, atol=1e-8)
        # the zero-cost physics level is met exactly, not within the backend tolerance
        assert res.levels[0].equality_residual_norm < 1e-9
        assert res.levels[0].max_inequality_slack <= 1e-7
    assert all(s[0] == "solved_active_set" for s in statuses[1:])
    np.testing.assert_allclose(_costs(res), reference_costs(lv_t, n), rtol=2e-4, atol=2e-5)


@pytest.mark.parametrize("guess", ["all", "random"])
def test_wrong_working_set_falls_back_to_the_optimum(guess):
    rng = np.random.default_rng(9)
    for trial in range(10):
        n, levels = random_hierarchy(rng, n=6, num_levels=4)
        fast = HierarchicalQpSolver(n)
        warm = fast.solve(levels).warm_start
        corrupted = dataclasses.replace(warm, hard_sets={  # corrupt every stored set
            r: (np.ones_like(W) if guess == "all" else rng.uniform(size=W.shape) < 0.5)
            for r, W in warm.hard_sets.items()})
        res = fast.solve(levels, corrupted)
        ref = HierarchicalQpSolver(n, active_set_fast_path=False).solve(levels)
        assert res.success
        np.testing.assert_allclose(_costs(res), _costs(ref), rtol=2e-4, atol=2e-5,
                                   err_msg=res.summary())


def test_spread_singular_values_leave_no_residual_at_an_active_row():
    """Exactly satisfiable equalities with singular values spread over 1e4 and an active
    inequality: the regularisation must not trade the residual for a smaller |y| (it gave
    1e-3 N on the controller's physics level)."""
    rng = np.random.default_rng(3)
    n = 10
    U, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    B = U @ np.diag([300.0, 10.0, 0.3, 0.03]) @ V[:4]
    y0 = 50.0 * rng.standard_normal(n)
    A = rng.standard_normal((3, n))
    a = -A @ y0 + np.array([5.0, -1.0, -2.0])  # row 0 cuts off the minimum-norm point
    level = Level(A=A, a=a, B=B, b=-B @ y0, name="physics")
    for solver in (HierarchicalQpSolver(n), HierarchicalQpSolver(n)):
        warm = None
        for _ in range(2):  # cold, then warm
            res = solver.solve([level], warm)
            warm = res.warm_start
            assert res.levels[0].equality_residual_norm < 1e-9, res.summary()
            assert res.levels[0].max_inequality_slack < 1e-8


def _perturbed(levels, rng, eps):
    out = []
    for L in levels:
        fields = {f: None if getattr(L, f) is None else getattr(L, f) + eps * rng.standard_normal(np.shape(getattr(L, f)))
                  for f in ("A", "a", "B", "b")}
        out.append(Level(**fields, inequality_weights=L.inequality_weights,
                         equality_weights=L.equality_weights, name=L.name))
    return out


@pytest.mark.parametrize("seed", [20, 3, 11])
def test_warm_solver_history_does_not_change_the_optimum(seed):
    """A control-loop-like sequence of slowly varying hierarchies: the warm
    solver (working sets, hard attempts, skips carried across calls) reaches the
    same per-level optimal costs as a fresh solver at every step (found a 2 %
    excess when a near-active row was taken as inactive)."""
    rng = np.random.default_rng(seed)
    n, levels = random_hierarchy(rng)
    warm, warm_start = HierarchicalQpSolver(n), None
    for step in range(40):
        levels = _perturbed(levels, rng, 0.01)
        a, b = warm.solve(levels, warm_start), HierarchicalQpSolver(n).solve(levels)
        warm_start = a.warm_start
        if not (a.success and b.success):
            continue
        for ca, cb in zip(_costs(a), _costs(b)):
            assert abs(ca - cb) <= 1e-4 * (1.0 + abs(cb)), (step, _costs(a), _costs(b))
            if abs(ca - cb) > 1e-9 * (1.0 + abs(cb)):
                break  # a different (tolerance-level) optimum above: lower levels are incomparable


@pytest.mark.parametrize("seed", [1, 20])
def test_prepare_builds_every_program_up_front(seed, monkeypatch):
    """After prepare(), a control loop over the same structure builds no new
    backend program (the expensive first builds, ~0.1 s), and prepare leaves no
    warm-start state that changes results."""
    import hid_drake.hqp.solver as solver_module
    built = []
    original = solver_module.HierarchicalQpSolver._get_program

    def traced(self, key, factory):
        before = self.num_program_builds
        program = original(self, key, factory)
        if self.num_program_builds != before and key[0] in ("hard", "qp"):
            built.append(key)
        return program
    monkeypatch.setattr(solver_module.HierarchicalQpSolver, "_get_program", traced)
    rng = np.random.default_rng(seed)
    n, levels = random_hierarchy(rng)
    solver = HierarchicalQpSolver(n)
    solver.prepare(levels)
    built.clear()
    first = solver.solve(levels)
    assert built == []
    fresh = HierarchicalQpSolver(n).solve(levels)
    np.testing.assert_array_equal(_costs(first), _costs(fresh))
    built.clear()  # (the fresh solver's own builds)
    warm = first.warm_start
    for _ in range(30):   # new right-hand sides: same ranks, so same structure
        levels = [Level(A=L.A, a=None if L.a is None else L.a + 0.2 * rng.standard_normal(L.a.shape),
                        B=L.B, b=None if L.b is None else L.b + 0.2 * rng.standard_normal(L.b.shape),
                        inequality_weights=L.inequality_weights, equality_weights=L.equality_weights,
                        name=L.name) for L in levels]
        warm = solver.solve(levels, warm).warm_start
    assert built == []


@pytest.mark.parametrize("seed", [4, 12])
def test_solve_is_a_pure_function_of_its_arguments(seed):
    """Same levels and warm start: bit-identical results, whatever the instance has
    solved before (the warm start is the only history, and it is an argument)."""
    rng = np.random.default_rng(seed)
    n, levels = random_hierarchy(rng, n=7, num_levels=4)
    used = HierarchicalQpSolver(n)
    warm = None
    for _ in range(15):  # an instance that has seen other problems
        other = _perturbed(levels, rng, 0.05)
        warm = used.solve(other, warm).warm_start
    for start in (None, warm):
        a = used.solve(levels, start)
        b = HierarchicalQpSolver(n).solve(levels, start)
        np.testing.assert_array_equal(a.y, b.y)
        assert [lv.status for lv in a.levels] == [lv.status for lv in b.levels]


def test_warm_start_of_another_structure_is_ignored_and_bad_type_rejected():
    rng = np.random.default_rng(8)
    n, levels = random_hierarchy(rng, n=6, num_levels=3)
    _, other = random_hierarchy(rng, n=6, num_levels=4)
    foreign = HierarchicalQpSolver(n).solve(other).warm_start
    np.testing.assert_array_equal(HierarchicalQpSolver(n).solve(levels, foreign).y,
                                  HierarchicalQpSolver(n).solve(levels).y)
    with pytest.raises(ValueError, match="warm_start"):
        HierarchicalQpSolver(n).solve(levels, warm_start={"hard_sets": {}})
