"""Runs the compiled cascade, built with AddressSanitizer and UBSan, on recorded and
random cascades and on bad input (tests/test_native_cascade.py::test_core_under_sanitizers
starts it with the sanitizer runtime preloaded). Usage: sanitized_cascade_run.py BUILD_DIR DATA"""

import sys

import numpy as np

sys.path.insert(0, sys.argv[1])
import _core  # noqa: E402  (the sanitized build, not the installed hid_drake._core)

data = np.load(sys.argv[2])


def weighted(key):
    def get(name, default):
        return data[f"{key}/{name}"] if f"{key}/{name}" in data else default
    A, B = get("A", None), get("B", None)
    n = (A if A is not None else B).shape[1]
    A = np.zeros((0, n)) if A is None else A
    B = np.zeros((0, n)) if B is None else B
    a, b = get("a", np.zeros(A.shape[0])), get("b", np.zeros(B.shape[0]))
    wv, ww = get("inequality_weights", np.ones(A.shape[0])), get("equality_weights", np.ones(B.shape[0]))
    return (str(data[f"{key}/name"]), np.ascontiguousarray(wv[:, None] * A), wv * a,
            np.ascontiguousarray(ww[:, None] * B), ww * b)


solved = 0
for hierarchy in ("table2_balance", "table3_tracking"):
    for part in ("samples", "sequence"):
        for k in range(int(data[f"{hierarchy}/{part}/count"])):
            levels = [weighted(f"{hierarchy}/{part}/{k}/{j}")
                      for j in range(int(data[f"{hierarchy}/{part}/{k}/levels"]))]
            cascade = _core.Cascade(levels[0][1].shape[1])
            assert cascade.solve(levels, [None] * len(levels), None) == -1
            seeds = [cascade.report(r).working_set for r in range(len(levels))]
            assert cascade.solve(levels, seeds, None) == -1
            assert np.isfinite(cascade.y).all()
            solved += 2

rng = np.random.default_rng(5)
for trial in range(200):
    n = int(rng.integers(2, 12))
    levels = []
    for r in range(int(rng.integers(1, 5))):
        m, k = int(rng.integers(0, 6)), int(rng.integers(0, 6))
        levels.append((f"L{r}", rng.standard_normal((m, n)), rng.standard_normal(m),
                       rng.standard_normal((k, n)) * (rng.uniform() < 0.8), rng.standard_normal(k)))
    cascade = _core.Cascade(n, max_iterations=int(rng.integers(1, 50)))
    cascade.solve(levels, [None] * len(levels), None)
    seeds = [rng.uniform(size=int(rng.integers(0, 20))) < 0.5 for _ in levels]  # mostly wrong sizes
    cascade.solve(levels, seeds, None)
    qp = cascade.level_qp(0)
    cascade.solve_level_qp(*qp[:8], None)
    solved += 2

bad = [("nan", np.full((2, 3), np.nan), np.zeros(2), np.zeros((0, 3)), np.zeros(0)),
       ("wide", np.eye(4), np.zeros(4), np.zeros((0, 3)), np.zeros(0)),
       ("short", np.eye(3), np.zeros(2), np.zeros((0, 3)), np.zeros(0))]
for level in bad:
    try:
        _core.Cascade(3).solve([level], [None], None)
    except ValueError:
        pass
    else:
        raise AssertionError(f"{level[0]}: no ValueError")

# the compiled task rows: every kind on a random robot (2 contacts), both layouts, every
# contact situation, written from random quantities and solved; then bad input
nq, nv, n, C = 13, 12, 6, 2
for full in (False, True):
    for active in ([], [0], [1], [1, 0]):
        c = len(active)
        sole = [np.vstack([rng.standard_normal((4, 6)), np.eye(6)[:1]]) for _ in active]
        def task(kind, rows, params=(), sole_rows=(), offsets=()):
            return (kind, f"kind{kind}", rows, rng.uniform(0.5, 2.0, rows), np.asarray(params, float),
                    list(sole_rows), list(offsets))
        inequalities = [task(2, 2 * n, rng.uniform(50, 100, n)), task(5, c, [300.0]),
                        task(6, 2 * n, [0.05, 40.0])]
        if c:
            inequalities.append(task(4, 5 * c, (), sole, [rng.standard_normal(5) for _ in active]))
        equalities = [task(0, 6), task(3, 6 * c, [3.0]), task(7, 6, [1.0] + [30.0] * 9),
                      task(7, 6, [0.0] + [30.0] * 9), task(8, 3, [1.0] + [20.0] * 6),
                      task(8, 3, [0.0] + [20.0] * 6), task(9, n + 6, [10.0] * (2 * n + 12)),
                      task(10, 6 * (C - c), [100.0] * 12), task(11, 6 * c, [500.0])]
        if full:
            equalities.insert(0, task(1, n))
        levels = [("physics", [t for t in inequalities if t[2]], [t for t in equalities[:2] if t[2]]),
                  ("motion", [], [t for t in equalities[2:] if t[2]])]
        writer = _core.TaskRowWriter(
            nq=nq, nv=nv, n=n, num_contacts=C, actuated_rows=np.arange(6, 12, dtype=np.int32),
            floating_rows=np.arange(6, dtype=np.int32), actuated_positions=np.arange(7, 13, dtype=np.int32),
            position_lower=-np.ones(n), position_upper=np.ones(n), total_mass=30.0,
            gravity=np.array([0.0, 0.0, -9.81]), full_layout=full, active=active, levels=levels)
        def rotation():
            return np.linalg.qr(rng.standard_normal((3, 3)))[0]
        swing = rng.standard_normal((C, 25))
        swing[:, 4:13] = np.array([rotation().ravel() for _ in range(C)])
        arrays = [rng.standard_normal((nv, nv)), rng.standard_normal(nv), rng.standard_normal((6 * C, nv)),
                  rng.standard_normal(6 * C), np.array([rotation() for _ in range(C)]),
                  rng.standard_normal((C, 3)), rng.standard_normal((6, nv)), rng.standard_normal(6),
                  rng.standard_normal(3), rng.standard_normal(nq), rng.standard_normal(nv), rotation(),
                  rng.standard_normal(3), rng.standard_normal(9), rng.standard_normal(n), rotation(),
                  rng.standard_normal(3), swing, np.array([np.inf, 20.0])]
        writer.write(*arrays)
        cascade = _core.Cascade(writer.num_variables)
        cascade.solve_written(writer, [None, None], None)
        writer.torques(np.zeros(writer.num_variables))
        for r in range(writer.num_levels):
            writer.level(r)
        solved += 1
        for i, bad_array in ((0, np.zeros(3)), (14, np.zeros(n + 1)), (2, np.full((6 * C, nv), np.nan))):
            broken = list(arrays)
            broken[i] = bad_array
            try:
                writer.write(*broken)
            except ValueError:
                pass
            else:
                raise AssertionError(f"write with a bad argument {i}: no ValueError")
