"""The fault campaign: are faults diagnosed, how fast, do they clear, and are there false alarms?

- ``params/scenarios/fault-campaign.yaml``: sitl's SIM_* faults on a schedule while the vehicle
  holds depth, judged by ``judge_fault_campaign`` (simulated time, from the run's tlog);
- ``link_faults``: the faults the bench itself causes, on the wall clock, in a rig of their own:
  the ground station stops its heartbeat (GroundStation.heartbeat), then sitl stops answering
  (SIGSTOP);
- ``no_fault_dive``: a long dive with no fault and the default actions: any alarm is a false one.

A fault counts as detected when the autopilot announces exactly its label: its STATUSTEXT is
``Failsafe: <label> (<action>)``, or ``Failsafe: <label> <detail> (<action>)`` for the faults
whose text carries a detail (the thruster's axis and residual). A prefix is not enough: the gyro's
label "IMU" must not be matched by "IMU spike".

    python -m tools.bench.faults [--json] [--seed N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from tools.gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT

CAMPAIGN = "fault-campaign"
DEFAULT_LIMIT_S = 1.0          # the longest detection latency a fault may take unless its entry says otherwise
SETTLE_S = 3.0                 # before this, the start-up's own notices are not false alarms
AFTERMATH_S = 3.0              # after a fault ends: its clearing (FS_CLEAR_S, 2 s) and a margin
DETECT_AFTER_END_S = 3.0       # a detection may come this long after the fault ended (a short spike)


# -- the autopilot's failsafe texts ----------------------------------------------------
def announces(text: str, label: str, detail: bool = False) -> bool:
    """Whether ``text`` is the onset STATUSTEXT of the fault labelled ``label`` (exact, see above)."""
    if not text.startswith("Failsafe: "):
        return False
    rest = text[len("Failsafe: "):]
    if rest.endswith(")") and " (" in rest:
        rest = rest[:rest.rindex(" (")]                  # the action: "(warn)", "(cut thrust)"
    return rest == label or (detail and rest.startswith(label + " "))


def clears(text: str, label: str) -> bool:
    return text == f"Cleared: {label}"


# -- judging the scheduled faults ------------------------------------------------------
def fault_windows(expect: list[dict], schedule: list[dict]) -> list[tuple[float, float, dict]]:
    """[(onset_s, end_s, expectation)] in time order: each fault's two schedule entries."""
    out = []
    for e in expect:
        times = sorted(float(c["time_s"]) for c in schedule if c["param"] == e["param"])
        if len(times) != 2:
            raise ValueError(f"fault {e['name']!r}: {e['param']} needs two schedule entries (on, off), "
                             f"has {len(times)}")
        out.append((times[0], times[1], e))
    return sorted(out, key=lambda w: w[0])


def fault_rows(windows, texts: list[tuple[float, str]], health: list[tuple[float, int]]) -> list[dict]:
    """One row per scheduled fault from the autopilot's STATUSTEXTs and SYS_STATUS health, both
    (sim time s, value): detected, latency, cleared, false alarms since the previous one."""
    rows = []
    for i, (t, end, e) in enumerate(windows):
        label, detail = e["label"], bool(e.get("detail", False))
        onset = [ts for ts, text in texts
                 if t - 0.02 <= ts <= end + DETECT_AFTER_END_S and announces(text, label, detail)]
        quiet_from = max(windows[i - 1][1] + AFTERMATH_S, SETTLE_S) if i else SETTLE_S
        false_alarm = [text for ts, text in texts if quiet_from <= ts < t - 0.02 and text.startswith("Failsafe:")]
        cleared = [ts for ts, text in texts if ts > end and clears(text, label)]
        row = {"name": e["name"], "time_s": t, "params": [e["param"]], "label": label, "clock": "sim",
               "detected": bool(onset), "latency_s": (onset[0] - t) if onset else None, "cleared": bool(cleared),
               "clear_after_s": (cleared[0] - end) if cleared else None, "false_alarms_before": false_alarm,
               "limit_s": float(e.get("limit_s", DEFAULT_LIMIT_S))}
        if e.get("health"):
            bit = getattr(mavlink, f"MAV_SYS_STATUS_SENSOR_{e['health']}")
            row["health_bit_cleared"] = any(t <= ts <= end and not h & bit for ts, h in health)
        rows.append(row)
    return rows


def row_failures(rows: list[dict]) -> list[str]:
    """Every way a fault row falls short: the checks of the bench and of its test alike."""
    out = []
    for r in rows:
        if not r["detected"]:
            out.append(f"{r['name']}: not detected ({r['label']!r})")
        elif r["latency_s"] > r["limit_s"]:
            out.append(f"{r['name']}: detected after {r['latency_s']:.2f} s > {r['limit_s']:g} s")
        if not r["cleared"]:
            out.append(f"{r['name']}: not cleared")
        if r["false_alarms_before"]:
            out.append(f"{r['name']}: false alarms before it: {r['false_alarms_before']}")
        if not r.get("health_bit_cleared", True):
            out.append(f"{r['name']}: its SYS_STATUS health bit stayed set")
    return out


