"""The closed loop, two processes in lockstep: frames per second, real-time
factor and the autopilot's cycle time, against two baselines measured in the
same invocation:

- the same code in one process (tools/bench/inprocess.py): sitl's plant, sea,
  thrusters and sensors stepped with the real Autopilot object (EKF, fault
  monitor, adaptive layer, control, telemetry at their rates), no socket and
  no sim-link encoding. ``wire_ratio`` (two-process / one-process frames per
  second) is what the process split and MAVLink cost.
- the two-process loop of an earlier commit (``--baseline``, f8d2234 by
  default: main when issue 14 was filed), from ``git archive`` of that commit
  into a temporary directory, run with the same interpreter, alternated with
  ours so that both see the same machine. ``speedup_vs_baseline`` is the ratio
  of the real-time factors.

Both runs fly ALT_HOLD (5 m, heading 90 deg) with the EKF, the fault monitor
and the adaptive layer on; each two-process run is a child process running
that tree's own ``lockstep``. Each wall-clock figure is the best of
``--repeats`` runs. On a shared machine the wall clock mostly measures the
other programs, so the CPU time of all the loop's processes is measured too
(getrusage of the children): the least over the long runs less that of a
10 s run, per frame in between (``cpu_us_per_frame``; start-up, settling and
arming cancel out), for ours and the baseline's alike.

``--realtime``: both programs on the wall clock (10 simulated minutes by
default): cycle start jitter and cycles longer than the period.

``--stages``: where a frame's time goes, stage by stage, in one process
(tools/bench/inprocess.py ``stages``), each optimised stage beside its
reference (pymavlink's codec, the EKF's first predict) on the same frames.

    auv bench loop [--json] [--duration S] [--repeats N] [--baseline REV|none] [--realtime] [--stages]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from autopilot.cli import FRAME_DIR
from tools.bench import inprocess
from tools.harness import REPO, Rig, RigOptions

BASELINE_COMMIT = "f8d2234"
FRAME = FRAME_DIR / "arctic.yaml"     # the autopilot's own description
HOLD_PARAMS = {"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0}
# issue 14's targets
TARGET_SPEEDUP = 5.0                  # realtime_factor / the baseline commit's
TARGET_WIRE_RATIO = 0.9
TARGET_CYCLE_MEDIAN_US = 150.0
TARGET_CYCLE_P99_US = 1000.0
TARGET_JITTER_US = 1000.0             # --realtime: std of the cycle start interval
TARGET_OVERRUN_SHARE = 0.001          # --realtime: cycles longer than the period


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a live process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _autopilot_stats(rig: Rig) -> dict:
    """The autopilot's figures so far (--stats-json answers SIGUSR1 with one JSON line)."""
    os.kill(rig.autopilot.pid, signal.SIGUSR1)
    return json.loads(rig.autopilot.stdout.readline())


def lockstep(duration_s: float) -> dict:
    """Our two processes in lockstep for ``duration_s`` simulated seconds of ALT_HOLD."""
    with Rig(RigOptions(duration_s=duration_s, params=HOLD_PARAMS, autopilot_args=["--stats-json"])) as rig:
        rig.arm_when_ready()
        rig.gcs.set_mode(2)
        ticks0 = _autopilot_stats(rig)["ticks"]
        ap_cpu0_s = _cpu_s(rig.autopilot.pid)
        stats = rig.wait_sitl(timeout_s=duration_s * 2 + 60)
        ap_cpu_s = _cpu_s(rig.autopilot.pid) - ap_cpu0_s
        rig.autopilot.terminate()
        out, _ = rig.autopilot.communicate(timeout=10)
    ap = json.loads(out.strip().splitlines()[-1])
    frames = max(1, ap["ticks"] - ticks0)
    return {"frames_per_s": stats["frames"] / stats["wall_time_s"],
            "realtime_factor": stats["sim_time_s"] / stats["wall_time_s"],
            "lockstep_timeouts": stats["lockstep_timeouts"],
            "cycle_median_us": ap["cycle_median_us"], "cycle_p99_us": ap["cycle_p99_us"],
            "task_errors": sum(t["errors"] for t in ap["tasks"].values()),
            "sitl_cpu_us_per_frame": 1e6 * stats["cpu_s"] / stats["frames"] if "cpu_s" in stats else math.nan,
            "autopilot_cpu_us_per_frame": 1e6 * ap_cpu_s / frames,
            "final_depth_m": stats["final_depth_m"]}


