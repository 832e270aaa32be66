"""Cost of the single run's chattering metrics (issue 11 item 6): time and memory.

:func:`armlab.simulate` records every control sample in memory, computes the four
chattering metrics from it and thins the result to ``record_every``.  Before, a thinned
run recorded every ``record_every``-th sample only and had no chattering metrics; that
path is still the one taken when the full recording does not fit the memory budget, so it
is timed here as the baseline, in this run, on the same scenario (a memory limit just
above the thinned run's need sends the run down it).  Prints, for the 20 s thesis run
``thesis_slow_sign`` at the stride ``armlab simulate`` writes by default (10):

* wall time (best of ``--repeat``) and peak of the allocations traced by ``tracemalloc``
  (NumPy's arrays included) of the baseline and of the run with the metrics, and ratios;
* the same for ``record_every = 1`` (every sample kept: the metrics cost the filtering);
* the time of :func:`armlab.metrics.chattering` alone on that run.

    python benchmarks/chatter_single.py [--scenario thesis_slow_sign] [--every 10]
                                        [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

from armlab.metrics import chattering
from armlab.scenarios import load_scenario
from armlab.sim.engine import _need


def measure(fn, repeat: int) -> tuple[float, float]:
    """Best wall time (s) of ``repeat`` calls and the traced allocation peak (bytes)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return best, float(peak)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis_slow_sign")
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    sc = load_scenario(args.scenario)
    config = sc.sim_config()
    thin_need, _ = _need([sc.to_run()], config, config.n_ctrl // args.every + 1)
    limit = 1.05 * thin_need  # the thinned recording fits, the full one does not

    def base():
        res = sc.simulate(warn=False, record_every=args.every, memory_limit=limit)
        assert "chatter_note" in res.info

    def new():
        res = sc.simulate(warn=False, record_every=args.every)
        assert "chatter_note" not in res.info

    full = sc.simulate(warn=False, record_every=1)  # warm-up: loads the compiled loop
    base()
    print(f"{sc.name}: t_final {config.t_final:g} s, {config.n_ctrl + 1} samples, "
          f"transient {config.transient:g} s")  # fmt: skip
    rows = [
        (f"record_every {args.every}, no chattering metrics (baseline)", base),
        (f"record_every {args.every}, chattering metrics", new),
        ("record_every 1, chattering metrics",
         lambda: sc.simulate(warn=False, record_every=1)),
        ("armlab.metrics.chattering alone",
         lambda: chattering(full.t, full.q, full.s, config.transient, q_ref=full.q_ref)),
    ]  # fmt: skip
    first = None
    print(f"{'':58s} {'time s':>8s} {'x base':>7s} {'peak MB':>8s} {'x base':>7s}")
    for label, fn in rows:
        t, peak = measure(fn, args.repeat)
        first = first or (t, peak)
        print(f"{label:58s} {t:8.3f} {t / first[0]:7.2f} {peak / 1e6:8.1f} "
              f"{peak / first[1]:7.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