def summary(rows: list[dict]) -> dict:
    detected = [r for r in rows if r["detected"]]
    return {"faults": rows, "faults_injected": len(rows), "faults_detected": len(detected),
            "max_detection_latency_s": max((r["latency_s"] for r in detected), default=0.0),
            "latency_by_fault_s": {r["name"]: (round(r["latency_s"], 3) if r["latency_s"] is not None else None)
                                   for r in rows}}


def read_campaign_log(tlog: str) -> tuple[list, list, int]:
    """From a run's tlog: the autopilot's STATUSTEXTs and SYS_STATUS health bits, each stamped with
    the simulated time of the last ground truth before it, and how many of the schedule's changes
    sitl announced."""
    from tools.tlog import tlog_messages

    t_s, texts, health, notices = 0.0, [], [], 0
    for m in tlog_messages(tlog, ["HIL_STATE_QUATERNION", "STATUSTEXT", "SYS_STATUS"]):
        comp, kind = m.get_srcComponent(), m.get_type()
        if comp == SITL_COMPONENT and kind == "HIL_STATE_QUATERNION":
            t_s = m.time_usec * 1e-6
        elif comp == AUTOPILOT_COMPONENT and kind == "STATUSTEXT":
            texts.append((t_s, m.text))
        elif comp == AUTOPILOT_COMPONENT and kind == "SYS_STATUS":
            health.append((t_s, m.onboard_control_sensors_health))
        elif kind == "STATUSTEXT" and "(fault schedule)" in m.text:
            notices += 1
    return texts, health, notices


def judge_fault_campaign(sc, run: dict, tlog: str) -> dict:
    """The scenario's judge: a row per expected fault, the depth hold and limit from ground truth."""
    x = sc.extra
    if not isinstance(sc.faults, list):
        raise ValueError(f"{sc.path}: the fault campaign needs an inline faults: schedule")
    windows = fault_windows(x["expect"], sc.faults)
    texts, health, notices = read_campaign_log(tlog)
    rows = fault_rows(windows, texts, health)
    step_at = next((a.at_s for a in sc.actions if a.kind == "param" and "DH_DEPTH_M" in a.value), sc.duration_s)
    truth = run["truth"]
    hold_m, limit_m = float(x["hold_depth_m"]), float(sc.params["FS_DEPTH_MAX"])
    out = summary(rows)
    out.update({
        "max_depth_error_with_faults_m": max((abs(d - hold_m) for t, d, _ in truth if SETTLE_S <= t < step_at),
                                             default=math.nan),
        "max_depth_m": max((d for _, d, _ in truth), default=math.nan), "depth_limit_m": limit_m,
        "statustexts": [f"{ts:.2f} {text}" for ts, text in texts],
        "sitl_param_changes": notices, "schedule_changes": len(sc.faults),
    })
    out["failures"] = campaign_failures(out, float(x["max_depth_error_m"]))
    out["ok"] = not out["failures"]
    return out


def campaign_failures(result: dict, max_depth_error_m: float) -> list[str]:
    out = row_failures(result["faults"])
    if result["sitl_param_changes"] != result["schedule_changes"]:
        out.append(f"sitl announced {result['sitl_param_changes']} of the schedule's "
                   f"{result['schedule_changes']} changes")
    if not result["max_depth_error_with_faults_m"] <= max_depth_error_m:
        out.append(f"depth error {result['max_depth_error_with_faults_m']:.3f} m > {max_depth_error_m:g} m")
    if not result["max_depth_m"] <= result["depth_limit_m"]:
        out.append(f"deeper than the limit: {result['max_depth_m']:.2f} m > {result['depth_limit_m']:g} m")
    return out


