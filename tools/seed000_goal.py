"""Seed 000's goal scenario: the finned torpedo from (100, 100, 20) to (1100, 1100, 120) under LOS
guidance, a current stepping at 20 s to [4, 4, 0.5] m/s, flown by the project's PID, seed 000's
DAFNOC and its hedge-algebra controller (ORI_LAW 0, 1, 2), each judged on sitl's truth.

    auv run --scenario seed000-goal [--current N,E,D] [--json]

Seed 000 (Vinh, Phuc 2019, section 5) gives the start, the goal, the initial heading 30 deg and the
current; it gives no fin data, speed or acceptance radius (choices here: docs/EXPERIMENTS.md).
What differs, and why:
- the vehicle is launched at the surface LAUNCH_RUN_M before the start point, on the initial
  heading, not at 20 m: its navigation needs a GPS fix for its origin (the paper's EKF is given its
  start position), and a torpedo dives only with headway. Its mission's first waypoint is the
  paper's start at 20 m, reached on that heading; the LOS leg from there to the goal is judged, and
  the current steps CURRENT_STEP's 20 s after the start is reached;
- x is north, y east, z down (the paper's axes are not stated; Fossen's NED is its reference [2]).
The current is north-east, along the start-goal line: the vehicle has headway (it is pushed to the
goal at 1.5 + 5.7 m/s); its fins see only the 1.5 m/s through the water.
Figures over the judged leg, for each law: the goal reached (MISSION_ITEM_REACHED, and on truth
within GOAL_TRUE_RADIUS_M), the true closest distance, the orientation controller's heading and
pitch errors (the set-points it was given, SP_HDG and SP_PIT, against sitl's true attitude: mean
absolute and 95th percentile), the true heading against the LOS bearing to the goal (what guidance
and the current make of it), the largest heading off the leg once the step's transient is over,
and seed 000's target function (eq. 28) on the true heading error and yaw rate.

    python -m tools.seed000_goal TLOG [--out DIR]

draws the paper-style figures (track, yaw and pitch against their commands, fin deflections) from
the per-law tlogs a run with ``--tlog TLOG`` wrote.
"""

from __future__ import annotations

import bisect
import math

from pymavlink.dialects.v20 import common as mavlink

from autopilot.guidance.geo import LocalFrame
from autopilot.mathutil import wrap_pi

from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT
from .mavclient import mission_item
from .mission_run import MissionRunOptions, run_mission
from .scenarios_lawnmower import ORIGIN

VEHICLE = "torpedo-fins"
START_NED_M = (100.0, 100.0, 20.0)        # seed 000 section 5
GOAL_NED_M = (1100.0, 1100.0, 120.0)
HEADING0_DEG = 30.0
CURRENT_STEP = (20.0, (4.0, 4.0, 0.5))     # at 20 s, [u_c, v_c, w_c] in m/s
SPEED_M_S = 1.5                            # through the water; the paper gives none
GOAL_RADIUS_M = 10.0
# On truth the goal counts as reached within this 3-D distance: the acceptance radius plus what the
# navigation drifts through the current's step (its DVL loses lock in the transient) and over the
# 1.4 km it dead-reckons at 7 m/s (a 1 deg heading bias is 25 m there; docs/EXPERIMENTS.md), which no
# controller can remove.
GOAL_TRUE_RADIUS_M = 30.0
SETTLE_S = 30.0                            # after the current's step, the transient the swing figure leaves out
LAUNCH_RUN_M = 150.0                       # the dive from the surface to the start, on the initial heading
LAWS = {0: "pid", 1: "dafnoc", 2: "hedge_algebra"}
# The finned torpedo's hull is unstable in yaw and pitch (seed 002's Munk moment, (Y_vdot - X_udot) u v,
# outweighs its damping at 1.5 m/s) and its fins give 15 N m (rudders) and 21 N m (stern planes): the
# PIDs need more damping than the defaults, and AUTO's path gains (200 / 300, the Arctic AUV's) ask
# for turn rates the rudders cannot stop (a 90 deg turn spins the vehicle). docs/EXPERIMENTS.md.
# The hedge-algebra controller's rate span likewise: 3 deg/s, not 10 (more damping on both channels).
FIN_GAINS = {"HDG_KP": 80.0, "HDG_KD": 300.0, "WPNAV_HKP": 80.0, "WPNAV_HKD": 300.0, "PIT_KD": 400.0,
             "HA_DE_DEG_S": 3.0}
