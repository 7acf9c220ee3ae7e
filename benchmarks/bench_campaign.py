"""Campaign throughput: the Table 3-3 campaign at the fast-forward fidelity on 1 and 2 workers,
with the same campaign at full dynamics projected from a measured subset, and peak memory.

    python benchmarks/bench_campaign.py                       # the whole Table 3-3 campaign (60 x 11 runs)
    python benchmarks/bench_campaign.py --subset 12           # a quick look: every 5th condition

Prints, all measured in this process on this machine:
  - wall time of the campaign on 1 worker and on 2 workers, runs per second, and the ratio
    (throughput on 2 workers / on 1: the target is 1.8);
  - the full-dynamics campaign, projected: for each sliding speed one condition (compound A,
    0.2 MPa) is run at full dynamics with the same run counts, its realtime factor measured, and
    every condition's simulated time (known from its fast-forward run) divided by it; the 1-worker
    projection is divided by the measured 2-worker scaling;
  - peak resident memory (RSS) of this process and of the largest worker.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time

from lft_twin.parallel import pool as parallel_pool, single_threaded
from lft_twin.studies.fidelity import Condition, run_condition, table_3_3


def _campaign(tasks, workers: int) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    if workers == 1:
        results = [run_condition(t) for t in tasks]
    else:
        with parallel_pool(workers) as ex:
            results = list(ex.map(run_condition, tasks, chunksize=1))
    return time.perf_counter() - t0, results


def _warm() -> None:
    """Compile or load the numba kernel (cached on disk) before any timing."""
    run_condition((Condition("compound_A", 0.2, 100.0), "fast_forward", 0, 1, 4))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runin", type=int, default=5, help="run-in runs per condition (3.2.5: 5)")
    p.add_argument("--measured", type=int, default=6, help="measured runs per condition (default 6)")
    p.add_argument("--nodes", type=int, default=16, help="contact nodes along and across (default 16)")
    p.add_argument("--subset", type=int, default=60, help="conditions to run (evenly spread over Table 3-3)")
    p.add_argument("--full-runs", type=int, default=2,
                   help="runs per full-dynamics sample condition for the projection (default 2: 1 run-in + 1)")
    args = p.parse_args(argv)
    conds = table_3_3()
    if args.subset < len(conds):
        step = len(conds) / args.subset
        conds = [conds[int(i * step)] for i in range(args.subset)]
    n_runs = len(conds) * (args.runin + args.measured)
    print(f"campaign benchmark: {len(conds)} conditions x {args.runin}+{args.measured} runs = {n_runs} runs, "
          f"{args.nodes}x{args.nodes} nodes, fast-forward fidelity; python {sys.version.split()[0]}, "
          f"cpu_count {os.cpu_count()}")
    single_threaded()  # the 1-worker line runs here: the same one BLAS thread as each pool worker
    _warm()
    # the longest first, as the campaign runner starts them (lft_twin.campaign.runner.longest_first)
    tasks = [(c, "fast_forward", args.runin, args.measured, args.nodes)
             for c in sorted(conds, key=lambda c: c.speed_mm_per_s)]
    wall1, res1 = _campaign(tasks, 1)
    wall2, res2 = _campaign(tasks, 2)
    bad = [r for r in res1 + res2 if r["stop_reason"] != "sequence done"]
    sim_total = sum(r["sim_time_s"] for r in res1)
    jumped = sum(r["jumped_steps"] for r in res1) / sum(r["steps"] for r in res1)
    print(f"1 worker : {wall1:7.1f} s wall, {n_runs / wall1:6.2f} runs/s ({sim_total:.0f} s simulated, "
          f"{100 * (1 - jumped):.1f} % of the steps integrated)")
    print(f"2 workers: {wall2:7.1f} s wall, {n_runs / wall2:6.2f} runs/s; scaling x{wall1 / wall2:.2f} "
          f"(target x1.8); target under 60 s: {'met' if wall2 < 60 else 'not met'}")
    if bad:
        print(f"conditions that did not finish: {[(r['condition'], r['stop_reason']) for r in bad]}")
    # ---- full dynamics, projected from one condition per speed
    n_ri = min(1, args.full_runs - 1)
    rate = {}
    for v in sorted({c.speed_mm_per_s for c in conds}):
        r = run_condition((Condition("compound_A", 0.2, v), "full", n_ri, args.full_runs - n_ri, args.nodes))
        rate[v] = r["sim_time_s"] / r["wall_s"]
        print(f"full dynamics sample at {v:5g} mm/s: realtime x{rate[v]:.1f} ({r['sim_time_s']:.0f} s simulated "
              f"in {r['wall_s']:.1f} s)")
    proj1 = sum(r["sim_time_s"] / rate[Condition(**r["condition"]).speed_mm_per_s] for r in res1)
    proj2 = proj1 / (wall1 / wall2)
    print(f"full dynamics, projected: {proj1:.0f} s on 1 worker ({proj1 / 3600:.2f} h), {proj2:.0f} s on 2 workers; "
          f"fast-forward is x{proj1 / wall1:.1f} faster")
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(f"peak RSS: this process (1-worker campaign and the full samples) {me:.0f} MB; "
          f"largest 2-worker campaign worker {kids:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
