"""What ``armlab simulate`` and ``armlab compare`` cost (issue 9): time, file size, memory.

Prints, measured in this run on this machine:

* the wall time of ``armlab simulate thesis_slow_sign`` (a fresh process, warm cache) with
  the default output (at most 20 001 rows), with ``--every 1`` and with
  ``--format parquet``, and each one's ``timeseries.*`` size;
* the time to write the 20 s run's full-rate time series three ways: the old writer
  (pandas, ``float_format="%.10g"``, the baseline), :meth:`SimulationResult.to_csv`
  (Arrow) and :meth:`SimulationResult.to_parquet`, with the ratios against the baseline;
* with ``--compare``, the max RSS of ``armlab compare --controllers all --scenarios
  thesis`` (``/usr/bin/time -v``).

    python benchmarks/outputs.py [--compare]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cli(args: list[str], timed: bool = False) -> tuple[float, str]:
    cmd = [sys.executable, "-m", "armlab.cli", *args]
    if timed:
        cmd = ["/usr/bin/time", "-v", *cmd]
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    return time.perf_counter() - t, proc.stderr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", action="store_true", help="also measure armlab compare")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _cli(["simulate", "thesis_slow_sign", "-o", str(tmp / "warm"), "-q"])  # warm the cache
        print("armlab simulate thesis_slow_sign (fresh process, warm cache):")
        for label, extra, name in [
            ("default", [], "timeseries.csv"),
            ("--every 1", ["--every", "1"], "timeseries.csv"),
            ("--format parquet", ["--format", "parquet"], "timeseries.parquet"),
        ]:
            out = tmp / label.replace(" ", "_")
            wall, _ = _cli(["simulate", "thesis_slow_sign", "-o", str(out), "-q", *extra])
            size = (out / name).stat().st_size
            print(f"  {label:18s} {wall:6.2f} s   {name} {size / 1e6:7.1f} MB")

        from armlab.scenarios import load_scenario

        res = load_scenario("thesis_slow_sign").simulate(warn=False)
        t = time.perf_counter()
        res.to_pandas().to_csv(tmp / "old.csv", index=False, float_format="%.10g")
        base = time.perf_counter() - t
        print(f"full-rate time series ({res.t.size} rows):")
        old_mb = (tmp / "old.csv").stat().st_size / 1e6
        print(f"  pandas %.10g (baseline) {base:6.2f} s  {old_mb:6.1f} MB")
        for label, write, name in [("to_csv (Arrow)", res.to_csv, "new.csv"),
                                   ("to_parquet", res.to_parquet, "new.parquet")]:  # fmt: skip
            t = time.perf_counter()
            write(tmp / name)
            dt = time.perf_counter() - t
            mb = (tmp / name).stat().st_size / 1e6
            print(f"  {label:23s} {dt:6.2f} s  {mb:6.1f} MB   {base / dt:5.1f}x faster")
        if a.compare:
            wall, err = _cli(["compare", "--controllers", "all", "--scenarios", "thesis",
                              "--out", str(tmp / "cmp")], timed=True)  # fmt: skip
            m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", err)
            rss = int(m.group(1)) / 1e3 if m else float("nan")
            print(f"armlab compare --controllers all --scenarios thesis: {wall:.1f} s, "
                  f"max RSS {rss:.0f} MB")  # fmt: skip


if __name__ == "__main__":
    main()
