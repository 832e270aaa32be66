"""``armlab tune`` bound by the loop, not by the tuner (issue 10): trials per second.

The shipped study ``armlab/tune/examples/smc_thesis.toml``: the six gains of the thesis
SMC (K, lambda, phi per joint), TPE, 8 trials per batch, on a 64-member ensemble of 10 s
runs at 1 kHz (``sim.dt`` = 1 ms: 10,000 arm-steps a run, 640,000 a trial).  Printed,
timed in this run on this machine:

* the study end to end (``armlab.tune.tune`` without the report): trials per second, wall
  time, and the shares of the wall time in the compiled loop (``timings["loop"]`` of every
  batch), in the rest of ``simulate_batch`` (setup, metrics) and in the tuner (asking,
  telling, the SQLite storage);
* the report (held-out validation, files, figures), timed apart;
* the baseline: the same trials' ensembles through a plain per-run loop (one
  ``simulate_batch`` call per member, as an objective function calling ``simulate`` would),
  on the first ``--baseline-trials`` trials, as trials per second and the ratio.

Targets (issue 10): at least 70 % of the wall time in the loop, 200 trials in under 60 s on
the 2-core development machine.  A short study runs first so that the compiled loop is
loaded from the cache and the imports are done before anything is timed.

    python benchmarks/tune.py [--trials 200] [--baseline-trials 8] [--threads N]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
import warnings
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--baseline-trials", type=int, default=8)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()

    import optuna

    from armlab.sim import simulate_batch
    from armlab.tune import example_path, prepare, tune
    from armlab.tune.driver import STUDY_NAME, open_storage

    study = example_path("smc_thesis")
    tmp = Path(tempfile.mkdtemp(prefix="armlab_bench_tune_"))
    try:
        tune(study, tmp / "warm", trials=8, threads=args.threads, report=False)

        t0 = time.perf_counter()
        res = tune(study, tmp / "run", trials=args.trials, threads=args.threads, report=False)
        wall = time.perf_counter() - t0
        t = res.timings
        prep = prepare(study)
        n_members = len(prep.ensemble)
        cfg = prep.ensemble.configs[0]
        steps = n_members * cfg.n_ctrl * cfg.n_sub
        print(f"study: {prep.study.name}, {len(prep.space.dimensions)} parameters, "
              f"{n_members} members of {cfg.t_final:g} s at {cfg.control_rate:g} Hz "
              f"(dt {cfg.dt:g} s), batch {prep.study.batch}, sampler {prep.study.chosen_sampler}")
        print(f"end to end (tune, no report): {res.n_complete} trials in {wall:.2f} s = "
              f"{res.n_complete / wall:.2f} trials/s "
              f"({res.n_complete * steps / wall / 1e6:.2f} M arm-steps/s)")
        print(f"  compiled loop  {t['loop']:7.2f} s  {100 * t['loop'] / wall:5.1f} % of wall")
        print(f"  rest of batch  {t['simulate'] - t['loop']:7.2f} s  "
              f"{100 * (t['simulate'] - t['loop']) / wall:5.1f} %  (setup, metrics)")
        print(f"  tuner          {t['tuner']:7.2f} s  {100 * t['tuner'] / wall:5.1f} %  "
              f"(sampler, SQLite storage)")
        print(f"  other          {wall - t['simulate'] - t['tuner']:7.2f} s  (checks, ensemble)")
        print(f"  loop share of the optimisation alone (ask/simulate/tell, {t['wall']:.2f} s): "
              f"{100 * t['loop'] / t['wall']:.1f} %")

        t1 = time.perf_counter()
        ostudy = optuna.load_study(study_name=STUDY_NAME, storage=open_storage(tmp / "run"))
        from armlab.tune.report import write_report

        write_report(prep, ostudy, tmp / "run")
        print(f"report (held-out validation, files, figures): {time.perf_counter() - t1:.2f} s")

        complete = (optuna.trial.TrialState.COMPLETE,)
        done = ostudy.get_trials(deepcopy=False, states=complete)[: args.baseline_trials]
        points = [prep.space.controller_params(tr.params) for tr in done]
        t2 = time.perf_counter()
        loop_alone = 0.0
        for p in points:
            runs, configs = prep.ensemble.trial_runs([p])
            cs = configs if isinstance(configs, list) else [configs] * len(runs)
            for r, c in zip(runs, cs, strict=True):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    out = simulate_batch([r], c, threads=args.threads, warn=False)
                loop_alone += out.timings["loop"]
        base = time.perf_counter() - t2
        rate_base = len(points) / base
        rate = res.n_complete / wall
        print(f"baseline, one simulate_batch per run: {len(points)} trials in {base:.2f} s = "
              f"{rate_base:.2f} trials/s (loop {100 * loop_alone / base:.1f} % of it)")
        print(f"ratio batched / per-run: {rate / rate_base:.1f} x")
        share = t["loop"] / wall
        per200 = 200 / rate
        print(f"targets: loop share {100 * share:.1f} % (>= 70 %: "
              f"{'met' if share >= 0.7 else 'NOT met'}); 200 trials in {per200:.1f} s "
              f"(< 60 s: {'met' if per200 < 60 else 'NOT met'})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