# Set as a user would for the torpedo: its drag as the surge feed-forward (seed 002 Table 1), the fixed
# heading PID (seed 001's adaptive heading laws are designed for a 3 s thrust delay it does not have).
# The goal is at 120 m: the depth limits (the Arctic AUV's 100 m) raised to 150 m. The thruster check
# warns only: its nominal model has no fin lift from the flow's angle, which in a 5.7 m/s current
# makes most of the yaw moment (it declared "thruster yaw +3668 %" and surfaced the vehicle).
PARAMS = {"SPD_FF_LIN": 49.0, "SPD_FF_QUAD": 16.0, "HDG_LAW": 0, "WPNAV_LAW": 1, "WPNAV_DPROF": 1,
          "MIS_MAX_DEPTH": 150.0, "FS_DEPTH_MAX": 150.0, "FS_THR_ACTION": 1,
          **FIN_GAINS,
          # LOS for a 15 m turning radius at 7 m/s over the ground (the default 2 m is the Arctic AUV's)
          "LOS_LOOKAHEAD": 100.0,
          # the 10 m radius is crossed in 3 s at 7 m/s: a torpedo cannot wait over the goal for its depth
          "WPNAV_DEPTH_TOL": 2.0}
SEAFLOOR_M = 140.0                         # the goal 20 m above the bottom (sitl's default floor is at 60 m)


def start_and_goal_ned_m() -> tuple[tuple, tuple]:
    """The paper's start and goal in sitl's frame, whose origin is the launch point."""
    h = math.radians(HEADING0_DEG)
    start = (LAUNCH_RUN_M * math.cos(h), LAUNCH_RUN_M * math.sin(h), START_NED_M[2])
    goal = tuple(s + g - p for s, g, p in zip(start, GOAL_NED_M, START_NED_M, strict=True))
    return start, (*goal[:2], GOAL_NED_M[2])


def mission(origin=ORIGIN) -> list:
    """Home at the launch point, the start at 20 m, the goal at 120 m (acceptance GOAL_RADIUS_M)."""
    frame = LocalFrame(*origin)
    items = [mission_item(0, mavlink.MAV_CMD_NAV_WAYPOINT, origin[0], origin[1], 0.0,
                          frame=mavlink.MAV_FRAME_GLOBAL, current=1),
             mission_item(1, mavlink.MAV_CMD_DO_CHANGE_SPEED, params=(0.0, SPEED_M_S, -1.0, 0.0),
                          frame=mavlink.MAV_FRAME_MISSION)]
    for n, e, d in start_and_goal_ned_m():
        lat, lon = frame.to_geo(n, e)
        items.append(mission_item(len(items), mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, -d,
                                  params=(0.0, GOAL_RADIUS_M, 0.0, 0.0)))
    return items


def target_function(errors_rad, fins, rates_rad_s, alpha1=1.0, beta1=1.0, gamma1=1.0) -> float:
    """Seed 000 eq. 28, E = 1/2 sum (alpha1 e_k^2 + beta1 delta_k^2 + gamma1 r_k^2), as a mean over the
    samples (the paper gives no weights: 1 each)."""
    n = len(errors_rad)
    return 0.5 * sum(alpha1 * e * e + beta1 * f * f + gamma1 * r * r
                     for e, f, r in zip(errors_rad, fins, rates_rad_s, strict=True)) / n if n else math.nan


