"""Sweeps bound by the loop, not by Python (issue 9): end to end against the loop alone.

For each size N, a Monte Carlo study of N runs of 2 s at 1 kHz (``sim.dt`` = 1 ms: 2,000
arm-steps a run) on ``thesis_dist3``: a 5 x 5 grid of link-1 mass and disturbance
amplitude, times N / 25 random disturbance seeds per grid point.  Printed, timed in this
run on this machine:

* end to end: ``run_sweep`` from the study file to ``runs.parquet`` (planning, building
  the runs, the loop, the chunk files and the joined table), and to the end of the
  summary (figures, worst runs);
* the loop alone on the same runs: one ``simulate_batch`` call over the very runs of the
  sweep, built beforehand (its ``timings["loop"]``: the compiled loop only);
* the ratio end to end / loop alone (the target is >= 0.5 for N = 100,000);
* the per-run cost of building runs by the reference path (a validated scenario per run,
  what sweeps did before), on a sample of runs, for comparison.

``--random-plant`` adds a uniform link-2 mass per run (every run its own arm, built and
validated per run).  A small sweep of the same study runs first, so that the compiled loop
is loaded from the cache and the imports are done before anything is timed.

    python benchmarks/sweep.py [--sizes 20000 100000] [--random-plant] [--threads N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

STUDY = """
name = "bench_{n}"
base = "thesis_dist3"
root_seed = 2020
n_samples = {samples}
chunk_size = {chunk}
[overrides]
"sim.t_final" = 2.0
"sim.transient" = 1.0
"sim.dt" = 1e-3
"sim.control_rate" = 1000.0
[[grid]]
path = "plant.m1"
linspace = [0.5, 1.5, 5]
[[grid]]
name = "amplitude"
path = ["disturbance.d1.low", "disturbance.d1.high", "disturbance.d2.low", "disturbance.d2.high"]
scale = [-1.0, 1.0, -1.0, 1.0]
values = [0.0, 5.0, 10.0, 15.0, 20.0]
[[random]]
path = "seed"
distribution = "integers"
{extra}
[success]
max_error_after = 0.05
"""

RANDOM_PLANT = """
[[random]]
path = "plant.m2"
distribution = "uniform"
low = 0.4
high = 0.6
"""


def write_study(folder: Path, n: int, chunk: int, random_plant: bool) -> Path:
    path = folder / f"bench_{n}.toml"
    extra = RANDOM_PLANT if random_plant else ""
    path.write_text(STUDY.format(n=n, samples=max(1, n // 25), chunk=chunk, extra=extra))
    return path


def case(folder: Path, n: int, chunk: int, random_plant: bool, threads: int | None) -> None:
    from armlab.batch import load_study, make_plan, run_sweep
    from armlab.sim import simulate_batch

    study = write_study(folder, n, chunk, random_plant)
    out = folder / f"out_{n}"
    shutil.rmtree(out, ignore_errors=True)
    st, text = load_study(study)
    n_runs = st.n_runs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the 1 kHz sampling warning of the thesis gains
        wall0 = time.time()
        t0 = time.perf_counter()
        run_sweep(study, out, progress=False, threads=threads)
        total = time.perf_counter() - t0
    to_table = os.stat(out / "runs.parquet").st_mtime - wall0

    # the loop alone, on the same runs
    plan = make_plan(st, text, study)
    steps = plan.steps_per_run
    t0 = time.perf_counter()
    built = plan.builder().build(0, n_runs)
    t_build = time.perf_counter() - t0
    assert len(built.runs) == n_runs
    res = simulate_batch(built.runs, plan.config(), threads=threads, warn=False)
    loop = res.timings["loop"]
    batch = sum(res.timings.values())

    # the reference path (a validated scenario per run), on a sample
    sample = range(0, n_runs, max(1, n_runs // 200))
    builder = plan.builder()
    t0 = time.perf_counter()
    for i in sample:
        builder.slow(st.realise(i)[1])
    slow_us = (time.perf_counter() - t0) / len(sample) * 1e6

    def rate(seconds: float) -> float:
        return n_runs * steps / seconds / 1e6

    label = "random plant" if random_plant else "grid plant"
    print(f"N = {n_runs:,} runs x {steps} arm-steps ({label}, chunks of {chunk}):")
    print(f"  loop alone          {loop:8.2f} s  {rate(loop):7.2f} M arm-steps/s")
    print(f"  simulate_batch      {batch:8.2f} s  {rate(batch):7.2f} M arm-steps/s (setup incl.)")
    print(f"  build the runs      {t_build:8.2f} s  {t_build / n_runs * 1e6:7.1f} us/run (columns)")
    print(f"  reference path                  {slow_us:7.1f} us/run (a scenario per run)")
    print(f"  end to end, table   {to_table:8.2f} s  {rate(to_table):7.2f} M arm-steps/s")
    print(f"  end to end, summary {total:8.2f} s  {rate(total):7.2f} M arm-steps/s")
    print(
        f"  ratio end to end / loop alone: {rate(to_table) / rate(loop):.2f} to runs.parquet, "
        f"{rate(total) / rate(loop):.2f} with the summary (target >= 0.5)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20_000, 100_000])
    ap.add_argument("--chunk", type=int, default=2000, help="chunk_size of the study")
    ap.add_argument("--random-plant", action="store_true", help="also a random m2 per run")
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()

    import numba

    print(f"numba threads: {args.threads or numba.get_num_threads()}, cpus: {os.cpu_count()}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        from armlab.batch import run_sweep

        with warnings.catch_warnings():  # warm-up: cached kernel loaded, imports done
            warnings.simplefilter("ignore")
            for random_plant in {False, args.random_plant}:
                run_sweep(write_study(folder, 100, 50, random_plant), folder / "warm",
                          progress=False, threads=args.threads)  # fmt: skip
                shutil.rmtree(folder / "warm")
        for n in args.sizes:
            case(folder, n, args.chunk, False, args.threads)
            if args.random_plant:
                case(folder, n, args.chunk, True, args.threads)


if __name__ == "__main__":
    main()
