"""Tests of the hierarchical QP cascade (hid_drake.hqp), Herzog et al. 2014 Eqs. 5-11.

The main check compares the cascade with an independent brute-force reference written
here: each level is solved over the full y (no nullspace, no rotation), with every higher
level's optimum imposed explicitly (its equality residuals and inequality slacks held at
their optimal values within a tolerance), by a different Drake backend (SNOPT, an
active-set SQP method) than the cascade's default (Clarabel, interior point).
"""

import numpy as np
import pytest

from hid_drake.hqp import HierarchicalQpSolver, Level

from hqp_reference import _costs, _rows, random_hierarchy, reference_costs  # noqa: E402


@pytest.mark.parametrize("options", [{}, {"max_iterations": 1}], ids=["active_set", "fallback"])
def test_matches_bruteforce_reference_on_random_hierarchies(options):
    rng = np.random.default_rng(1234)
    solvers = {}
    checked = 0
    for trial in range(60):
        n, levels = random_hierarchy(rng)
        solver = solvers.setdefault(n, HierarchicalQpSolver(n, **options))
        res = solver.solve(levels)
        assert res.success, res.status
        ref = reference_costs(levels, n)
        got = _costs(res)
        # lexicographic comparison: once a level differs, lower levels are incomparable
        for r, (g, e) in enumerate(zip(got, ref)):
            assert g == pytest.approx(e, rel=2e-4, abs=2e-5), (trial, r, got, ref,
                                                               res.summary())
        checked += 1
        # slacks are >= 0 and zero where satisfied; residuals are W(By+b)
        for lv, L in zip(res.levels, levels):
            VA, Va, WB, Wb = _rows(L, n)
            assert np.all(lv.inequality_slack >= 0)
            np.testing.assert_allclose(lv.inequality_slack,
                                       np.maximum(VA @ res.y + Va, 0), atol=1e-12)
            np.testing.assert_allclose(lv.equality_residual, WB @ res.y + Wb, atol=1e-12)
    assert checked == 60


def test_reference_detects_a_wrong_cascade():
    """The comparison can fail: a cascade that forgets the carried inequalities differs."""
    n = 2
    levels = [Level(A=[[1.0, 0.0]], a=[-0.2], name="x1<=0.2"),
              Level(B=[[1.0, 1.0]], b=[-3.0], name="sum=3"),
              Level(B=[[0.0, 1.0]], b=[0.0], name="x2=0")]
    ref = reference_costs(levels, n)
    flat = HierarchicalQpSolver(n).solve([levels[1], levels[2]])  # drops level 0
    assert ref[2] != pytest.approx(flat.levels[1].cost, abs=1e-3)
    res = HierarchicalQpSolver(n).solve(levels)
    np.testing.assert_allclose(_costs(res), ref, atol=1e-6)


def test_analytic_three_levels():
    # x1 + x2 = 1 (1), x1 <= 0.2 (2), x2 = 0 (3)  ->  y = (0.2, 0.8), level 3 cost 0.64
    levels = [Level(B=[[1, 1]], b=[-1], name="sum"),
              Level(A=[[1, 0]], a=[-0.2], name="x1_max"),
              Level(B=[[0, 1]], b=[0], name="x2_zero")]
    res = HierarchicalQpSolver(2).solve(levels)
    assert res.success and res.failed_level is None
    np.testing.assert_allclose(res.y, [0.2, 0.8], atol=1e-6)
    assert res.levels[0].cost == pytest.approx(0, abs=1e-12)
    assert res.levels[1].cost == pytest.approx(0, abs=1e-12)
    assert res.levels[2].cost == pytest.approx(0.64, abs=1e-6)
    np.testing.assert_allclose(res.levels[2].equality_residual, [0.8], atol=1e-6)
    assert [lv.name for lv in res.levels] == ["sum", "x1_max", "x2_zero"]
    # the last level ends the nullspace
    assert res.levels[-1].nullspace_dim == 0