def _nearest(samples: list[tuple[float, float]], t: float):
    """The value of the newest sample at or before ``t`` (samples sorted by time), or None."""
    i = bisect.bisect_right(samples, (t, math.inf)) - 1
    return samples[i][1] if i >= 0 else None


def _mae_p95_deg(errors_rad) -> tuple[float, float]:
    if not errors_rad:
        return math.nan, math.nan
    a = sorted(abs(math.degrees(e)) for e in errors_rad)
    return round(sum(a) / len(a), 2), round(a[min(len(a) - 1, int(0.95 * len(a)))], 2)


def judge(series: dict, setpoints: dict, origin=ORIGIN) -> dict:
    """Heading and pitch errors on truth over the leg from the start waypoint to the goal."""
    frame = LocalFrame(*origin)
    _, goal = start_and_goal_ned_m()
    reached = {seq: t for t, seq in series["reached"]}
    t0 = reached.get(2)
    if t0 is None:
        return {"leg_flown": False}
    t1 = reached.get(3, math.inf)
    attitude = {round(t, 3): (pitch, yaw) for t, pitch, yaw in series["attitude"]}
    hdg_sp, pit_sp = sorted(setpoints["SP_HDG"]), sorted(setpoints["SP_PIT"])
    hdg, pit, los, rates = [], [], [], []
    last = None
    truth = [s for s in series["truth"] if t0 <= s[0] <= t1]
    for t, lat, lon, _ in truth:
        pitch, yaw = attitude.get(round(t, 3), (math.nan, math.nan))
        h, p = _nearest(hdg_sp, t), _nearest(pit_sp, t)
        if h is not None:
            hdg.append(wrap_pi(math.radians(h) - yaw))
        if p is not None:
            pit.append(math.radians(p) - pitch)
        n, e = frame.to_ned(lat, lon)
        los.append(wrap_pi(math.atan2(goal[1] - e, goal[0] - n) - yaw))
        rates.append(0.0 if last is None else wrap_pi(yaw - last[1]) / max(t - last[0], 1e-3))
        last = (t, yaw)
    closest = min((math.dist((*frame.to_ned(la, lo), d), goal) for _, la, lo, d in truth), default=math.nan)
    closest_h = min((math.dist(frame.to_ned(la, lo), goal[:2]) for _, la, lo, _ in truth), default=math.nan)
    # The defect this scenario once had: the heading swinging 100-180 deg off the leg in AUTO.
    start, _ = start_and_goal_ned_m()
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    settled = t0 + CURRENT_STEP[0] + SETTLE_S
    swing = [abs(wrap_pi(yaw - bearing)) for t, (_, yaw) in attitude.items() if settled <= t <= t1]
    h_mae, h_p95 = _mae_p95_deg(hdg)
    p_mae, p_p95 = _mae_p95_deg(pit)
    los_mae, _ = _mae_p95_deg(los)
    return {
        "leg_flown": True,
        "goal_reached": 3 in reached and closest <= GOAL_TRUE_RADIUS_M,
        "goal_reported_reached": 3 in reached,
        "goal_closest_true_m": round(closest, 2),
        "goal_closest_horizontal_true_m": round(closest_h, 2),
        "heading_off_leg_max_deg": round(math.degrees(max(swing)), 1) if swing else math.nan,
        "leg_time_s": round(min(t1, series["truth"][-1][0]) - t0, 1),
        "heading_error_mae_deg": h_mae, "heading_error_p95_deg": h_p95,
        "pitch_error_mae_deg": p_mae, "pitch_error_p95_deg": p_p95,
        "heading_vs_los_mae_deg": los_mae,
        # the fin angles are not on the ground link: eq. 28's delta term is left out (beta1 = 0)
        "target_function_eq28": round(target_function(hdg, [0.0] * len(hdg), rates[:len(hdg)], beta1=0.0), 5),
    }


