"""auv run: a SITL + autopilot dive end to end, judged from ground truth.

Starts both processes in lockstep on free loopback ports, arms over MAVLink,
holds depth and heading in ALT_HOLD for the given simulated time, writes a
.tlog of everything the ground station saw (autopilot telemetry and sitl's
ground truth), and prints a summary; with --json the summary is one JSON
object on the last line of stdout. Exits non-zero when a pass criterion fails.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from . import mission_run, plot
from .files import MISSION_DIR, shipped
from .harness import Rig, RigOptions
from .mavclient import load_mission_file

ALT_HOLD = 2
DEPTH_TOLERANCE_M = 0.2
HEADING_TOLERANCE_DEG = 3.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line at the end")
    p.add_argument("--duration", type=float, default=120.0, help="simulated seconds (default 120)")
    p.add_argument("--depth", type=float, default=5.0, help="depth to hold (m, default 5)")
    p.add_argument("--heading", type=float, default=90.0, help="heading to hold (deg, default 90)")
    p.add_argument("--vehicle", default="arctic")
    p.add_argument("--seed", type=int, default=None,
                   help="sensor noise seed (default 0; overrides a scenario file's seed:)")
    p.add_argument("--seeds", default=None, metavar="A-B",
                   help="with --scenario: run every seed (a campaign on the local cores; docs/CAMPAIGNS.md)")
    p.add_argument("--perturb", type=float, nargs="?", const=1.0, default=None, metavar="SCALE",
                   help="fly a plant drawn by sitl (--perturb SEED:SCALE, SEED = this run's --seed), "
                        "SCALE times the documented spreads (default 1)")
    p.add_argument("--param", action="append", default=None, metavar="NAME=VALUE",
                   help="with --scenario: an autopilot parameter over the scenario's (repeatable)")
    p.add_argument("--tlog", default=None,
                   help="telemetry log path (default logs/run-<time>.tlog), for every kind of run")
    p.add_argument("--scenario", default=None,
                   help="run a scenario file (a name under params/scenarios/ or a YAML path) instead of the dive; "
                        "built in: lawnmower, seed003-table1 (tools/scenarios_lawnmower.py)")
    mission_run.add_arguments(p)                     # --mission FILE, --time-limit, --law, --current
    from .campaign.cli import add_execution_arguments
    add_execution_arguments(p)                       # --plot (a run's plots, or with --seeds the campaign's);
    #                                                  with --seeds: --out, --scheduler, --workers, --csv, --resume


def perturb_args(args) -> list[str]:
    text = mission_run.run_perturb_text(args)
    return [] if text is None else ["--perturb", text]


def heading_error_deg(target_deg: float, yaw_rad: float) -> float:
    return (math.degrees(yaw_rad) - target_deg + 180.0) % 360.0 - 180.0


def run(args) -> dict:
    tlog = Path(args.tlog)
    options = RigOptions(vehicle=args.vehicle, duration_s=args.duration, seed=args.seed, tlog=tlog,
                         params={"DH_DEPTH_M": args.depth, "DH_HEADING_DEG": args.heading % 360.0},
                         sitl_args=perturb_args(args))
    bar = None
    if not args.json and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=args.duration, unit="sim s", desc="dive", file=sys.stderr)
    with Rig(options) as rig:
        rig.arm_when_ready()
        if rig.gcs.set_mode(ALT_HOLD) != 0:
            raise RuntimeError("ALT_HOLD refused: " + "; ".join(rig.gcs.statustexts[-3:]))
        rig.run_until(args.duration, progress=bar.update if bar else None)
        stats = rig.wait_sitl()
    if bar:
        bar.close()
    if not rig.truth:
        raise RuntimeError("no ground truth received from sitl")
    t, depth, yaw = rig.truth[-1]
    depth_err = abs(depth - args.depth)
    heading_err = abs(heading_error_deg(args.heading, yaw))
    wall = stats.get("wall_time_s", float("nan"))
    summary = {
        "sim_time_s": t,
        "wall_time_s": wall,
        "realtime_factor": t / wall if wall else float("nan"),
        "depth_m": depth,
        "depth_error_m": depth_err,
        "heading_deg": math.degrees(yaw) % 360.0,
        "heading_error_deg": heading_err,
        "lockstep_timeouts": stats.get("lockstep_timeouts", -1),
        "frames": stats.get("frames", 0),
        "tlog": str(tlog),
        "ok": bool(depth_err <= DEPTH_TOLERANCE_M and heading_err <= HEADING_TOLERANCE_DEG
                   and abs(t - args.duration) < 0.5),
    }
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="auv run", description=__doc__)
    add_arguments(parser)
    args = parser.parse_args(argv)
    if args.perturb is not None and not (math.isfinite(args.perturb) and args.perturb >= 0):
        parser.error("--perturb SCALE must be finite and >= 0")
    campaign_only = [f"--{name}" for name in ("out", "scheduler", "workers", "csv", "resume")
                     if getattr(args, name) not in (None, False)]
    if args.seeds is not None:
        if not args.scenario or args.seed is not None or args.mission or args.tlog:
            parser.error("--seeds runs a --scenario over seeds (no --seed, --mission or --tlog with it)")
        if args.law is not None or args.time_limit is not None:
            parser.error("--law and --time-limit do not apply to --seeds (use --param WPNAV_LAW=N)")
        from .campaign.cli import run_seeds
        return run_seeds(args)
    if campaign_only:
        parser.error(f"{', '.join(campaign_only)} apply to --seeds only")
    if args.param and not args.scenario:
        parser.error("--param applies to --scenario")
    if args.scenario and args.scenario not in mission_run.builtin_scenarios():
        unused = [flag for flag, v in (("--law", args.law), ("--time-limit", args.time_limit),
                                       ("--mission", args.mission))
                  if v is not None]
        if unused:
            parser.error(f"{', '.join(unused)} do not apply to a scenario file (set them in the file)")
    args.given_seed = args.seed
    args.seed = 0 if args.seed is None else args.seed
    if args.seed < 0:
        parser.error("--seed must be >= 0")
    # Every run writes a tlog: the dive, a mission and a scenario alike.
    args.tlog = args.tlog or str(Path("logs") / time.strftime("run-%Y%m%d-%H%M%S.tlog"))
    Path(args.tlog).parent.mkdir(parents=True, exist_ok=True)
    if args.mission:
        args.mission = str(shipped(args.mission, MISSION_DIR, (".waypoints", ".plan")))   # a name: the shipped one
    if args.plot:
        try:
            plot.require_matplotlib()
        except ImportError as exc:
            print(f"auv run: --plot: {exc}", file=sys.stderr)
            return 2
    code = _dispatch(args)
    if args.plot and Path(args.tlog).is_file():
        mission = None
        if args.mission:
            mission = load_mission_file(args.mission)
        written, warnings = plot.write_plots(args.tlog, mission=mission)
        for line in [f"warning: {w}" for w in warnings] + [f"plot {p}" for p in written]:
            print(f"auv run: {line}", file=sys.stderr)
    return code


def _dispatch(args) -> int:
    if args.mission or args.scenario in mission_run.builtin_scenarios():
        return mission_run.main(args)
    if args.scenario:
        from .scenario.cli import main as run_scenario_cli
        forwarded = [args.scenario, "--tlog", args.tlog] + (["--json"] if args.json else [])
        forwarded += ["--seed", str(args.given_seed)] if args.given_seed is not None else []
        forwarded += ["--perturb", mission_run.run_perturb_text(args)] if args.perturb is not None else []
        forwarded += ["--current", args.current] if args.current else []
        for pair in args.param or []:
            forwarded += ["--param", pair]
        return run_scenario_cli(forwarded)
    try:
        summary = run(args)
    except (RuntimeError, TimeoutError, OSError) as exc:
        print(f"auv run: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
    else:
        verdict = "PASS" if summary["ok"] else "FAIL"
        print(f"{verdict}: {summary['sim_time_s']:.0f} s simulated in {summary['wall_time_s']:.1f} s "
              f"({summary['realtime_factor']:.0f}x real time); depth {summary['depth_m']:.3f} m "
              f"(error {summary['depth_error_m']:.3f} m), heading {summary['heading_deg']:.2f} deg "
              f"(error {summary['heading_error_deg']:.2f} deg); {summary['lockstep_timeouts']} lockstep timeouts; "
              f"log {summary['tlog']}")
    return 0 if summary["ok"] else 1
