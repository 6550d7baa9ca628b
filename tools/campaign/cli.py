"""auv sweep SPEC.yaml: a campaign on local cores or an existing Dask cluster (docs/CAMPAIGNS.md).

Writes OUT/results.parquet (one row per run; --csv adds results.csv), the
journal OUT/runs.jsonl, each run's tlog under OUT/tlogs/ and, with --plot, one
PNG per criterion; prints the summary per grid cell, with --json as one JSON
line last. Exit status: 0 every run passed, 1 some failed, 2 bad input or an
unreachable scheduler, 130 interrupted (the finished rows are kept: --resume).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from .spec import (
    Campaign,
    SpecError,
    check_param,
    load_campaign,
    param_defs,
    parse_seeds,
)


def add_execution_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=None, metavar="DIR", help="campaign directory (table, journal, tlogs, plots)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (default: a LocalCluster, one worker per core)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: one per core)")
    p.add_argument("--csv", action="store_true", help="also write results.csv")
    p.add_argument("--plot", action="store_true", help="one PNG per criterion next to the table")
    p.add_argument("--resume", action="store_true", help="continue the campaign in --out, skipping finished runs")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("spec", help="the campaign file (YAML)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line last")
    p.add_argument("--run-timeout", type=float, default=None, metavar="S",
                   help="wall seconds per run before it is stopped and recorded as failed (default: the spec's)")
    add_execution_arguments(p)
    return p


def execute_campaign(campaign: Campaign, args, out_dir: Path) -> tuple[list[dict], bool]:
    """Run what is left of ``campaign`` into ``out_dir``; (every row, interrupted)."""
    from .runner import (
        SchedulerUnreachable,
        become_subreaper,
        reap_descendants,
        run_campaign,
    )
    from .table import Journal, write_table

    if args.workers is not None and args.scheduler:
        raise SpecError("--workers applies to the local cluster, not to --scheduler")
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}")
    journal = Journal(out_dir)
    earlier = journal.rows()
    if earlier and not args.resume:
        raise SpecError(f"{out_dir} holds {len(earlier)} runs of an earlier campaign: "
                        f"--resume continues it, or choose another --out")
    tasks = campaign.runs()
    (out_dir / "tlogs").mkdir(parents=True, exist_ok=True)
    for t in tasks:
        t["tlog"] = str((out_dir / "tlogs" / f"{t['run_id']}.tlog").resolve())
    ids = {t["run_id"] for t in tasks}
    rows = [r for r in earlier if r["run_id"] in ids]
    done = {r["run_id"] for r in rows}
    todo = [t for t in tasks if t["run_id"] not in done]
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), initial=len(done), unit="run", desc=campaign.name, file=sys.stderr,
               disable=not sys.stderr.isatty(), dynamic_ncols=True)
    failed = [sum(1 for r in rows if not r["ok"])]

    def on_row(row: dict) -> None:
        journal.append(row)
        rows.append(row)
        write_table(rows, out_dir)
        failed[0] += 0 if row["ok"] else 1
        bar.set_postfix(failed=failed[0])
        bar.update(1)

    interrupted = False
    if not args.scheduler:
        become_subreaper()
    try:
        run_campaign(todo, on_row, scheduler=args.scheduler, workers=args.workers)
    except KeyboardInterrupt:
        interrupted = True
    except SchedulerUnreachable as exc:
        raise SpecError(str(exc)) from None
    finally:
        bar.close()
        if not args.scheduler:
            reap_descendants()
    if rows:
        write_table(rows, out_dir, csv=args.csv)
    return rows, interrupted


def report(campaign_name: str, rows: list[dict], out_dir: Path, args, interrupted: bool) -> int:
    from .table import TABLE, summarize

    cells = summarize(rows)
    plots = []
    if args.plot and rows:
        from .plots import plot_criteria
        plots = [str(p) for p in plot_criteria(rows, out_dir)]
    for c in cells:
        print(f"{c['cell']}: {c['passed']}/{c['runs']} passed")
        for key in sorted(k for k in c if k.endswith("_mean")):
            name = key[:-5]
            print(f"    {name}: mean {c[key]:.4g}, p95 {c[name + '_p95']:.4g}, worst {c[name + '_worst']:.4g}")
    passed = sum(1 for r in rows if r["ok"])
    print(f"{campaign_name}: {passed}/{len(rows)} runs passed; table {out_dir / TABLE}"
          + ("; INTERRUPTED (--resume continues)" if interrupted else ""))
    if args.json:
        print(json.dumps(_clean({"campaign": campaign_name, "runs": len(rows), "passed": passed,
                                 "pass_rate": passed / len(rows) if rows else math.nan, "interrupted": interrupted,
                                 "table": str(out_dir / TABLE), "plots": plots, "cells": cells})))
    if interrupted:
        return 130
    return 0 if rows and passed == len(rows) else 1


def _clean(obj):
    """NaN as null: JSON has no NaN."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    return None if isinstance(obj, float) and not math.isfinite(obj) else obj


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        campaign = load_campaign(args.spec)
        if args.run_timeout is not None:
            campaign.time_limit_s = args.run_timeout
        out_dir = Path(args.out or Path("campaigns") / campaign.name)
        out_dir.mkdir(parents=True, exist_ok=True)
        rows, interrupted = execute_campaign(campaign, args, out_dir)
    except SpecError as exc:
        print(f"auv sweep: {exc}", file=sys.stderr)
        return 2
    return report(campaign.name, rows, out_dir, args, interrupted)


