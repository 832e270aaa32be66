"""Speed of one simulation: arm-steps per second for the 20 s thesis run (issue 2).

One arm-step is one RK4 step of one arm with its controller.  Prints armlab's compiled
loop beside a SciPy ``solve_ivp`` baseline and a plain-Python loop, all timed in this run
on the same machine, with the ratios; and the time to first result of a fresh process
(compiled code loaded from the on-disk cache).

    python benchmarks/single_run.py
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np

from armlab.control import make_controller
from armlab.disturbance import THESIS_SET_1
from armlab.model import TwoLinkArm
from armlab.sim import Run, SimConfig, simulate, simulate_batch
from armlab.trajectory import THESIS_SLOW

ARM = TwoLinkArm()
K, LAM, PHI = (24.0, 19.0), 4.0, 0.1


def best_of(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def rhs(t: float, x: list[float]) -> list[float]:
    """Thesis arm under the thesis SMC (continuous), scalar Python: the baselines' model."""
    m1, m2, l1, l2, g = ARM.m1, ARM.m2, ARM.l1, ARM.l2, ARM.g
    q1, q2, w1, w2 = x
    r1, r2 = 0.2 + 0.3 * math.cos(t), 0.2 - 0.4 * math.sin(t)
    rd1, rd2 = -0.3 * math.sin(t), -0.4 * math.cos(t)
    rdd1, rdd2 = -0.3 * math.cos(t), 0.4 * math.sin(t)
    c2, s2 = math.cos(q2), math.sin(q2)
    c1, c12 = math.cos(q1), math.cos(q1 + q2)
    m11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
    m12 = m2 * l2**2 + m2 * l1 * l2 * c2
    m22 = m2 * l2**2
    h = m2 * l1 * l2 * s2
    n1 = -h * w2 * (2 * w1 + w2) + g * ((m1 + m2) * l1 * c1 + m2 * l2 * c12)
    n2 = h * w1 * w1 + g * m2 * l2 * c12
    e1, e2, ed1, ed2 = r1 - q1, r2 - q2, rd1 - w1, rd2 - w2
    a1, a2 = rdd1 + LAM * ed1, rdd2 + LAM * ed2
    sv1, sv2 = ed1 + LAM * e1, ed2 + LAM * e2
    tau1 = m11 * a1 + m12 * a2 + n1 + K[0] * max(-1.0, min(1.0, sv1 / PHI))
    tau2 = m12 * a1 + m22 * a2 + n2 + K[1] * max(-1.0, min(1.0, sv2 / PHI))
    u1, u2 = tau1 + 8 * math.sin(t) - n1, tau2 + 8.0 - n2
    det = m11 * m22 - m12 * m12
    return [w1, w2, (m22 * u1 - m12 * u2) / det, (m11 * u2 - m12 * u1) / det]


def main() -> None:
    cfg = SimConfig()  # 20 s, dt = 1e-4 s, 10 kHz control
    steps = cfg.n_ctrl * cfg.n_sub
    ctrl = make_controller("smc")
    run = Run(controller=ctrl, reference=THESIS_SLOW, disturbance=THESIS_SET_1)
    simulate_batch([run], cfg)  # compile / load cache

    t_call = best_of(lambda: simulate_batch([run], cfg))
    t_loop = min(simulate_batch([run], cfg).timings["loop"] for _ in range(3))
    t_sim = best_of(lambda: simulate(ARM, ctrl, THESIS_SLOW, THESIS_SET_1, config=cfg))

    from scipy.integrate import solve_ivp

    t_span = 2.0  # the baselines run 2 s and are scaled to steps per second
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0, t_span), [0.0] * 4, method="RK45", max_step=cfg.dt, rtol=1e-8)
    t_ivp = time.perf_counter() - t0
    ivp_steps = sol.t.size - 1

    def plain(n: int) -> None:
        x, h = [0.0] * 4, cfg.dt
        for k in range(n):
            t = k * h
            k1 = rhs(t, x)
            k2 = rhs(t + h / 2, [a + h / 2 * b for a, b in zip(x, k1, strict=True)])
            k3 = rhs(t + h / 2, [a + h / 2 * b for a, b in zip(x, k2, strict=True)])
            k4 = rhs(t + h, [a + h * b for a, b in zip(x, k3, strict=True)])
            x = [a + h / 6 * (b + 2 * c + 2 * d + e)
                 for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)]  # fmt: skip

    n_plain = int(t_span / cfg.dt)
    t_plain = best_of(lambda: plain(n_plain), repeat=1)

    rate_loop = steps / t_loop
    rate_call = steps / t_call
    rate_sim = steps / t_sim
    rate_ivp = ivp_steps / t_ivp
    rate_plain = n_plain / t_plain
    print(f"thesis run: {cfg.t_final:g} s, dt = {cfg.dt:g} s, control {cfg.control_rate:g} Hz, "
          f"{steps} arm-steps")  # fmt: skip
    print(f"{'method (one arm, one core)':34s} {'arm-steps/s':>12s} {'vs plain Python':>16s}")
    rows = [
        ("armlab compiled loop alone", rate_loop),
        ("armlab simulate_batch([run])", rate_call),
        ("armlab simulate() (full result)", rate_sim),
        ("SciPy solve_ivp RK45 (max_step=dt)", rate_ivp),
        ("plain Python RK4 loop", rate_plain),
    ]
    for name, rate in rows:
        print(f"{name:34s} {rate:12.4g} {rate / rate_plain:15.1f}x")
    print(f"ratio compiled loop / solve_ivp: {rate_loop / rate_ivp:.1f}x")

    code = ("import time; t0 = time.perf_counter(); from armlab.sim import simulate; "
            "from armlab.model import TwoLinkArm; from armlab.control import make_controller; "
            "from armlab.trajectory import THESIS_SLOW; "
            "simulate(TwoLinkArm(), make_controller('smc'), THESIS_SLOW); "
            "print(time.perf_counter() - t0)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    print(f"fresh process, import + first 20 s run (cache warm): {float(out.stdout):.2f} s")


if __name__ == "__main__":
    main()
