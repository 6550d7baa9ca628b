"""``auv bench robustness``: every robustness bench in one run, one ``ok``.

One module a bench (docs/ROBUSTNESS.md):

- tools/bench/fuzz.py: both of the autopilot's ports fuzzed while it holds depth;
- tools/bench/loss.py: depth hold through loss on both links;
- tools/bench/signing.py: unsigned commands refused when signing is on;
- tools/bench/faults.py: the fault campaign (params/scenarios/fault-campaign.yaml), the link
  faults, a long dive without false alarms;
- tools/bench/flood.py: floods at both ports, lockstep and real time.

``ok`` is every check each bench's own test makes (their ``*_failures`` functions), listed
in ``failures`` when one misses.

    python -m tools.bench.robustness [--json] [--frames N] [--seed N]     or     auv bench robustness [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

from tools.bench.faults import fault_detection, no_fault_dive, print_faults
from tools.bench.flood import figures, flood_campaign
from tools.bench.flood import print_campaign as print_floods
from tools.bench.fuzz import BENCH_FRAMES_PER_PORT, fuzz_campaign
from tools.bench.loss import loss_failures, loss_survival
from tools.bench.signing import signing_failures, unsigned_refusal


def run(frames_per_port: int = BENCH_FRAMES_PER_PORT, loss_rates=(0.1, 0.2, 0.3), seed: int = 0,
        duration_s: float | None = None) -> dict:
    camp = fuzz_campaign(frames_per_port, seed, max_wall_s=max(60.0, frames_per_port / 500.0))
    loss = loss_survival(loss_rates, hold_s=duration_s or 45.0, seed=seed)
    sig = unsigned_refusal()
    faults = fault_detection(seed=seed)
    quiet = no_fault_dive(seed=seed + 1)
    floods = {"lockstep": flood_campaign(seed=seed), "realtime": flood_campaign(realtime=True, seed=seed)}
    flood = figures(floods["lockstep"], floods["realtime"])
    failures = ([f"fuzz: {f}" for f in camp["failures"]] + [f"faults: {f}" for f in faults["failures"]]
                + [f"no-fault dive: false alarm {a!r}" for a in quiet["false_alarms"]]
                + [f"signing: {f}" for f in signing_failures(sig)] + [f"loss: {f}" for f in loss_failures(loss)]
                + ([] if flood["flood_ok"] else ["flood: a target missed (see the flood figures)"]))
    return {
        "fuzz_frames": camp["fuzz_frames"],
        "fuzz_frames_gcs": camp["fuzz"]["gcs"]["sent"],
        "fuzz_frames_sim": camp["fuzz"]["sim"]["sent"],
        "fuzz_rate_frames_s": camp["fuzz_frames"] / max(1e-9, sum(r["wall_s"] for r in camp["fuzz"].values())),
        "crashes": camp["crashes"],
        "task_errors": camp["task_errors"],
        "gcs_bad_packets": camp["gcs_bad_packets"],
        "sim_bad_packets": camp["sim_bad_packets"],
        "sim_refused_frames": camp["refused_frames"],
        "state_unchanged": bool(camp["mode_after"] == camp["mode_before"]
                                and camp["armed_after"] == camp["armed_before"]
                                and camp["params_after"] == camp["params_before"]
                                and camp["mission_count_after"] == camp["mission_count_before"]),
        "max_depth_error_during_fuzz_m": camp["max_depth_error_during_fuzz_m"],
        "faults_injected": faults["faults_injected"],
        "faults_detected": faults["faults_detected"],
        "max_detection_latency_s": faults["max_detection_latency_s"],
        "faults_note": "sitl SIM_* fault schedule, failsafe actions set to warn; detected = the autopilot's "
                       "'Failsafe: <fault>' STATUSTEXT, latency in simulated time (0.02 s resolution); GCS heartbeat "
                       "and sim link cut by the bench, latency in wall time (GCS: past FS_GCS_TIMEOUT)",
        "latency_by_fault_s": faults["latency_by_fault_s"],
        "faults": faults["faults"],
        "max_depth_m_with_faults": faults["max_depth_m"],
        "depth_limit_m": faults["depth_limit_m"],
        "no_fault_dive_s": quiet["sim_time_s"],
        "no_fault_false_alarms": quiet["false_alarms"],
        "max_depth_error_with_faults_m": faults["max_depth_error_with_faults_m"],
        "loss_rates_survived": [r["loss"] for r in loss if r.get("ok")],
        "loss": loss,
        "unsigned_refused": sig["unsigned_refused"],
        "unsigned_acked": sig["unsigned_acked"],
        **flood,
        "floods": floods,
        "failures": failures,
        "ok": not failures,
    }


def print_human(result: dict, out=sys.stdout) -> None:
    print(f"fuzz: {result['fuzz_frames']} frames (gcs {result['fuzz_frames_gcs']}, sim {result['fuzz_frames_sim']}) "
          f"at {result['fuzz_rate_frames_s']:.0f} frames/s; crashes {result['crashes']}, task errors "
          f"{result['task_errors']}; dropped and counted: gcs {result['gcs_bad_packets']}, sim "
          f"{result['sim_bad_packets']}; mode/armed unchanged: {result['state_unchanged']}; worst depth error "
          f"while fuzzed {result['max_depth_error_during_fuzz_m']:.3f} m", file=out)
    print(f"faults: injected {result['faults_injected']}, detected {result['faults_detected']}, max detection "
          f"latency {result['max_detection_latency_s']:.2f} s; worst depth error with faults "
          f"{result['max_depth_error_with_faults_m']:.3f} m ({result['faults_note']})", file=out)
    print_faults(result, out)
    print(f"no-fault dive of {result['no_fault_dive_s']:.0f} s: {len(result['no_fault_false_alarms'])} false alarms",
          file=out)
    for r in result["loss"]:
        extra = r.get("error") or (f"depth error {r['depth_error_max_m']:.3f} m, {r['lockstep_timeouts']} "
                                   f"lockstep timeouts, mode ack {r['mode_ack']}")
        print(f"loss {r['loss']:.0%} each way on both links: {'survived' if r.get('ok') else 'FAILED'} ({extra})",
              file=out)
    print(f"signing: {result['unsigned_refused']} unsigned refused, {result['unsigned_acked']} answered", file=out)
    for clock in ("lockstep", "realtime"):
        print_floods(result["floods"][clock], out)
    for f in result["failures"]:
        print(f"failure: {f}", file=out)
    print("PASS" if result["ok"] else "FAIL", file=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.bench.robustness", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--frames", type=int, default=BENCH_FRAMES_PER_PORT, help="fuzz datagrams per port")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    result = run(frames_per_port=args.frames, seed=args.seed)
    print_human(result, sys.stdout)
    if args.json:
        print(json.dumps(result))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