# -- faults the bench causes -------------------------------------------------------------
def _wait_for(gcs, texts: list, n0: int, match, timeout_s: float):
    """The wall time of the first STATUSTEXT since index ``n0`` that ``match``es, or None."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        hit = next((w for w, text in texts[n0:] if match(text)), None)
        if hit is not None:
            return hit
        gcs.poll(0.01)
    return None


def link_faults(seed: int = 0, gcs_timeout_s: float = 5.0, stall_s: float = 1.5) -> list[dict]:
    """The ground station stops its heartbeat; then sitl stops answering (SIGSTOP for ``stall_s``).
    Latency: GCS, from the moment the last heartbeat was FS_GCS_TIMEOUT old; sim link, from the stop.
    Both wall seconds (in lockstep the simulated time stands still while sitl is stopped)."""
    from tools.harness import Rig, RigOptions
    from tools.scenario import load_scenario, resolve

    params = dict(load_scenario(resolve(CAMPAIGN)).params, FS_GCS_TIMEOUT=gcs_timeout_s)
    rig = Rig(RigOptions(seed=seed, params=params, sitl_args=["--depth", "5.0", "--heading", "90"]))
    texts: list[tuple[float, str]] = []            # (wall, text)
    rig.gcs.handlers.append(lambda m: texts.append((time.monotonic(), m.text))
                            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == AUTOPILOT_COMPONENT
                            else None)
    rows = []
    with rig:
        gcs = rig.gcs
        rig.arm_when_ready(timeout_s=60)
        gcs.set_mode(2)
        rig.run_until(5.0, wall_timeout_s=120)
        # -- GCS heartbeat lost
        gcs.heartbeat = False
        last_beat = gcs.last_heartbeat_s
        n0 = len(texts)
        onset = _wait_for(gcs, texts, n0, lambda t: announces(t, "GCS lost"), gcs_timeout_s + 5.0)
        gcs.heartbeat = True
        cleared = onset is not None and _wait_for(gcs, texts, n0, lambda t: clears(t, "GCS lost"), 10.0) is not None
        rows.append({"name": "GCS heartbeat lost", "label": "GCS lost", "clock": "wall", "detected": onset is not None,
                     "latency_s": (onset - last_beat - gcs_timeout_s) if onset is not None else None,
                     "since_last_heartbeat_s": (onset - last_beat) if onset is not None else None,
                     "cleared": bool(cleared), "false_alarms_before": [], "limit_s": DEFAULT_LIMIT_S})
        # -- sim link lost: sitl stops answering
        n0 = len(texts)
        os.kill(rig.sitl.pid, signal.SIGSTOP)
        stopped = time.monotonic()
        try:
            while time.monotonic() - stopped < stall_s:
                gcs.poll(0.01)
        finally:
            os.kill(rig.sitl.pid, signal.SIGCONT)
        onset = next((w for w, text in texts[n0:] if text == "Sim link lost"), None)
        restored = _wait_for(gcs, texts, n0, lambda t: t == "Sim link restored", 10.0) is not None
        rows.append({"name": "sim link lost", "label": "Sim link lost", "clock": "wall", "detected": onset is not None,
                     "latency_s": (onset - stopped) if onset is not None else None, "cleared": restored,
                     "false_alarms_before": [], "limit_s": DEFAULT_LIMIT_S})
        rig.run_until(rig.sim_time_s() + 2.0, wall_timeout_s=60)
    return rows


def fault_detection(seed: int = 0, link: bool = True, gcs_timeout_s: float = 5.0) -> dict:
    """The scheduled campaign, then (``link``) the link faults; rows, figures and ``failures``."""
    from tools.scenario import run_scenario

    run = run_scenario(CAMPAIGN, seed=seed)
    if "faults" not in run:                         # the run failed before its judge could look
        raise RuntimeError(f"{CAMPAIGN}: {run['failures']}")
    rows = run["faults"] + (link_faults(seed, gcs_timeout_s) if link else [])
    out = {k: run[k] for k in ("max_depth_error_with_faults_m", "max_depth_m", "depth_limit_m", "statustexts",
                               "sitl_param_changes", "schedule_changes")}
    out.update(summary(rows), lockstep_timeouts=run["lockstep_timeouts"])
    out["failures"] = run["failures"] + row_failures(rows[len(run["faults"]):])
    return out


def no_fault_dive(duration_s: float = 900.0, seed: int = 1) -> dict:
    """A long dive with no fault injected and the default failsafe actions: any alarm is a false one."""
    from tools.harness import Rig, RigOptions

    rig = Rig(RigOptions(seed=seed, duration_s=duration_s, params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0}))
    with rig:
        rig.arm_when_ready(timeout_s=60)
        rig.gcs.set_mode(2)
        rig.run_until(duration_s, wall_timeout_s=900)
        hb = rig.gcs.get("HEARTBEAT")
    alarms = [t for t in rig.gcs.statustexts if t.startswith(("Failsafe", "Thrust cut", "Sim link lost"))]
    return {"sim_time_s": rig.sim_time_s(), "false_alarms": alarms,
            "armed_at_end": bool(hb and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
            "mode_at_end": hb.custom_mode if hb else None}


def print_faults(result: dict, out=sys.stdout) -> None:
    for f in result["faults"]:
        lat = f"detected after {f['latency_s']:.2f} s ({f['clock']})" if f["latency_s"] is not None else "NOT detected"
        rec = "cleared" if f["cleared"] else "not cleared"
        print(f"  {f['name']} ({f['label']}): {lat}, {rec}", file=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.bench.faults", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    result = fault_detection(seed=args.seed)
    print(f"faults: injected {result['faults_injected']}, detected {result['faults_detected']}", file=sys.stdout)
    print_faults(result)
    for f in result["failures"]:
        print(f"  failure: {f}")
    if args.json:
        print(json.dumps(result))
    return 0 if not result["failures"] else 1


if __name__ == "__main__":
    sys.exit(main())