for bad_levels in ([("l", [(99, "x", 1, np.ones(1), np.zeros(0), [], [])], [])],
                   [("l", [(4, "cop", 3, np.ones(3), np.zeros(0), [np.zeros((2, 6))], [np.zeros(2)])], [])],
                   [("l", [(2, "tau", 4, np.ones(3), np.zeros(2), [], [])], [])],
                   [("l", [(2, "tau", 2 * n, np.ones(2 * n), np.zeros(2), [], [])], [])],
                   [("l", [], [(9, "posture", 3, np.ones(3), np.zeros(2 * n + 12), [], [])])],
                   [("l", [], [(1, "eq12", n, np.ones(n), np.zeros(0), [], [])])]):
    try:
        _core.TaskRowWriter(nq=nq, nv=nv, n=n, num_contacts=C, actuated_rows=np.arange(6, 12, dtype=np.int32),
                            floating_rows=np.arange(6, dtype=np.int32),
                            actuated_positions=np.arange(7, 13, dtype=np.int32), position_lower=-np.ones(n),
                            position_upper=np.ones(n), total_mass=30.0, gravity=np.zeros(3),
                            full_layout=False, active=[0], levels=bad_levels)
    except ValueError:
        pass
    else:
        raise AssertionError(f"writer with bad levels {bad_levels}: no ValueError")

# the simulated hardware's kernels: noise, hydraulics, sole wrenches, and their bad input
rng = np.random.default_rng(0)
for size in (0, 1, 3, 4, 5, 9, 64):
    out = np.empty(size)
    _core.standard_normals(123, 4, 77, out)
    assert np.isfinite(out).all()
n, N = 5, 4
joints = _core.HydraulicJointArrays()
for name, value in (("lever_arm", 0.05), ("area_a", 1e-3), ("area_b", 8e-4), ("stroke", 0.1),
                    ("piston_offset", 0.05), ("dead_volume", 1e-5), ("viscous_friction", 100.0),
                    ("coulomb_friction", 10.0), ("coulomb_velocity", 1e-3), ("leakage", 1e-13),
                    ("rated_current", 10.0), ("flow_coefficient", 1e-7), ("null_leakage", 1e-13),
                    ("transition_pressure", 1e4)):
    setattr(joints, name, np.full(n, value))
joints.supply_pressure, joints.tank_pressure, joints.bulk_modulus = 2e7, 1e5, 1e9
step = _core.HydraulicStep(joints, 1e-3, N, rng.normal(size=(3, N * n)), rng.normal(size=(3, 2 * n)), True)
state = np.concatenate([np.zeros(2 * n), np.full(2 * n, 1e7)])
for current in (np.zeros(n), np.full(n, np.nan), np.full(n, 1e9)):
    nxt = np.empty(4 * n)
    step.advance(state, current, rng.normal(size=n), rng.normal(size=n), nxt)
    step.outputs(nxt, rng.normal(size=n), rng.normal(size=n), np.empty(4 * n))
for bad in ((state[:-1], np.zeros(n)), (state, np.zeros(n + 1))):
    try:
        step.advance(bad[0], bad[1], np.zeros(n), np.zeros(n), np.empty(4 * n))
    except ValueError:
        pass
    else:
        raise AssertionError("hydraulic advance with a bad size: no ValueError")
try:
    _core.HydraulicStep(joints, 1e-3, N, np.zeros((3, 1)), np.zeros((3, 2 * n)), False)
except ValueError:
    pass
else:
    raise AssertionError("hydraulic step with bad spool maps: no ValueError")
k, c = 7, 2
for owner in (rng.integers(0, c, k).astype(np.int32), np.full(k, 5, dtype=np.int32)):
    try:
        _core.sole_wrenches(owner, rng.normal(size=(k, 3)), rng.normal(size=(k, 3)), np.zeros((k, 3)),
                            np.tile(np.eye(3), (c, 1, 1)), np.zeros((c, 3)), np.empty(6 * c))
    except ValueError:
        assert owner[0] == 5
out = np.empty(4)
for wxyz in (np.array([1.0, 0.0, 0.0, 0.0]), rng.normal(size=4)):
    _core.perturbed_orientation(wxyz, np.eye(3), rng.normal(scale=0.01, size=3), out)
try:
    _core.perturbed_orientation(np.zeros(4), np.eye(3), np.zeros(3), out)
except ValueError:
    pass
else:
    raise AssertionError("a zero quaternion: no ValueError")
print(f"sanitized run: {solved} cascades solved")