def set_sitl_param(gcs, name: str, value: float, timeout_s: float = 10.0) -> None:
    """PARAM_SET on sitl's monitor link, answered by its PARAM_VALUE."""
    gcs.send(gcs.mav.param_set_encode(1, SITL_COMPONENT, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32),
             component=SITL_COMPONENT)
    echo = gcs.wait_message("PARAM_VALUE", timeout_s, component=SITL_COMPONENT,
                            condition=lambda m: m.param_id == name)
    if abs(echo.param_value - value) > 1e-3 * max(1.0, abs(value)):
        raise RuntimeError(f"sitl refused {name} = {value:g}")


def current_step_after_start(current, delay_s: float, setpoints: dict | None = None):
    """The at_auto hook: sitl's current step set to ``current``, and timed ``delay_s`` after the start
    waypoint is reached (seed 000's 20 s into its run), sent when MISSION_ITEM_REACHED says so; the
    autopilot's SP_HDG and SP_PIT (time s, deg) appended to ``setpoints``."""
    def hook(rig, t_auto_s: float) -> None:
        if setpoints is not None:
            def record(m) -> None:
                if m.get_type() == "NAMED_VALUE_FLOAT" and m.name in setpoints:
                    setpoints[m.name].append((m.time_boot_ms / 1000.0, m.value))
            rig.gcs.handlers.append(record)
        for name, value in zip(("SIM_CUR_STP_N", "SIM_CUR_STP_E", "SIM_CUR_STP_D"), current, strict=True):
            set_sitl_param(rig.gcs, name, float(value))
        gcs = rig.gcs

        def at_start(m) -> None:
            if (m.get_type() == "MISSION_ITEM_REACHED" and m.seq == 2 and m.get_srcComponent() == AUTOPILOT_COMPONENT
                    and at_start in gcs.handlers):
                gcs.handlers.remove(at_start)
                t = rig.sim_time_s() + delay_s
                gcs.send(gcs.mav.param_set_encode(1, SITL_COMPONENT, b"SIM_CUR_STEP_T", t,
                                                  mavlink.MAV_PARAM_TYPE_REAL32), component=SITL_COMPONENT)
        gcs.handlers.append(at_start)
    return hook


def run_goal(seed: int = 0, current_ned_m_s=None, tlog=None, params: dict | None = None,
             perturb: str | None = None, laws=(0, 1, 2), time_limit_s: float = 600.0, law: int | None = None) -> dict:
    """Every law over the same run set-up; one summary with a row per law."""
    if law is not None:
        raise ValueError("seed000-goal flies LOS to its goal: --law (WPNAV_LAW) does not apply")
    step_t, step = CURRENT_STEP
    current = tuple(current_ned_m_s) if current_ned_m_s is not None and any(current_ned_m_s) else step
    rows = {}
    for law in laws:
        setpoints = {"SP_HDG": [], "SP_PIT": []}
        opts = MissionRunOptions(vehicle=VEHICLE, seed=seed, params={**PARAMS, "ORI_LAW": law, **(params or {})},
                                 tlog=None if tlog is None else f"{tlog}.{LAWS[law]}", keep_series=True,
                                 time_limit_s=time_limit_s, perturb=perturb, wall_timeout_s=900.0,
                                 sitl_args=("--heading", f"{HEADING0_DEG:g}", "--seafloor", f"{SEAFLOOR_M:g}"),
                                 at_auto=current_step_after_start(current, step_t, setpoints))
        summary = run_mission(mission(), opts)
        row = judge(summary.pop("series"), setpoints)
        row.update({k: summary[k] for k in ("mission_complete", "nav_error_mean_m", "wall_time_s",
                                            "lockstep_timeouts")})
        rows[LAWS[law]] = row
    ok = all(r.get("goal_reached") for r in rows.values())
    return {"scenario": "seed000-goal", "vehicle": VEHICLE, "current_after_step_ned_m_s": list(current),
            "current_step_after_auto_s": step_t, "goal_radius_m": GOAL_RADIUS_M,
            "goal_true_radius_m": GOAL_TRUE_RADIUS_M, "laws": rows,
            "paper_start_ned_m": list(START_NED_M), "paper_goal_ned_m": list(GOAL_NED_M),
            "paper_current_ned_m_s": list(step),
            "criteria": {"goal_reached": {"every_law": True, "value": ok}},
            "failed": [] if ok else ["goal_reached"], "ok": ok}


