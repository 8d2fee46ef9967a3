"""Benchmark of the HQP cascade on hierarchies with the sizes of the paper's controllers.

Usage::

    python tests/benchmarks/bench_hqp.py [--ticks 2000] [--backends clarabel,osqp]
        [--profile] [--accuracy] [--check-warm-start]

Hierarchies (decomposed layout y = [qdd (20), lambda (12)], 14-DoF biped, double support):

* Table II (balance, 2 levels, n = 32):
  level 1: 18 eq (Newton-Euler 6, contact 12) + 44 ineq (torque 28, CoP 8, friction 8);
  level 2: 38 eq (momentum 6, posture 20, GRF regulariser 12) + 28 ineq (qdd limits).
* Table III (tracking, 5 levels, n = 32):
  1: 6 eq; 2: 28 ineq + 12 eq; 3: 8+8+28 ineq + 3 eq; 4: 20 eq; 5: 12 eq.

The data come from a fake robot: an SPD mass matrix, full-rank contact Jacobians, torque rows
tau = M_j qdd + N_j - J_j^T lambda, friction pyramids and CoP rows on lambda.  The physics
level is feasible by construction (a nominal standing solution satisfies it with margins,
a few of them small so that inequalities become active), and the task levels ask for
accelerations that the limits partly forbid.  "cold" = independent random instances with a
fresh solver state (programs already built, no warm start); "warm" = consecutive ticks of a
slowly varying trajectory (1 kHz control loop) with warm start.

Timings: median, p99 and max over the ticks, in milliseconds, of ``solver.solve`` (which
includes input validation, numpy and Drake call overhead).  Each row also prints how the
active-set fast path ended (``hard_ok`` = solved without the backend; the others fell
back to it); ``--no-active-set`` measures the backend alone.  The fake task levels ask for
accelerations beyond the limits on every tick, so their own rows bind and their slack QP
goes to the backend: this benchmark is the slow case.  The real controller's ticks
(``tests/benchmarks/bench_controller.py``) take the fast path on every level.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

import numpy as np

from hid_drake.hqp import HierarchicalQpSolver, Level

NQ = 20  # 14 joints + 6 floating base
NJ = 14
NL = 12  # 2 feet x 6
N = NQ + NL


class FakeBiped:
    """Random but physically structured inverse-dynamics rows, slowly varying in time."""

    def __init__(self, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.rng = rng
        L = rng.standard_normal((NQ, NQ)) * 0.3
        self.M0 = L @ L.T + np.diag(rng.uniform(0.5, 3.0, NQ))
        self.dM = rng.standard_normal((NQ, NQ)) * 0.02
        self.dM = self.dM + self.dM.T
        self.Jc0 = rng.standard_normal((NL, NQ))
        self.dJ = rng.standard_normal((NL, NQ)) * 0.02
        self.HG = rng.standard_normal((6, NQ))
        self.N0 = rng.standard_normal(NQ) * 5.0
        self.N0[NJ + 2] += 9.81 * 60  # gravity on the base z
        self.phase = rng.uniform(0, 2 * np.pi, 8)
        self.mu = 0.7
        # nominal solution: standing, the feet carry the weight
        self.lam0 = np.zeros(NL)
        self.lam0[2] = self.lam0[8] = 9.81 * 30
        self.tau_max = 60.0
        self.qdd_max = 6.0

    def data(self, t: float):
        s = np.sin(self.phase + 2 * np.pi * 1.3 * t)
        M = self.M0 + self.dM * s[0]
        Jc = self.Jc0 + self.dJ * s[1]
        Nv = self.N0 + 0.5 * s[2]
        return M, Jc, Nv, s

    def rows(self, t: float):
        """All task rows at time t as a dict name -> (kind, matrix, vector)."""
        M, Jc, Nv, s = self.data(t)
        rows = {}
        # Newton-Euler (Eq. 13): M_fb qdd + N_fb - Jc_fb^T lambda = 0 (base rows NJ:NQ)
        fb = slice(NJ, NQ)
        B_ne = np.hstack([M[fb], -Jc[:, fb].T])
        # choose the nominal qdd0 so that the nominal lambda0 is consistent
        qdd0 = np.zeros(NQ)
        qdd0[fb] = np.linalg.solve(M[fb, fb], Jc[:, fb].T @ self.lam0 - Nv[fb])
        y0 = np.concatenate([qdd0, self.lam0])
        rows["newton_euler"] = ("eq", B_ne, -B_ne @ y0)
        # kinematic contact: Jc qdd + Jdot v = 0, with Jdot v chosen consistent with y0
        B_c = np.hstack([Jc, np.zeros((NL, NL))])
        rows["contact"] = ("eq", B_c, -B_c @ y0)
        # torque limits |M_j qdd + N_j - Jc_j^T lambda| <= tau_max
        T = np.hstack([M[:NJ], -Jc[:, :NJ].T])
        tau0 = T @ y0 + Nv[:NJ]
        # scale N_j so that the nominal torques are inside, a few close to the limit
        scale = np.where(np.abs(tau0) > 0.9 * self.tau_max, 0.9 * self.tau_max /
                         np.maximum(np.abs(tau0), 1e-9), 1.0)
        Tn = T
        tn = (tau0 * scale) - T @ y0
        rows["torque_limits"] = ("ineq", np.vstack([Tn, -Tn]) / self.tau_max,
                                 np.concatenate([tn - self.tau_max, -tn - self.tau_max])
                                 / self.tau_max)
        # CoP in the support polygon and friction pyramids, on lambda per foot
        A_cop, a_cop, A_fr = [], [], []
        for foot in range(2):
            o = NQ + 6 * foot
            fz, tx, ty = o + 2, o + 3, o + 4
            for sign, tk, half in ((1, ty, 0.12), (-1, ty, 0.08), (1, tx, 0.05),
                                   (-1, tx, 0.05)):
                row = np.zeros(N)
                row[tk] = sign * 1.0
                row[fz] = -half
                A_cop.append(row / 100.0)
            for k in (o, o + 1):
                for sign in (1, -1):
                    row = np.zeros(N)
                    row[k] = sign
                    row[fz] = -self.mu
                    A_fr.append(row / 100.0)
        A_cop, A_fr = np.array(A_cop), np.array(A_fr)
        rows["cop"] = ("ineq", A_cop, np.zeros(8))
        rows["friction"] = ("ineq", A_fr, np.zeros(8))
        # joint acceleration limits
        Aq = np.zeros((NJ, N))
        Aq[:, :NJ] = np.eye(NJ)
        rows["qdd_limits"] = ("ineq", np.vstack([Aq, -Aq]) / self.qdd_max,
                              -np.ones(2 * NJ))
        # momentum PD (kinematic form, Eq. 18) asking for a push recovery
        hdot = 40.0 * s[3:6].repeat(2) * np.array([1, 1, 0.2, 0.3, 0.3, 0.3])
        B_m = np.hstack([self.HG, np.zeros((6, NL))])
        rows["momentum"] = ("eq", B_m, -hdot)
        # CoG tracking as a force task (Eq. 19, linear part): sum of foot forces
        B_g = np.zeros((3, N))
        for foot in range(2):
            B_g[:, NQ + 6 * foot:NQ + 6 * foot + 3] = np.eye(3)
        f_des = np.array([30 * s[4], 20 * s[5], 9.81 * 60 + 50 * s[6]])
        rows["cog"] = ("eq", B_g / 100.0, -f_des / 100.0)
        # posture PD on all qdd (joints + base): references beyond the limits sometimes
        qdd_ref = 8.0 * np.sin(self.phase[7] + np.arange(NQ) + 2 * np.pi * 0.7 * t)
        B_p = np.hstack([np.eye(NQ), np.zeros((NQ, NL))])
        rows["posture"] = ("eq", B_p, -qdd_ref)
        # regulariser on the ground reaction forces: tangential and torques to zero
        B_r = np.hstack([np.zeros((NL, NQ)), np.eye(NL)]) / 100.0
        b_r = np.zeros(NL)
        rows["grf_regularizer"] = ("eq", B_r, b_r)
        return rows


def _level(name, rows, eq=(), ineq=(), eq_weights=None):
    A = [rows[k][1] for k in ineq]
    a = [rows[k][2] for k in ineq]
    B = [rows[k][1] for k in eq]
    b = [rows[k][2] for k in eq]
    return Level(A=np.vstack(A) if A else None, a=np.concatenate(a) if a else None,
                 B=np.vstack(B) if B else None, b=np.concatenate(b) if b else None,
                 equality_weights=eq_weights, name=name)


def table2_levels(robot: FakeBiped, t: float):
    r = robot.rows(t)
    w2 = np.concatenate([np.ones(6), 0.3 * np.ones(NQ), 0.1 * np.ones(NL)])
    return [
        _level("physics", r, eq=("newton_euler", "contact"),
               ineq=("torque_limits", "cop", "friction")),
        _level("tasks", r, eq=("momentum", "posture", "grf_regularizer"),
               ineq=("qdd_limits",), eq_weights=w2),
    ]


def table3_levels(robot: FakeBiped, t: float):
    r = robot.rows(t)
    return [
        _level("newton_euler", r, eq=("newton_euler",)),
        _level("torque_contact", r, eq=("contact",), ineq=("torque_limits",)),
        _level("cop_friction_qdd_cog", r, eq=("cog",), ineq=("cop", "friction",
                                                            "qdd_limits")),
        _level("posture", r, eq=("posture",)),
        _level("grf_regularizer", r, eq=("grf_regularizer",)),
    ]


HIERARCHIES = {"table2": table2_levels, "table3": table3_levels}


def _stats(times):
    t = np.asarray(times) * 1e3
    return np.median(t), np.percentile(t, 99), t.max()


def run(hierarchy, backend, ticks, warm, seed=0, **opts):
    make = HIERARCHIES[hierarchy]
    solver = HierarchicalQpSolver(N, backend=backend, **opts)
    fails = 0
    times = []
    counts = {}
    # prebuild the programs (first call builds; not timed)
    robot = FakeBiped(seed)
    warm_start = solver.solve(make(robot, 0.0)).warm_start if warm else None
    rng = np.random.default_rng(seed + 1)
    for i in range(ticks):
        levels = make(robot, 1e-3 * (i + 1)) if warm else make(robot, rng.uniform(0, 100.0))
        t0 = time.perf_counter()
        res = solver.solve(levels, warm_start)
        times.append(time.perf_counter() - t0)
        if warm:
            warm_start = res.warm_start
        for k, c in res.fast_path_counts.items():
            counts[k] = counts.get(k, 0) + c
        fails += not res.success
    return times, fails, counts


def accuracy(hierarchy, backend, samples=50, seed=0, reference="clarabel_tight", **opts):
    """Per-level cost error vs a tight-tolerance reference cascade, and the max drift."""
    make = HIERARCHIES[hierarchy]
    ref = HierarchicalQpSolver(N, backend="clarabel", active_set_fast_path=False,
                               backend_options={"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11,
                                                "tol_feas": 1e-11})
    sol = HierarchicalQpSolver(N, backend=backend, **opts)
    robot = FakeBiped(seed)
    rng = np.random.default_rng(seed + 7)
    err, drift = 0.0, 0.0
    for _ in range(samples):
        levels = make(robot, rng.uniform(0, 100.0))
        a, b = ref.solve(levels), sol.solve(levels)
        if not b.success:
            return np.inf, np.inf
        for la, lb in zip(a.levels, b.levels):
            err = max(err, abs(la.cost - lb.cost) / (1 + abs(la.cost)))
            drift = max(drift, lb.cost_drift / (1 + abs(lb.optimal_cost)))
    return err, drift


def check_warm_start():
    """Iterations of each backend with and without the previous solution as guess."""
    robot = FakeBiped(3)
    for backend in ("osqp", "clarabel"):
        s_cold = HierarchicalQpSolver(N, backend=backend)
        s_warm = HierarchicalQpSolver(N, backend=backend)
        it_c, it_w = [], []
        warm_start = None
        for i in range(50):
            lv = table2_levels(robot, 1e-3 * i)
            rc, rw = s_cold.solve(lv), s_warm.solve(lv, warm_start)
            warm_start = rw.warm_start
            if i:
                it_c.append(sum(l.iterations or 0 for l in rc.levels))
                it_w.append(sum(l.iterations or 0 for l in rw.levels))
        print(f"{backend:>9}: mean iterations per cascade cold {np.mean(it_c):7.1f}  "
              f"warm {np.mean(it_w):7.1f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=1000)
    p.add_argument("--backends", default="clarabel,osqp,scs,clp")
    p.add_argument("--hierarchies", default="table2,table3")
    p.add_argument("--profile", action="store_true")
    p.add_argument("--accuracy", action="store_true")
    p.add_argument("--check-warm-start", action="store_true")
    p.add_argument("--no-fast-path", action="store_true")
    p.add_argument("--no-active-set", action="store_true",
                   help="disable the warm-started active-set fast path (backend only)")
    args = p.parse_args(argv)
    opts = dict(equality_fast_path=not args.no_fast_path,
                active_set_fast_path=not args.no_active_set)
    if args.check_warm_start:
        check_warm_start()
        return 0
    backends = args.backends.split(",")
    print(f"{'hierarchy':<8} {'backend':<9} {'mode':<5} {'median':>8} {'p99':>8} {'max':>8}"
          f" {'fails':>5}" + ("  cost-err  drift" if args.accuracy else ""))
    for h in args.hierarchies.split(","):
        for be in backends:
            acc = ""
            if args.accuracy:
                e, d = accuracy(h, be, **opts)
                acc = f"  {e:8.1e} {d:6.0e}"
            for warm in (False, True):
                times, fails, counts = run(h, be, args.ticks, warm, **opts)
                med, p99, mx = _stats(times)
                print(f"{h:<8} {be:<9} {'warm' if warm else 'cold':<5} {med:8.3f} {p99:8.3f}"
                      f" {mx:8.3f} {fails:>5}" + (acc if warm else "")
                      + f"  fast path: {counts}")
                sys.stdout.flush()
    if args.profile:
        for h in args.hierarchies.split(","):
            pr = cProfile.Profile()
            pr.enable()
            run(h, backends[0], args.ticks, True, **opts)
            pr.disable()
            print(f"\n--- profile {h} {backends[0]} warm ---")
            pstats.Stats(pr).sort_stats("tottime").print_stats(14)
    return 0


if __name__ == "__main__":
    sys.exit(main())