# -- auv run --scenario NAME --seeds A-B: the same runner, one axis ----------------------------
def run_seeds(args) -> int:
    """`auv run --scenario NAME --seeds A-B [--perturb [SCALE]] [--param K=V] [--current N,E,D] --json`."""
    from .spec import check_scenario
    from .table import overall

    try:
        seeds = parse_seeds(args.seeds)
        check_scenario(args.scenario, "--scenario")
        plant = "none"
        if args.perturb is not None:                   # a SCALE (tools/run.py checked it): run N flies draw N
            plant = "draw" if args.perturb == 1.0 else f"draw:{args.perturb:g}"
        campaign = Campaign(name=f"{Path(args.scenario).stem}-seeds-{seeds[0]}-{seeds[-1]}",
                            scenarios=[args.scenario], seeds=seeds, plants=[plant],
                            currents=[args.current], params={k: [v] for k, v in parse_params(args.param).items()})
        out_dir = Path(args.out or Path("logs") / time.strftime(f"{campaign.name}-%Y%m%d-%H%M%S"))
        out_dir.mkdir(parents=True, exist_ok=True)
        rows, interrupted = execute_campaign(campaign, args, out_dir)
    except (SpecError, ValueError) as exc:
        print(f"auv run: {exc}", file=sys.stderr)
        return 2
    from .table import TABLE

    s = overall(rows)
    s.pop("cell", None)
    s.update({"scenario": campaign.scenarios[0], "seeds": f"{seeds[0]}-{seeds[-1]}", "plant": plant,
              "interrupted": interrupted, "table": str(out_dir / TABLE)})
    print(f"{s['scenario']} seeds {s['seeds']}: {s['passed']}/{s['runs']} passed; table {s['table']}")
    if args.json:
        print(json.dumps(_clean(s)))
    if interrupted:
        return 130
    return 0 if s["runs"] and s["passed"] == s["runs"] else 1


def parse_params(pairs: list[str] | None) -> dict:
    """``["HDG_KP=5"]`` -> {"HDG_KP": 5.0}, checked against the autopilot's declared ranges."""
    out = {}
    defs = param_defs() if pairs else {}
    for pair in pairs or []:
        name, sep, value = pair.partition("=")
        if not sep:
            raise SpecError(f"--param {pair!r}: expected NAME=VALUE")
        try:
            out[name] = check_param(name, value, "--param", defs)
        except ValueError as exc:
            raise SpecError(str(exc)) from None
    return out


if __name__ == "__main__":
    sys.exit(main())
