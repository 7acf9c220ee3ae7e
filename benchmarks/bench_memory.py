"""Memory of a long series and the cost of logging.

    python benchmarks/bench_memory.py                 # 200 runs of one sample, then the logging cost
    python benchmarks/bench_memory.py --runs 1000     # the issue's 1000 runs (about 10 minutes)

1. **Long series.** One sample run ``--runs`` times (0.1 MPa, 100 mm/s, compound A, fast-forward,
   16 x 16 nodes; the lowest DOE pressure so that the sample is not worn through before the end)
   through :func:`lft_twin.api.run_scenario` with the Rerun recording on, which streams the logs to
   disk run by run. The resident memory (RSS, from /proc/self/statm) is printed after run 10, at
   every tenth of the series and at the end, with the growth per 100 runs fitted over the second
   half: flat memory means the series does not keep its logs.
2. **Logging cost.** The quickstart at full dynamics, with the recording on and off (best of 3
   each, the same process): wall time of the whole ``run_scenario`` call, and the ratio
   (the target is at most 1.10).
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
import tomllib
from importlib.resources import files

import numpy as np

from lft_twin.api import run_scenario
from lft_twin.scenario import load_scenario, scenario_from_dict


def rss_mb() -> float:
    """Resident memory of this process now, MB."""
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def long_series(n_runs: int, out: str, record: bool = True) -> None:
    d = tomllib.loads(files("lft_twin.scenarios").joinpath("quickstart.toml").read_text())
    d["scenario"]["name"] = f"{n_runs} runs of one sample"
    d["scene"]["fidelity"] = "fast_forward"
    d["test"].update(nominal_pressure_mpa=0.1, n_runin_runs=0, n_measured_runs=n_runs)
    sc = scenario_from_dict(d)
    marks = sorted({10, *(max(1, n_runs * i // 10) for i in range(1, 11))})
    rows = []

    def echo(line: str) -> None:
        if line.startswith("run "):
            k = int(line.split()[1]) + 1
            if k in marks:
                rows.append((k, rss_mb()))
                print(f"  after run {k:5d}: RSS {rows[-1][1]:7.1f} MB", flush=True)

    t0 = time.perf_counter()
    rep = run_scenario(sc, out, echo=echo, record=record, error_estimate="cheap", stream=True)
    wall = time.perf_counter() - t0
    k, mb = np.array(rows).T
    half = k >= k.max() / 2
    slope = np.polyfit(k[half], mb[half], 1)[0] * 100 if half.sum() >= 2 else float("nan")
    where = (f"streamed {rep.recording} ({os.path.getsize(rep.recording) / 2**20:.0f} MB)" if record
             else "recording off")
    print(f"long series: {len(rep.runs)} runs ({rep.result.stop_reason}) in {wall:.0f} s wall; {where}; "
          f"RSS growth over the second half {slope:+.2f} MB per 100 runs")


def logging_cost(out: str) -> None:
    sc = load_scenario("quickstart")
    best = {}
    for _ in range(3):
        for record in (False, True):
            t0 = time.perf_counter()
            run_scenario(sc, os.path.join(out, f"rec_{record}"), record=record, error_estimate="none")
            w = time.perf_counter() - t0
            best[record] = min(best.get(record, w), w)
    print(f"logging cost (quickstart, full dynamics, best of 3): recording off {best[False]:.2f} s, on "
          f"{best[True]:.2f} s: x{best[True] / best[False]:.3f} (target at most x1.10)")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=200, help="runs of the long series (default 200)")
    p.add_argument("--skip-logging", action="store_true", help="only the long series")
    p.add_argument("--no-record", action="store_true",
                   help="the long series without the Rerun recording (to tell the recording's memory from the twin's)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        print(f"memory benchmark: RSS at start {rss_mb():.1f} MB")
        long_series(args.runs, os.path.join(tmp, "long"), record=not args.no_record)
        if not args.skip_logging:
            logging_cost(tmp)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