# ---------------------------------------------------------------- figures (issue 17 item 5)
FIN_CHANNELS = {"stern planes": 1, "rudders": 2}      # the frame's thruster order: propeller, stern planes, rudders
FIN_LIMIT_DEG = 30.0                                   # both fin pairs' stop (params/frames/torpedo-fins.yaml)


def read_flight(tlog) -> dict:
    """One law's flight from its tlog: truth (t, north, east, depth, pitch deg, yaw deg), the set-points
    SP_HDG / SP_PIT (t, deg), the fin commands (t, stern planes deg, rudders deg) and the start's time."""
    from sitl.dynamics import quat_to_euler

    from .tlog import tlog_messages
    frame = LocalFrame(*ORIGIN)
    out = {"truth": [], "SP_HDG": [], "SP_PIT": [], "fins": [], "reached": {}}
    t_ap = 0.0                                 # the autopilot's clock (MISSION_ITEM_REACHED has none of its own)
    for m in tlog_messages(tlog, ["HIL_STATE_QUATERNION", "NAMED_VALUE_FLOAT", "SERVO_OUTPUT_RAW",
                                  "MISSION_ITEM_REACHED"]):
        kind, comp = m.get_type(), m.get_srcComponent()
        if kind == "HIL_STATE_QUATERNION" and comp == SITL_COMPONENT:
            _, pitch, yaw = quat_to_euler(m.attitude_quaternion)
            n, e = frame.to_ned(m.lat * 1e-7, m.lon * 1e-7)
            out["truth"].append((m.time_usec * 1e-6, n, e, -m.alt / 1000.0, math.degrees(pitch), math.degrees(yaw)))
        elif comp != AUTOPILOT_COMPONENT:
            continue
        elif kind == "NAMED_VALUE_FLOAT":
            t_ap = m.time_boot_ms / 1000.0
            if m.name in ("SP_HDG", "SP_PIT"):
                out[m.name].append((t_ap, m.value))
        elif kind == "SERVO_OUTPUT_RAW":
            pwm = [getattr(m, f"servo{k + 1}_raw") for k in FIN_CHANNELS.values()]
            out["fins"].append((m.time_usec * 1e-6, *((p - 1500.0) / 400.0 * FIN_LIMIT_DEG for p in pwm)))
        elif kind == "MISSION_ITEM_REACHED":
            out["reached"].setdefault(m.seq, t_ap)
    return out


def _start_time(flight: dict) -> float:
    """When the judged leg began: the start waypoint's MISSION_ITEM_REACHED (the current steps 20 s on)."""
    return flight["reached"].get(2, flight["truth"][0][0])