def tree_lockstep(tree: Path, duration_s: float) -> dict:
    """A source tree's two-process loop (its own tools.bench.loop.lockstep) in a child process, with the
    CPU seconds the child and its processes (sitl, autopilot, the rig's ground station) used: ``cpu_s``."""
    code = f"import json; from tools.bench.loop import lockstep; print(json.dumps(lockstep({duration_s!r})))"
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env, capture_output=True, text=True,
                         timeout=duration_s * 10 + 300, check=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = json.loads(out.strip().splitlines()[-1])
    r["cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return r


def export_commit(rev: str, into: Path) -> Path:
    """``git archive`` of ``rev`` unpacked under ``into``; its source tree."""
    tree = into / rev
    tree.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def predictor_cost_us(calls: int = 2000) -> float:
    """One AUTO-cycle prediction (autopilot/guidance/predictor.py): 3.1 s ahead on 3 s of 50 Hz commands, best of 3."""
    from autopilot.coordination.faults import load_nominal_model
    from autopilot.guidance.predictor import HorizontalState, ManoeuvringPredictor

    pred = ManoeuvringPredictor.from_nominal(load_nominal_model(FRAME))
    for k in range(200):
        pred.record(0.02 * k, 40.0, 1.0 * (k % 5), 5.0 * (k % 3))
    state = HorizontalState(0.0, 0.0, 0.3, 0.5, 0.02, 0.01)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(calls):
            pred.predict(4.0, state, (0.0, 0.3))
        best = min(best, (time.perf_counter() - t0) / calls)
    return 1e6 * best


def _best(runs: list[dict]) -> dict:
    return max(runs, key=lambda r: r["realtime_factor"])


SHORT_RUN_S = 10.0      # the run whose CPU time, subtracted, leaves out start-up, settling and arming


def cpu_us_per_frame(long_runs: list[dict], short_run: dict, duration_s: float) -> float:
    """CPU us a frame of all the loop's processes: (least CPU of the long runs - the short run's) / frames."""
    return 1e6 * (min(r["cpu_s"] for r in long_runs) - short_run["cpu_s"]) / ((duration_s - SHORT_RUN_S) * 50.0)


def run(duration_s: float = 60.0, repeats: int = 2, baseline: str | None = BASELINE_COMMIT) -> dict:
    if duration_s <= SHORT_RUN_S:
        raise ValueError(f"a run must be longer than the {SHORT_RUN_S:g} s short run")
    ours, base, single = [], [], []
    with tempfile.TemporaryDirectory(prefix="auv-bench-loop-") as tmp:
        tree = export_commit(baseline, Path(tmp)) if baseline else None
        trees = [("ours", REPO)] + ([("base", tree)] if tree is not None else [])
        short = {name: tree_lockstep(t, SHORT_RUN_S) for name, t in trees}
        for _ in range(repeats):                 # alternated: both see the same load
            if tree is not None:
                base.append(tree_lockstep(tree, duration_s))
            ours.append(tree_lockstep(REPO, duration_s))
            single.append(inprocess.run(duration_s))
    loop, one = _best(ours), _best(single)
    pred_us = predictor_cost_us()
    r = {
        "sim_time_s": duration_s,
        "repeats": repeats,
        "frames_per_s": loop["frames_per_s"],
        "realtime_factor": loop["realtime_factor"],
        "realtime_factors": [x["realtime_factor"] for x in ours],
        "cycle_median_us": loop["cycle_median_us"],
        "cycle_p99_us": loop["cycle_p99_us"],
        "cpu_us_per_frame": cpu_us_per_frame(ours, short["ours"], duration_s),
        "cpu_s_runs": [x["cpu_s"] for x in ours], "cpu_s_short_run": short["ours"]["cpu_s"],
        "sitl_cpu_us_per_frame": loop["sitl_cpu_us_per_frame"],
        "autopilot_cpu_us_per_frame": loop["autopilot_cpu_us_per_frame"],
        "lockstep_timeouts": loop["lockstep_timeouts"],
        "single_process_frames_per_s": one["frames_per_s"],
        "single_process_realtime_factor": one["realtime_factor"],
        "wire_ratio": loop["frames_per_s"] / one["frames_per_s"],
        "predictor_us": pred_us,
        "predictor_share_of_cycle": pred_us / loop["cycle_median_us"],
    }
    targets = {"wire_ratio": r["wire_ratio"] >= TARGET_WIRE_RATIO,
               "cycle_median_us": r["cycle_median_us"] <= TARGET_CYCLE_MEDIAN_US,
               "cycle_p99_us": r["cycle_p99_us"] <= TARGET_CYCLE_P99_US}
    if base:
        b = _best(base)
        r.update({"baseline": baseline, "baseline_realtime_factor": b["realtime_factor"],
                  "baseline_realtime_factors": [x["realtime_factor"] for x in base],
                  "baseline_cycle_median_us": b["cycle_median_us"], "baseline_cycle_p99_us": b["cycle_p99_us"],
                  "speedup_vs_baseline": loop["realtime_factor"] / b["realtime_factor"],
                  "baseline_cpu_us_per_frame": cpu_us_per_frame(base, short["base"], duration_s),
                  "baseline_cpu_s_runs": [x["cpu_s"] for x in base],
                  "baseline_cpu_s_short_run": short["base"]["cpu_s"]})
        r["cpu_speedup_vs_baseline"] = r["baseline_cpu_us_per_frame"] / r["cpu_us_per_frame"]
        targets["speedup_vs_baseline"] = r["speedup_vs_baseline"] >= TARGET_SPEEDUP
    r["targets_met"] = targets
    errors = sum(x["task_errors"] for x in ours + single)
    r["task_errors"] = errors
    r["ok"] = errors == 0 and all(targets.values())
    return r


def realtime(duration_s: float = 600.0) -> dict:
    """Both programs on the wall clock for ``duration_s``: the autopilot's cycle start jitter and long cycles."""
    with Rig(RigOptions(duration_s=duration_s, realtime=True, params=HOLD_PARAMS,
                        autopilot_args=["--stats-json"])) as rig:
        rig.arm_when_ready()
        rig.gcs.set_mode(2)
        rig.wait_sitl(timeout_s=duration_s * 1.5 + 60)
        rig.autopilot.terminate()
        out, _ = rig.autopilot.communicate(timeout=10)
    ap = json.loads(out.strip().splitlines()[-1])
    timing = ap["timing"]
    overruns = sum(t["overruns"] for t in ap["tasks"].values())
    r = {"realtime": True, "wall_time_s": duration_s, "cycles": timing["cycles"],
         "cycle_interval_mean_us": timing["cycle_interval_mean_us"],
         "cycle_start_jitter_us": timing["cycle_start_jitter_us"],
         "cycles_over_period": timing["cycles_over_period"],
         "cycles_over_period_share": timing["cycles_over_period_share"],
         "task_budget_overruns": overruns, "slips": ap["slips"],
         "cycle_median_us": ap["cycle_median_us"], "cycle_p99_us": ap["cycle_p99_us"]}
    targets = {"cycle_start_jitter_us": r["cycle_start_jitter_us"] < TARGET_JITTER_US,
               "cycles_over_period_share": r["cycles_over_period_share"] < TARGET_OVERRUN_SHARE}
    r["targets_met"] = targets
    r["ok"] = all(targets.values())
    return r


def print_stages(r: dict, out=sys.stdout) -> None:
    us = r["us_per_frame"]
    print(f"where a frame's time goes, one process, mean of {r['frames']} ALT_HOLD frames (us per frame):",
          file=out)
    print(f"  {'stage':58s} {'reference':>10s} {'now':>8s}", file=out)
    for name in sorted(k for k in us if "[" not in k):
        ref = next((us[k] for k in us if k.startswith(name + " [")), None)
        print(f"  {name:58s} {'' if ref is None else f'{ref:10.1f}':>10s} {us[name]:8.1f}", file=out)
    total = sum(v for k, v in us.items() if "[" not in k)
    print(f"  {'sum':58s} {'':10s} {total:8.1f}", file=out)
    print(f"  one adaptive-layer run (2 Hz, in one cycle): {r['adaptive_run_us']:.0f} us", file=out)


def print_human(r: dict, out=sys.stdout) -> None:
    if "us_per_frame" in r:
        print_stages(r, out)
        return

    def mark(key: str) -> str:
        met = r.get("targets_met", {}).get(key)
        return "" if met is None else ("   met" if met else "   MISSED")

    if r.get("realtime"):
        print(f"real time, {r['wall_time_s']:.0f} s ({r['cycles']} cycles, mean interval "
              f"{r['cycle_interval_mean_us']:.0f} us):", file=out)
        print(f"  cycle start jitter  {r['cycle_start_jitter_us']:8.0f} us std   (target < {TARGET_JITTER_US:g})"
              f"{mark('cycle_start_jitter_us')}", file=out)
        print(f"  cycles over period  {r['cycles_over_period']:8d} = {100 * r['cycles_over_period_share']:.3f} %"
              f"   (target < {100 * TARGET_OVERRUN_SHARE:g} %){mark('cycles_over_period_share')}", file=out)
        print(f"  task budget overruns {r['task_budget_overruns']:7d}, slips {r['slips']}", file=out)
        print(f"  autopilot cycle     {r['cycle_median_us']:8.0f} us median, {r['cycle_p99_us']:.0f} us p99", file=out)
        return
    print(f"lockstep loop, {r['sim_time_s']:.0f} s simulated (100 Hz physics, 50 Hz control), "
          f"best of {r['repeats']}:", file=out)
    print(f"  frames/s            {r['frames_per_s']:8.0f}", file=out)
    print(f"  real-time factor    {r['realtime_factor']:8.1f}   (runs: "
          f"{', '.join(f'{x:.1f}' for x in r['realtime_factors'])})", file=out)
    if "baseline" in r:
        print(f"  baseline {r['baseline']}    {r['baseline_realtime_factor']:8.1f}   (runs: "
              f"{', '.join(f'{x:.1f}' for x in r['baseline_realtime_factors'])}; cycle "
              f"{r['baseline_cycle_median_us']:.0f} us median, {r['baseline_cycle_p99_us']:.0f} us p99)", file=out)
        print(f"  speed-up            {r['speedup_vs_baseline']:8.2f}x  (target >= {TARGET_SPEEDUP:g}x)"
              f"{mark('speedup_vs_baseline')}", file=out)
        print(f"  CPU a frame, all processes  {r['cpu_us_per_frame']:.0f} us, baseline "
              f"{r['baseline_cpu_us_per_frame']:.0f} us: {r['cpu_speedup_vs_baseline']:.2f}x less", file=out)
    print(f"  autopilot cycle     {r['cycle_median_us']:8.0f} us median (target <= {TARGET_CYCLE_MEDIAN_US:g})"
          f"{mark('cycle_median_us')}, {r['cycle_p99_us']:.0f} us p99 (target <= {TARGET_CYCLE_P99_US:g})"
          f"{mark('cycle_p99_us')}", file=out)
    print(f"  CPU per frame       sitl {r['sitl_cpu_us_per_frame']:.0f} us, autopilot "
          f"{r['autopilot_cpu_us_per_frame']:.0f} us (all processes {r['cpu_us_per_frame']:.0f} us)", file=out)
    print(f"  lockstep timeouts   {r['lockstep_timeouts']:8d}", file=out)
    print(f"  same code, one process  {r['single_process_frames_per_s']:8.0f} frames/s "
          f"({r['single_process_realtime_factor']:.1f}x real time); wire ratio two / one process = "
          f"{r['wire_ratio']:.2f} (target >= {TARGET_WIRE_RATIO:g}){mark('wire_ratio')}", file=out)
    print(f"  AUTO's predictor    {r['predictor_us']:8.0f} us a cycle, "
          f"{100 * r['predictor_share_of_cycle']:.0f} % of this (ALT_HOLD) cycle's median", file=out)


def parse_args(argv: list[str]) -> dict:
    p = argparse.ArgumentParser(prog="auv bench loop")
    p.add_argument("--json", action="store_true", help="one JSON object on the last line")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated seconds a run (default 60; --realtime: wall seconds, default 600)")
    p.add_argument("--repeats", type=int, default=2, help="runs of each loop; the best counts (default 2)")
    p.add_argument("--baseline", default=BASELINE_COMMIT, metavar="REV",
                   help=f"the commit to compare with (default {BASELINE_COMMIT}); none: skip it")
    p.add_argument("--realtime", action="store_true", help="on the wall clock: jitter and long cycles")
    p.add_argument("--stages", action="store_true", help="the per-stage table, in one process")
    a = p.parse_args(argv)
    if a.duration is not None and a.duration <= 0:
        p.error("--duration must be positive")
    if a.repeats < 1:
        p.error("--repeats must be at least 1")
    if a.realtime and a.stages:
        p.error("--realtime and --stages are different benchmarks (choose one)")
    if (a.realtime or a.stages) and ("--repeats" in argv or "--baseline" in argv):
        p.error("--repeats and --baseline apply to the lockstep comparison only")
    if a.realtime:
        return {"realtime": True, "duration_s": a.duration or 600.0}
    if a.stages:
        return {"stages": True, "duration_s": a.duration or 60.0}
    return {"duration_s": a.duration or 60.0, "repeats": a.repeats,
            "baseline": None if a.baseline.lower() == "none" else a.baseline}


def main(argv: list[str]) -> int:
    options = parse_args(argv)
    if options.pop("realtime", False):
        result = realtime(options["duration_s"])
    elif options.pop("stages", False):
        result = inprocess.stages(int(round(options["duration_s"] * 50.0)))
    else:
        result = run(**options)
    print_human(result, sys.stdout)
    if "--json" in argv:
        print(json.dumps(result))
    return 0 if result.get("ok", True) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
