"""Compile time of controller laws (issue 8, item 4): figures, no asserts.

Prints, each measured in a fresh Python process:

1. a newly written law (a file with a new constant, so nothing of it is cached): seconds
   from calling ``simulate()`` to its result, on a warm install (the generic loop cached);
2. the same law in a second process (everything cached);
3. a built-in law after another law's file changed: whether it compiles again (it must
   not: each law's cache key covers only the sources it uses);
4. with ``--cold``: an empty cache, the one-time compile of the generic loop shared by all
   laws and of one law's inlined batch loop, for comparison.

    python benchmarks/compile_time.py [--cold]
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

LAW = '''
"""A fresh law for the benchmark (Slotine & Li 1991, sec. 7.1)."""
from armlab.control import Controller, param
from armlab.control.functions import sat

GAIN = {gain!r}


class Fresh(Controller):
    """Boundary-layer SMC with a constant of its own (Slotine & Li 1991)."""
    name = "fresh_{tag}"
    K = param((24.0, 19.0), unit="N m", per_joint=True, low=0.0)

    def law(c):
        for j in c.joints:
            ed = c.qd_ref[j] - c.qd[j]
            s = ed + 4.0 * (c.q_ref[j] - c.q[j])
            a = c.qdd_ref[j] + 4.0 * ed
        tau = c.nominal.torque(a)
        for j in c.joints:
            c.tau[j] = tau[j] + GAIN * c.p.K[j] * sat(s[j] / 0.1)
            c.s[j] = s[j]
'''

RUN = '''
import sys, time
t_import = time.perf_counter()
from armlab.control import load_controller_file, make_controller
from armlab.scenarios import load_scenario
from armlab.sim import simulate
(cls,) = load_controller_file(sys.argv[1])
run = load_scenario("thesis_dist2").to_run()
t0 = time.perf_counter()
ctrl = make_controller(cls.name, run.controller.nominal)
res = simulate(run.plant, ctrl, run.reference, run.disturbance, q0=run.q0, warn=False)
t1 = time.perf_counter()
print(f"{t1 - t0:.3f} {t1 - t_import:.3f} {res.metrics['max_error_after'][0]:.3e}")
'''

BUILTIN = '''
import time
from armlab.scenarios import load_scenario
from armlab.sim import kernels
run = load_scenario("thesis_dist2").to_run()
t0 = time.perf_counter()
law = kernels.law_module(run.controller.compiled_law())
cached = kernels._cached(law.__name__.split(".")[-1], "law_fn")
print(f"{time.perf_counter() - t0:.3f} {law.__name__} {cached}")
'''


def _run(code: str, *args: str, env: dict | None = None) -> str:
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         env=env or os.environ.copy(), check=True)  # fmt: skip
    return out.stdout.strip()


def main() -> None:
    cold = "--cold" in sys.argv[1:]
    tmp = Path(tempfile.mkdtemp(prefix="armlab-compile-"))
    try:
        tag = str(time.time_ns())
        law = tmp / "fresh_law.py"
        law.write_text(textwrap.dedent(LAW.format(gain=1.0 + int(tag) % 997 * 1e-9, tag=tag)))
        _run(RUN, str(law))  # warms the generic loop if this install has not yet
        # 1. a law nobody compiled yet (new constant -> new source -> new cache key)
        law.write_text(textwrap.dedent(LAW.format(gain=1.5 + int(tag) % 991 * 1e-9,
                                                  tag=tag)))  # fmt: skip
        first = _run(RUN, str(law)).split()
        again = _run(RUN, str(law)).split()
        print("armlab compile times (seconds, a fresh process each)")
        print(f"  new law, simulate() to first result (warm install): {float(first[0]):6.2f}"
              f"   (import to result {float(first[1]):.2f})")  # fmt: skip
        print(f"  same law again, all cached:                          {float(again[0]):6.2f}"
              f"   (import to result {float(again[1]):.2f})")  # fmt: skip
        # 3. a built-in after another law's file changed: same cache key, nothing compiled
        before = _run(BUILTIN).split()
        law.write_text(law.read_text() + "\n# edited\n")
        _run(RUN, str(law))
        after = _run(BUILTIN).split()
        same = before[1] == after[1] and after[2] == "True"
        print(f"  built-in `smc` after another law changed: cache key "
              f"{'unchanged' if before[1] == after[1] else 'CHANGED'}, "
              f"{'loaded from cache' if same else 'COMPILED AGAIN'} ({float(after[0]):.2f} s)")
        if cold:
            env = os.environ.copy()
            env["ARMLAB_CACHE_DIR"] = str(tmp / "empty-cache")
            t0 = time.perf_counter()
            _run(RUN, str(law), env=env)
            generic = time.perf_counter() - t0
            env["ARMLAB_INLINE"] = "always"
            t0 = time.perf_counter()
            _run(RUN, str(law), env=env)
            inlined = time.perf_counter() - t0
            print(f"  empty cache, generic loop (once per install) + law:   {generic:6.1f}")
            print(f"  empty cache, the law's inlined batch loop (per law):  {inlined:6.1f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