def plot(tlogs: dict, out_dir) -> list:
    """docs/img/seed000-*.png from each law's tlog (``{law name: path}``): the track to the goal, pitch
    and yaw against their commands, the fin deflections; time from the start waypoint."""
    from pathlib import Path

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    flights = {law: read_flight(path) for law, path in tlogs.items()}
    start, goal = start_and_goal_ned_m()
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    paths = []
    fig, (ax, az) = plt.subplots(1, 2, figsize=(11, 5))
    ax.plot([start[1], goal[1]], [start[0], goal[0]], "k--", lw=1, label="start-goal line (LOS)")
    ax.add_patch(plt.Circle((goal[1], goal[0]), GOAL_TRUE_RADIUS_M, fill=False, color="0.5"))
    for law, f in flights.items():
        tr = np.array(f["truth"])
        t0 = _start_time(f)
        ax.plot(tr[:, 2], tr[:, 1], lw=1, label=law)
        leg = tr[tr[:, 0] >= t0]
        along = (leg[:, 1] - start[0]) * math.cos(bearing) + (leg[:, 2] - start[1]) * math.sin(bearing)
        az.plot(along, leg[:, 3], lw=1, label=law)
    ax.plot(start[1], start[0], "ko"), ax.plot(goal[1], goal[0], "k*", ms=10)
    ax.set_xlabel("east (m)"), ax.set_ylabel("north (m)"), ax.set_aspect("equal"), ax.legend(fontsize=7)
    ax.set_title("track on truth (circle: 30 m about the goal)")
    az.plot([0.0, math.dist(start[:2], goal[:2])], [start[2], goal[2]], "k--", lw=1, label="start to goal")
    az.invert_yaxis(), az.set_xlabel("along the leg from the start (m)"), az.set_ylabel("depth (m)")
    az.legend(fontsize=7), az.set_title("depth on truth")
    paths.append(out_dir / "seed000-track.png")
    fig.tight_layout(), fig.savefig(paths[-1], dpi=110), plt.close(fig)

    fig, axs = plt.subplots(2, len(flights), figsize=(4.2 * len(flights), 6), sharex=True, squeeze=False)
    for k, (law, f) in enumerate(flights.items()):
        t0 = _start_time(f)
        tr = np.array(f["truth"])
        for row, (col, sp, name) in enumerate(((5, "SP_HDG", "yaw (deg)"), (4, "SP_PIT", "pitch (deg)"))):
            a = axs[row][k]
            y = tr[:, col] % 360.0 if col == 5 else tr[:, col]
            a.plot(tr[:, 0] - t0, y, lw=0.8, label="truth")
            s = np.array(f[sp])
            if len(s):
                a.plot(s[:, 0] - t0, s[:, 1] % 360.0 if col == 5 else s[:, 1], "k--", lw=0.8, label="command")
            a.axvline(CURRENT_STEP[0], color="0.6", lw=0.6)
            a.set_ylabel(name), a.set_title(law, fontsize=9), a.legend(fontsize=7)
            if col == 5:
                a.set_ylim(0.0, 120.0)
            else:
                a.set_ylim(-40.0, 40.0)
        axs[1][k].set_xlabel("t from the start waypoint (s); line: the current's step")
        for a in axs[:, k]:
            a.set_xlim(-30.0, None)
    paths.append(out_dir / "seed000-attitude.png")
    fig.tight_layout(), fig.savefig(paths[-1], dpi=110), plt.close(fig)

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for law, f in flights.items():
        t0 = _start_time(f)
        fins = np.array(f["fins"])
        for col, (a, name) in enumerate(zip(axs, FIN_CHANNELS, strict=True), start=1):
            a.plot(fins[:, 0] - t0, fins[:, col], lw=0.6, label=law)
            a.set_ylabel(f"{name} (deg)")
    for a in axs:
        a.axvline(CURRENT_STEP[0], color="0.6", lw=0.6), a.legend(fontsize=7), a.set_ylim(-32.0, 32.0)
        a.set_xlim(-30.0, None)
    axs[1].set_xlabel("t from the start waypoint (s); line: the current's step")
    paths.append(out_dir / "seed000-fins.png")
    fig.tight_layout(), fig.savefig(paths[-1], dpi=110), plt.close(fig)
    return paths


def main(argv=None) -> int:
    """python -m tools.seed000_goal TLOG [--out DIR]: the figures from a run's per-law tlogs (TLOG.pid,
    TLOG.dafnoc, TLOG.hedge_algebra, as ``auv run --scenario seed000-goal --tlog TLOG`` writes them)."""
    import argparse
    from pathlib import Path
    p = argparse.ArgumentParser(prog="python -m tools.seed000_goal", description=main.__doc__)
    p.add_argument("tlog")
    p.add_argument("--out", default="docs/img")
    args = p.parse_args(argv)
    tlogs = {law: f"{args.tlog}.{law}" for law in LAWS.values() if Path(f"{args.tlog}.{law}").is_file()}
    if not tlogs:
        p.error(f"no {args.tlog}.<law> tlogs")
    for path in plot(tlogs, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
