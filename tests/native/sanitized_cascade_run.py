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
print(f"sanitized run: {solved} cascades solved")
