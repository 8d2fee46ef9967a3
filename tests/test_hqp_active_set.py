"""The cascade's one QP algorithm per level (the primal-dual active-set method with
its exact equality-constrained steps) against Drake's solvers on the SAME
MathematicalPrograms, on recorded closed-loop cascades (tests/data, made by
tests/benchmarks/record_cascades.py) and on random hierarchies; and its warm start.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, SolverOptions

from hid_drake.hqp import HierarchicalQpSolver, HqpWarmStart, Level
from hqp_reference import HIERARCHIES, _costs, load_stacks, random_hierarchy, reference_costs

TIGHT = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8,
         "max_iter": 500}
# Table I's levels (43 variables): a feasibility tolerance of 1e-10 stops Clarabel with
# InsufficientProgress on half the ticks; the gap tolerances alone are tight enough
GAP_ONLY = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "max_iter": 500}


def tight_clarabel(settings=None):
    solver, options = ClarabelSolver(), SolverOptions()
    for key, value in (settings or TIGHT).items():
        options.SetOption(solver.solver_id(), key, value)
    return solver, options


def check_levels_against_clarabel(solver, result, rel=2e-7, settings=None):
    """Every level the active set solved: its cost equals Clarabel's optimum of the
    level's own MathematicalProgram (to 2e-7 relative), and its point is feasible there.

    Why not tighter: a combination of working rows whose component in the flat
    directions is below 1e-7 (relative) is left to the ranked coordinates, since
    meeting it with the flat ones would take 1e7 times the residual; that can leave a
    level above the exact optimum. Worst measured on the recorded cascades: 1.2e-7
    (Table III's posture level mid-push); all other levels agree to 1e-9.
    """
    clarabel, options = tight_clarabel(settings)
    checked = 0
    for lv in result.levels:
        if lv.status != "solved" or lv.qp is None:
            continue
        qp = lv.qp
        prog = solver.level_program(qp)
        ref = clarabel.Solve(prog, None, options)
        assert ref.is_success(), ref.get_solution_result()
        x_ref = qp.from_program(ref.GetSolution(prog.decision_variables()))
        ref_cost = qp.cost(x_ref)
        # the active set's x on the same program
        p = x_of(result, lv)
        got = qp.cost(p)
        scale = 1.0 + abs(ref_cost) + np.abs(qp.linear).max() * 1e-6
        assert got <= ref_cost + rel * scale, (lv.name, got, ref_cost)
        assert got >= ref_cost - rel * scale, (lv.name, got, ref_cost)
        if qp.A.shape[0]:
            assert (qp.A @ p - qp.c).max() <= 1e-8 * (1 + np.abs(qp.c).max())
        checked += 1
    return checked


def x_of(result, lv):
    return result.level_solutions[lv.index]


@pytest.mark.parametrize("hierarchy", HIERARCHIES)
def test_recorded_cascades_match_clarabel_on_the_same_programs(hierarchy):
    stacks = load_stacks(hierarchy, "samples")
    solvers = {}
    checked = 0
    for levels in stacks:
        n = levels[0].B.shape[1] if levels[0].B is not None else levels[0].A.shape[1]
        solver = solvers.setdefault(n, HierarchicalQpSolver(n))
        result = solver.solve(levels)
        assert result.success, result.status
        checked += check_levels_against_clarabel(
            solver, result, settings=GAP_ONLY if hierarchy == "table1_stepping" else None)
        # the physics level (feasible in a standing robot) is met exactly
        assert result.levels[0].equality_residual_norm < 1e-8, result.summary()
    assert checked >= len(stacks)


def test_random_hierarchies_match_clarabel_on_the_same_programs():
    rng = np.random.default_rng(101)
    checked = 0
    for _ in range(30):
        n, levels = random_hierarchy(rng, n=6, num_levels=4)
        solver = HierarchicalQpSolver(n)
        result = solver.solve(levels)
        assert result.success, result.status
        checked += check_levels_against_clarabel(solver, result)
    assert checked > 40


# Table II's recorded sequence has rows active (the CoPs saturate during the push);
# Table III's (a 60 N push) has none: there the warm start can only tie.
@pytest.mark.parametrize("hierarchy, fewer", [("table2_balance", True),
                                              ("table3_tracking", False)])
def test_warm_start_gives_the_cold_answer_on_a_recorded_sequence(hierarchy, fewer):
    """Consecutive closed-loop ticks during the push: carrying the working sets from
    tick to tick gives the cold answer (1e-8 relative), in fewer iterations when rows
    are active."""
    stacks = load_stacks(hierarchy, "sequence")
    n = stacks[0][0].B.shape[1]
    solver = HierarchicalQpSolver(n)
    warm, iterations_warm, iterations_cold = None, 0, 0
    for levels in stacks:
        w = solver.solve(levels, warm)
        c = HierarchicalQpSolver(n).solve(levels)
        assert w.success and c.success
        np.testing.assert_allclose(w.y, c.y, rtol=0, atol=1e-8 * (1 + np.abs(c.y).max()))
        iterations_warm += sum(lv.iterations or 0 for lv in w.levels)
        iterations_cold += sum(lv.iterations or 0 for lv in c.levels)
        warm = w.warm_start
    assert iterations_warm < iterations_cold if fewer else iterations_warm <= iterations_cold


@pytest.mark.parametrize("guess", ["all", "random"])
def test_a_wrong_warm_start_still_gives_the_optimum(guess):
    rng = np.random.default_rng(9)
    for _ in range(10):
        n, levels = random_hierarchy(rng, n=6, num_levels=4)
        solver = HierarchicalQpSolver(n)
        cold = solver.solve(levels)
        wrong = dataclasses.replace(cold.warm_start, working_sets={
            r: (np.ones_like(W) if guess == "all" else rng.uniform(size=W.shape) < 0.5)
            for r, W in cold.warm_start.working_sets.items()})
        res = solver.solve(levels, wrong)
        assert res.success
        np.testing.assert_allclose(_costs(res), _costs(cold), rtol=1e-8, atol=1e-10)


def test_warm_start_is_immutable_so_a_deep_copy_is_itself():
    """A Drake Context deep-copies its abstract state at every update: the warm start is
    immutable (read-only mapping and arrays), its deep copy is itself, it pickles."""
    import copy
    import pickle
    rng = np.random.default_rng(4)
    n, levels = random_hierarchy(rng, n=6, num_levels=3)
    warm = HierarchicalQpSolver(n).solve(levels).warm_start
    assert copy.deepcopy(warm) is warm
    assert warm.working_sets
    with pytest.raises(TypeError):
        warm.working_sets[0] = np.zeros(1, bool)
    for working in warm.working_sets.values():
        with pytest.raises(ValueError):
            working[...] = True
    again = pickle.loads(pickle.dumps(warm))
    assert again.structure == warm.structure
    for r, working in warm.working_sets.items():
        np.testing.assert_array_equal(again.working_sets[r], working)


def test_a_vertex_with_a_rounding_error_step_is_optimal_not_a_cycle():
    """A recorded level QP (the stepping run: a foot's load limit ramped to ~0, so its
    friction, CoP and limit rows meet at one point; 6 variables, 50 rows): at the vertex
    the minimiser step has length ~4e-15, whose direction made a row enter and leave
    the working set until the iteration cap (and the fallback: a 6 ms tick). Now: a KKT
    point in a few iterations, Clarabel's optimum of the same program."""
    from hid_drake.hqp.result import LevelQp
    data = np.load(Path(__file__).parent / "data" / "degenerate_level_qp.npz")
    qp = LevelQp(data["hessian_diagonal"], data["linear"], float(data["constant"]), data["A"], data["c"],
                 int(data["num_p"]), int(data["num_v"]), int(data["rank"]), data["row_ids"])
    solver = HierarchicalQpSolver(qp.num_p)
    clarabel, options = tight_clarabel()
    prog = solver.level_program(qp)
    ref = clarabel.Solve(prog, None, options)
    assert ref.is_success()
    ref_cost = qp.cost(qp.from_program(ref.GetSolution(prog.decision_variables())))
    for seed in (None, data["seed"]):
        x, active, lam, iterations = solver.solve_level_qp(qp, seed)   # the level's algorithm
        assert x is not None and iterations < 20
        assert qp.cost(x) == pytest.approx(ref_cost, rel=1e-9, abs=1e-9)
        assert (qp.A @ x - qp.c).max() <= 1e-8 * (1 + np.abs(qp.c).max())
        assert lam.min() >= -1e-9 * (1 + np.abs(lam).max())


def test_spread_singular_values_leave_no_residual_at_an_active_row():
    """Exactly satisfiable equalities with singular values spread over 1e4 and an
    active inequality: the flat directions satisfy the row at no cost, so the
    equalities hold exactly (a Tikhonov term traded them for a smaller |y|)."""
    rng = np.random.default_rng(3)
    n = 10
    U, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    B = U @ np.diag([300.0, 10.0, 0.3, 0.03]) @ V[:4]
    y0 = 50.0 * rng.standard_normal(n)
    A = rng.standard_normal((3, n))
    a = -A @ y0 + np.array([5.0, -1.0, -2.0])  # row 0 cuts off the minimum-norm point
    level = Level(A=A, a=a, B=B, b=-B @ y0, name="physics")
    res = HierarchicalQpSolver(n).solve([level])
    assert res.levels[0].equality_residual_norm < 1e-9, res.summary()
    assert res.levels[0].max_inequality_slack < 1e-8


def test_dependent_violated_row_is_exchanged_not_a_fallback():
    """From (3, 3) the heavily weighted rows x1 <= 1 and x2 <= 1 enter the working set
    first; then x1 + x2 <= 1.5 is violated and is their combination: the ratio test
    swaps a row out instead of failing on a singular working set."""
    levels = [Level(A=[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], a=[-1.0, -1.0, -1.5],
                    inequality_weights=[10.0, 10.0, 1.0], name="box"),
              Level(B=[[1.0, 0.0], [0.0, 1.0]], b=[-3.0, -3.0], name="target")]
    res = HierarchicalQpSolver(2).solve(levels)
    assert res.success and res.levels[1].status == "solved", res.summary()
    # the optimum: the corner of x1 + x2 <= 1.5 closest to (3, 3): (0.75, 0.75)
    np.testing.assert_allclose(res.y, [0.75, 0.75], atol=1e-12)
    np.testing.assert_allclose(_costs(res), reference_costs(levels, 2), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("seed", [4, 12])
def test_solve_is_a_pure_function_of_its_arguments(seed):
    """Same levels and warm start: bit-identical results, whatever the instance has
    solved before (the warm start is the only history, and it is an argument)."""
    rng = np.random.default_rng(seed)
    n, levels = random_hierarchy(rng, n=7, num_levels=4)
    used = HierarchicalQpSolver(n)
    warm = None
    for _ in range(15):  # an instance that has seen other problems
        other = [Level(A=L.A, a=None if L.a is None else L.a + 0.1 * rng.standard_normal(L.a.shape),
                       B=L.B, b=None if L.b is None else L.b + 0.1 * rng.standard_normal(L.b.shape),
                       name=L.name) for L in levels]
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
    assert isinstance(foreign, HqpWarmStart)
    np.testing.assert_array_equal(HierarchicalQpSolver(n).solve(levels, foreign).y,
                                  HierarchicalQpSolver(n).solve(levels).y)
    with pytest.raises(ValueError, match="warm_start"):
        HierarchicalQpSolver(n).solve(levels, warm_start={"working_sets": {}})


def test_prepare_builds_every_fallback_program_up_front():
    rng = np.random.default_rng(1)
    n, levels = random_hierarchy(rng, n=6, num_levels=4)
    solver = HierarchicalQpSolver(n)
    solver.prepare(levels)
    builds = solver.num_program_builds
    assert builds >= 1
    result = solver.solve(levels)
    for lv in result.levels:
        if lv.qp is not None:
            solver.level_program(lv.qp)
    assert solver.num_program_builds == builds


def test_bad_options_are_rejected():
    for kwargs in ({"rank_tolerance": 0.0}, {"kkt_tolerance": -1.0},
                   {"slack_tolerance": float("nan")}, {"max_iterations": 0},
                   {"fallback": "nope"}):
        with pytest.raises(ValueError):
            HierarchicalQpSolver(3, **kwargs)
