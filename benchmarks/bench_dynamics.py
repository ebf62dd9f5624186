"""Cost per call of M, C, G through scara-pin versus raw Pinocchio, and batch throughput.

Run:  python benchmarks/bench_dynamics.py [--repeats 7] [--calls 20000] [--batch 100000]

Prints the median over ``repeats`` runs of the time per call, measured in this
run for both scara-pin (input checks included) and the raw Pinocchio call, and
the ratio. (Pinocchio 4's bindings already return owned copies.)
Goals: ratio <= 1.3 per call (the ``check=False`` path for inner loops; the checked
call is printed too); batched M/C/G >= 100,000 configs/s.

Then the generated dynamics (:mod:`scara_pin.dynamics.codegen`) as the engine's step calls them,
from a compiled loop through their addresses, against Pinocchio's
``computeABADerivatives`` and ``aba`` called from Python in the same run.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import time

import numba
import numpy as np
import pinocchio as pin

import scara_pin as sp
from scara_pin.dynamics.codegen import CompiledDynamics


def per_call(fn, calls: int, repeats: int) -> float:
    """Median seconds per call of ``fn()`` over ``repeats`` runs of ``calls`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def bench_robot(name: str, args, rng) -> None:
    robot = sp.load_robot(name)
    m, d = robot.model, robot.data
    q, dq = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
    cases = {
        "M": (lambda: sp.mass_matrix(robot, q), lambda: pin.crba(m, d, q)),
        "C": (lambda: sp.coriolis_matrix(robot, q, dq),
              lambda: pin.computeCoriolisMatrix(m, d, q, dq)),
        "G": (lambda: sp.gravity(robot, q), lambda: pin.computeGeneralizedGravity(m, d, q)),
        "M-u": (lambda: sp.mass_matrix(robot, q, check=False), lambda: pin.crba(m, d, q)),
        "C-u": (lambda: sp.coriolis_matrix(robot, q, dq, check=False),
                lambda: pin.computeCoriolisMatrix(m, d, q, dq)),
        "G-u": (lambda: sp.gravity(robot, q, check=False),
                lambda: pin.computeGeneralizedGravity(m, d, q)),
    }
    for term, (ours, raw) in cases.items():
        # interleave the two so that machine load affects both alike
        pairs = [(per_call(ours, args.calls, 1), per_call(raw, args.calls, 1))
                 for _ in range(args.repeats)]
        t_ours = statistics.median(p[0] for p in pairs)
        t_raw = statistics.median(p[1] for p in pairs)
        print(f"{name:6s} {term:4s} {t_ours * 1e6:9.3f}us {t_raw * 1e6:8.3f}us "
              f"{t_ours / t_raw:7.2f}")
    Q = rng.uniform(-np.pi, np.pi, (args.batch, 4))
    DQ = rng.uniform(-2, 2, (args.batch, 4))
    times = []
    for _ in range(max(3, args.repeats // 2)):
        t0 = time.perf_counter()
        sp.mcg(robot, Q, DQ)
        times.append(time.perf_counter() - t0)
    t = statistics.median(times)

    def raw_loop():
        for i in range(args.batch):
            pin.crba(m, d, Q[i])
            pin.computeCoriolisMatrix(m, d, Q[i], DQ[i])
            pin.computeGeneralizedGravity(m, d, Q[i])

    t0 = time.perf_counter()
    raw_loop()
    t_raw = time.perf_counter() - t0
    print(f"{name:6s} batched M, C, G of {args.batch} configs: {args.batch / t:,.0f} configs/s "
          f"(raw Pinocchio loop without storing: {args.batch / t_raw:,.0f} configs/s)")


def _compiled_loop(address: int, arity: int):
    """A numba loop making ``calls`` calls of the cfunc at ``address`` (``arity``
    pointer arguments), q[0] nudged each time so that no call is hoisted."""
    fn = ctypes.CFUNCTYPE(ctypes.c_int64, *[ctypes.c_void_p] * arity)(address)
    if arity == 8:
        @numba.njit
        def loop(P, q, v, tau, A, B, Mi, ddq, calls):
            s = 0
            for _ in range(calls):
                q[0] += 1e-15
                s += fn(P.ctypes, q.ctypes, v.ctypes, tau.ctypes, A.ctypes, B.ctypes,
                        Mi.ctypes, ddq.ctypes)
            return s
    else:
        @numba.njit
        def loop(P, q, v, tau, ddq, calls):
            s = 0
            for _ in range(calls):
                q[0] += 1e-15
                s += fn(P.ctypes, q.ctypes, v.ctypes, tau.ctypes, ddq.ctypes)
            return s
    return loop


def bench_generated(name: str, args) -> None:
    robot = sp.load_robot(name)
    m, d = robot.model, robot.model.createData()
    dynamics = CompiledDynamics(m)
    q, v, tau = np.array([0.1, 0.05, 0.7, 0.2]), np.ones(4), np.ones(4)
    A, B, Mi, ddq = np.zeros(16), np.zeros(16), np.zeros(16), np.zeros(4)
    print(f"{name:6s} generated code: {dynamics.operations} operations (derivatives and aba)")
    derivatives = _compiled_loop(dynamics.derivatives_address, 8)
    aba = _compiled_loop(dynamics.aba_address, 5)
    derivatives(dynamics.P, q.copy(), v, tau, A, B, Mi, ddq, 1)  # compile
    aba(dynamics.P, q.copy(), v, tau, ddq, 1)
    calls = args.calls * 10
    cases = {
        "ABA derivatives": (lambda: derivatives(dynamics.P, q.copy(), v, tau, A, B, Mi, ddq,
                                                calls) / calls,
                            lambda: pin.computeABADerivatives(m, d, q, v, tau)),
        "ABA": (lambda: aba(dynamics.P, q.copy(), v, tau, ddq, calls) / calls,
                lambda: pin.aba(m, d, q, v, tau)),
    }
    for term, (ours, raw) in cases.items():
        pairs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            ours()
            pairs.append(((time.perf_counter() - t0) / calls, per_call(raw, args.calls, 1)))
        t_ours = statistics.median(p[0] for p in pairs)
        t_raw = statistics.median(p[1] for p in pairs)
        print(f"{name:6s} {term:16s} generated {t_ours * 1e6:6.3f} us, Pinocchio from Python "
              f"{t_raw * 1e6:6.3f} us: {t_raw / t_ours:5.1f}x")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--batch", type=int, default=100000)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"pinocchio {pin.__version__}, numpy {np.__version__}; median of {args.repeats} runs")
    print(f"{'robot':6s} {'term':4s} {'scara-pin':>11s} {'raw pin':>10s} {'ratio':>7s}")
    for name in ("rprr", "rrpr"):
        bench_robot(name, args, rng)
    print("the step's dynamics, per call (median of runs):")
    for name in ("rprr", "rrpr"):
        bench_generated(name, args)


if __name__ == "__main__":
    main()