def test_analytic_infeasible_weighted_level_and_untouched_higher_levels():
    # level 0: x = 3; level 1: x <= -1 and x >= 1 (infeasible, weights 1 and 2) on z
    # with y = (x, z): z in level 1 -> min (z+1)^2 + 4 (1-z)^2 -> z = 0.6, cost 3.2
    levels = [Level(B=[[1, 0]], b=[-3], name="x"),
              Level(A=[[0, 1], [0, -1]], a=[1, 1], inequality_weights=[1, 2],
                    name="impossible")]
    res = HierarchicalQpSolver(2).solve(levels)
    assert res.success
    np.testing.assert_allclose(res.y, [3.0, 0.6], atol=1e-6)
    assert res.levels[0].cost == pytest.approx(0, abs=1e-12)
    assert res.levels[1].cost == pytest.approx(3.2, abs=1e-6)
    np.testing.assert_allclose(res.levels[1].inequality_slack, [1.6, 0.8], atol=1e-6)


def test_analytic_equality_against_inequality_in_one_level():
    # x = 0 and x >= 1 in the same level: min x^2 + (1 - x)^2 -> x = 0.5
    res = HierarchicalQpSolver(1).solve(
        [Level(A=[[-1.0]], a=[1.0], B=[[1.0]], b=[0.0], name="mixed")])
    assert res.y[0] == pytest.approx(0.5, abs=1e-6)
    assert res.levels[0].cost == pytest.approx(0.5, abs=1e-6)


def test_conflicting_lower_level_and_fully_determined_levels():
    levels = [Level(B=[[1, 0]], b=[-1], name="x1=1"),
              Level(B=[[1, 0], [0, 1]], b=[-2, -3], name="x1=2,x2=3"),
              Level(B=[[1, 1]], b=[0], name="sum=0"),
              Level(A=[[1, 0]], a=[0], name="x1<=0")]
    res = HierarchicalQpSolver(2).solve(levels)
    assert res.success
    np.testing.assert_allclose(res.y, [1, 3], atol=1e-9)
    assert res.levels[1].cost == pytest.approx(1.0)
    assert res.levels[2].status == "determined" and res.levels[3].status == "determined"
    assert res.levels[2].cost == pytest.approx(16.0)
    np.testing.assert_allclose(res.levels[3].inequality_slack, [1.0])


def test_zero_row_levels_and_single_kind_levels():
    n = 3
    levels = [Level(name="empty"),
              Level(A=np.zeros((0, n)), a=np.zeros(0), B=np.zeros((0, n)), b=np.zeros(0)),
              Level(A=-np.eye(n), a=np.ones(n), name="y>=1"),
              Level(B=np.ones((1, n)), b=[0.0], name="sum=0")]
    res = HierarchicalQpSolver(n).solve(levels)
    assert res.success
    assert res.levels[0].status == "trivial" and res.levels[0].cost == 0
    assert res.levels[1].name == "level 1"
    np.testing.assert_allclose(res.y, np.ones(n), atol=1e-6)
    assert res.levels[3].cost == pytest.approx(9.0, rel=1e-6)


def test_strict_priority_perturbing_lower_levels_never_changes_higher_costs():
    rng = np.random.default_rng(7)
    for trial in range(15):
        n, levels = random_hierarchy(rng, num_levels=int(rng.integers(3, 6)))
        solver = HierarchicalQpSolver(n)
        base = _costs(solver.solve(levels))
        r = int(rng.integers(1, len(levels)))
        perturbed = list(levels)
        for j in range(r, len(levels)):
            lv = levels[j]
            perturbed[j] = Level(
                A=None if lv.A is None else lv.A + rng.standard_normal(lv.A.shape),
                a=None if lv.a is None else lv.a + 10 * rng.standard_normal(lv.a.shape),
                B=None if lv.B is None else lv.B + rng.standard_normal(lv.B.shape),
                b=None if lv.b is None else lv.b + 10 * rng.standard_normal(lv.b.shape),
                name=lv.name)
        got = _costs(solver.solve(perturbed))
        np.testing.assert_allclose(got[:r], base[:r], rtol=1e-6, atol=1e-6,
                                   err_msg=f"trial {trial}, perturbed from level {r}")


def test_lower_levels_do_not_degrade_higher_levels_beyond_tolerance():
    rng = np.random.default_rng(11)
    for _ in range(20):
        n, levels = random_hierarchy(rng)
        res = HierarchicalQpSolver(n).solve(levels)
        for lv in res.levels:
            assert lv.cost_drift <= 1e-6 * (1 + lv.optimal_cost), res.summary()


