"""auv bench sweep [--json] [--runs N] [--scenario NAME]: campaign throughput on Dask.

The same N-run campaign (seeds 0..N-1 of one scenario, default the 90 s
dive-hold) three ways, in one run of the benchmark: a plain loop in this
process (each run the same run process, pinned to the first core: the
baseline), a LocalCluster of 1 worker and one of 2 workers. Each timing
includes starting the cluster. Prints runs_per_min_1, runs_per_min_2,
scaling_2_vs_1 (target >= 1.8 on 2 cores) and dask_overhead_pct of the
1-worker campaign over the plain loop (target <= 5 %).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

from ..campaign.runner import local_core_count, run_campaign, run_plain
from ..campaign.spec import Campaign

SCALING_TARGET = 1.8
OVERHEAD_TARGET_PCT = 5.0


def _tasks(scenario: str, runs: int, out_dir: str) -> list[dict]:
    tasks = Campaign(name="bench-sweep", scenarios=[scenario], seeds=list(range(runs))).runs()
    for t in tasks:
        t["tlog"] = os.path.join(out_dir, f"{t['run_id']}.tlog")
    return tasks


def run(runs: int = 8, scenario: str = "dive-hold") -> dict:
    rows: dict[str, list] = {"plain": [], "dask_1": [], "dask_2": []}
    wall: dict[str, float] = {}
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [None]
    with tempfile.TemporaryDirectory(prefix="auv-bench-sweep-") as tmp:
        for way in ("plain", "dask_1", "dask_2"):
            tasks = _tasks(scenario, runs, tmp)
            t0 = time.monotonic()
            if way == "plain":
                run_plain(tasks, rows[way].append, core=cores[0])
            else:
                run_campaign(tasks, rows[way].append, workers=int(way[-1]))
            wall[way] = time.monotonic() - t0
    per_min = {way: 60.0 * runs / wall[way] for way in wall}
    result = {
        "runs": runs, "scenario": scenario, "cores": local_core_count(),
        "wall_plain_s": wall["plain"], "wall_1_s": wall["dask_1"], "wall_2_s": wall["dask_2"],
        "runs_per_min_plain": per_min["plain"], "runs_per_min_1": per_min["dask_1"],
        "runs_per_min_2": per_min["dask_2"],
        "scaling_2_vs_1": wall["dask_1"] / wall["dask_2"],
        "dask_overhead_pct": 100.0 * (wall["dask_1"] - wall["plain"]) / wall["plain"],
        "runs_passed": {way: sum(1 for r in rs if r["ok"]) for way, rs in rows.items()},
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
    result["ok"] = bool(result["scaling_2_vs_1"] >= SCALING_TARGET
                        and result["dask_overhead_pct"] <= OVERHEAD_TARGET_PCT
                        and all(n == runs for n in result["runs_passed"].values()))
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="auv bench sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--scenario", default="dive-hold")
    args = p.parse_args(argv)
    if args.runs < 2:
        p.error("--runs must be >= 2")
    r = run(args.runs, args.scenario)
    print(f"sweep of {r['runs']} x {r['scenario']}: plain loop {r['wall_plain_s']:.1f} s "
          f"({r['runs_per_min_plain']:.2f} runs/min), 1 worker {r['wall_1_s']:.1f} s ({r['runs_per_min_1']:.2f}), "
          f"2 workers {r['wall_2_s']:.1f} s ({r['runs_per_min_2']:.2f}); scaling {r['scaling_2_vs_1']:.2f} "
          f"(target >= {SCALING_TARGET}), Dask overhead {r['dask_overhead_pct']:+.1f} % (target <= "
          f"{OVERHEAD_TARGET_PCT:g} %); load average {r['load_average_1min']}")
    if args.json:
        print(json.dumps(r))
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