def test_fallback_programs_are_built_once_per_shape():
    """The fallback's MathematicalProgram of a level shape is built once; later
    solves of the same shape only update its coefficients."""
    rng = np.random.default_rng(3)
    n, levels = random_hierarchy(rng, n=6, num_levels=4)
    solver = HierarchicalQpSolver(n, max_iterations=1)  # every level with rows falls back
    first = solver.solve(levels)
    builds = solver.num_program_builds
    assert builds >= 1
    second = solver.solve(levels, first.warm_start)
    assert solver.num_program_builds == builds
    np.testing.assert_allclose(_costs(second), _costs(first), rtol=1e-9, atol=1e-12)
    levels2 = [Level(A=None if lv.A is None else lv.A * 1.1, a=lv.a,
                     B=lv.B, b=None if lv.b is None else lv.b + 0.1, name=lv.name)
               for lv in levels]
    solver.solve(levels2)
    assert solver.num_program_builds <= builds + 2  # (violated rows may change a shape)


def test_rank_change_is_reported():
    n = 4
    A3 = np.array([[1.0, 1, 1, 1]])

    def hierarchy(B):
        return [Level(B=B, b=np.zeros(B.shape[0]), name="eq"),
                Level(A=A3, a=[-1.0], name="ineq"),
                Level(B=np.eye(n), b=-np.arange(n, dtype=float), name="ref")]

    full = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    deficient = np.array([[1.0, 0, 0, 0], [2.0, 0, 0, 0]])  # rank 1 with 2 rows
    solver = HierarchicalQpSolver(n)
    r1 = solver.solve(hierarchy(full))
    r2 = solver.solve(hierarchy(deficient))
    assert r1.levels[0].rank == 2 and r2.levels[0].rank == 1
    assert r1.levels[0].nullspace_dim == 2 and r2.levels[0].nullspace_dim == 3
    assert r2.success and r2.levels[1].cost == pytest.approx(0, abs=1e-12)


def test_warm_start_on_slowly_varying_data_matches_cold():
    rng = np.random.default_rng(5)
    n, levels = random_hierarchy(rng, n=8, num_levels=4)
    warm = HierarchicalQpSolver(n)
    cold = HierarchicalQpSolver(n)
    warm_start = None
    for t in range(5):
        lv_t = [Level(A=lv.A, a=None if lv.a is None else lv.a + 0.01 * t, B=lv.B,
                      b=None if lv.b is None else lv.b + 0.01 * t, name=lv.name)
                for lv in levels]
        res = warm.solve(lv_t, warm_start)
        warm_start = res.warm_start
        np.testing.assert_allclose(_costs(res), _costs(cold.solve(lv_t)), rtol=1e-9, atol=1e-12)


def test_backend_failure_keeps_higher_levels_solution():
    levels = [Level(B=[[1.0, 0.0, 0.0]], b=[-1.0], name="x=1"),
              Level(A=[[0.0, 1.0, 1.0], [0.0, -1.0, 2.0]], a=[1.0, 1.0],
                    B=[[0.0, 1.0, -1.0]], b=[3.0], name="hard"),
              Level(B=np.eye(3), b=np.ones(3), name="ref")]
    # the active set gets one iteration, the fallback (Clarabel) one interior-point step
    solver = HierarchicalQpSolver(3, max_iterations=1, fallback_options={"max_iter": 1})
    res = solver.solve(levels)
    assert not res.success
    assert res.failed_level == 1
    assert "level 1" in res.status and "'hard'" in res.status
    assert res.levels[1].status == "failed" and res.levels[2].status == "skipped"
    assert res.y[0] == pytest.approx(1.0)  # y*_0 kept
    assert res.levels[0].cost == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    (dict(A=[[np.nan, 0, 0]], a=[0]), "A"),
    (dict(A=[[1, 0, 0]], a=[np.inf]), "a"),
    (dict(B=[[1, 0, np.inf]], b=[0]), "B"),
    (dict(B=[[1, 0, 0]], b=[np.nan]), "b"),
    (dict(A=[[1, 0]], a=[0]), "A"),                        # wrong number of columns
    (dict(B=[[1, 0, 0, 0]], b=[0]), "B"),
    (dict(A=[[1, 0, 0]], a=[0, 1]), "a"),                  # mismatched rows
    (dict(B=[[1, 0, 0]], b=[0, 1]), "b"),
    (dict(a=[1.0]), "a"),                                  # vector without matrix
    (dict(A=[[1, 0, 0]], a=[0], inequality_weights=[-1.0]), "inequality_weights"),
    (dict(B=[[1, 0, 0]], b=[0], equality_weights=[1.0, 2.0]), "equality_weights"),
    (dict(B=[[1, 0, 0]], b=[0], equality_weights=[np.nan]), "equality_weights"),
])
def test_bad_input_names_level_and_field(kwargs, field):
    good = Level(B=np.eye(3), b=np.zeros(3), name="fine")
    bad = Level(name="broken", **kwargs)
    with pytest.raises(ValueError) as err:
        HierarchicalQpSolver(3).solve([good, bad])
    msg = str(err.value)
    assert "level 1" in msg and "'broken'" in msg and f" {field} " in f" {msg} "


def test_stats_and_summary():
    levels = [Level(B=[[1, 1]], b=[-1], name="sum"), Level(A=[[1, 0]], a=[-0.2], name="x1")]
    res = HierarchicalQpSolver(2).solve(levels)
    stats = res.stats()
    assert [s["name"] for s in stats] == ["sum", "x1"]
    assert {"cost", "max_inequality_slack", "equality_residual_norm", "status",
            "solve_time", "cost_drift"} <= set(stats[0])
    assert "sum" in res.summary()
    assert res.solve_time > 0 and all(lv.solve_time >= 0 for lv in res.levels)


@pytest.mark.parametrize("field, kwargs", [
    ("A", dict(A=np.array([[np.nan, 0.0, 0.0]]), a=np.zeros(1))),
    ("a", dict(A=np.array([[1.0, 0.0, 0.0]]), a=np.array([np.inf]))),
    ("B", dict(B=np.array([[1.0, 0.0, np.inf]]), b=np.zeros(1))),
    ("b", dict(B=np.array([[1.0, 0.0, 0.0]]), b=np.array([np.nan]))),
    ("equality_weights", dict(B=np.eye(1, 3), b=np.zeros(1), equality_weights=np.array([np.nan]))),
    ("inequality_weights", dict(A=np.eye(1, 3), a=np.zeros(1), inequality_weights=np.array([np.inf]))),
])
def test_trusted_path_still_rejects_non_finite_input(field, kwargs):
    """solve(validate=False) skips shape checks, not the NaN/inf check: same error."""
    good = Level(B=np.eye(3), b=np.zeros(3), name="fine")
    bad = Level(name="broken", **kwargs)
    with pytest.raises(ValueError) as err:
        HierarchicalQpSolver(3).solve([good, bad], validate=False)
    msg = str(err.value)
    assert "level 1" in msg and "'broken'" in msg and f" {field} " in f" {msg} "


def test_trusted_path_rejects_overflowing_weighted_rows():
    level = Level(B=np.array([[1e300, 0.0, 0.0]]), b=np.zeros(1), equality_weights=np.array([1e300]))
    with pytest.raises(ValueError, match="overflow"):
        HierarchicalQpSolver(3).solve([level], validate=False)


def test_trusted_path_equals_validated_path():
    """validate=False only skips checks: identical cascades, bit for bit."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        n, levels = random_hierarchy(rng)
        levels = [Level(**{f: (None if getattr(lv, f) is None else np.asarray(getattr(lv, f), float))
                           for f in ("A", "a", "B", "b", "inequality_weights", "equality_weights")},
                        name=lv.name) for lv in levels]
        checked, trusted = HierarchicalQpSolver(n), HierarchicalQpSolver(n)
        w1 = w2 = None
        for _ in range(2):  # cold, then warm (working sets)
            r1, r2 = checked.solve(levels, w1), trusted.solve(levels, w2, validate=False)
            w1, w2 = r1.warm_start, r2.warm_start
            assert r1.success == r2.success
            np.testing.assert_array_equal(r1.y, r2.y)
            assert [lv.cost for lv in r1.levels] == [lv.cost for lv in r2.levels]
