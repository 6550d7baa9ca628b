"""auv run --mission FILE: fly a mission end to end in lockstep, judged from ground truth.

Starts sitl and the autopilot (tools.harness.Rig, free loopback ports),
waits for the navigation and its origin (the autopilot sets the origin from
the first surface GPS fix and says "Origin set from GPS") and then
``surface_wait_s`` (20 s) of surface fixes, uploads the
mission over MAVLink, arms, switches to AUTO and runs until the mission
completes (STATUSTEXT "Mission complete", or the last MISSION_ITEM_REACHED)
or the simulated time limit. Cross-track and depth errors come from sitl's
ground truth (HIL_STATE_QUATERNION on its monitor output), never from the
autopilot's own estimate.

``run_mission(items, ...) -> dict`` is the function the CLI and the
scenarios (tools/scenarios_lawnmower.py) call.
"""

from __future__ import annotations

import bisect
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from autopilot.guidance.geo import LocalFrame
from autopilot.guidance.laws import track
from autopilot.mission.items import NAV_COMMANDS
from sitl.dynamics import quat_to_euler

from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT
from .harness import Rig, RigOptions
from .mavclient import MODES, NoVehicle, Refused, load_mission_file
from .simtime import START_HELD, SimClock

REACHED_MARGIN_M = 0.5       # true distance allowed beyond the acceptance radius at MISSION_ITEM_REACHED
HOME_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)


@dataclass
class MissionRunOptions:
    vehicle: str = "arctic"
    seed: int = 0
    params: dict = field(default_factory=dict)          # autopilot --param overrides
    current_ned_m_s: tuple = (0.0, 0.0, 0.0)           # sitl --current, where sitl has it
    time_limit_s: float | None = None                  # simulated; None: from the path length and speed
    wall_timeout_s: float = 600.0
    tlog: str | Path | None = None
    criteria: dict = field(default_factory=dict)       # figure -> max, e.g. {"cross_track_mae_m": 0.5}
    survey_from: int = 0                               # judge tracking from the N-th waypoint reached (0: first)
    surface_wait_s: float = 20.0                      # simulated s of surface GPS after the origin, before the dive
    keep_series: bool = False                          # add the raw truth and events to the summary ("series")
    perturb: str | None = None                         # sitl --perturb SEED[:SCALE]: a drawn plant
    frame: str | None = None                           # the autopilot's description (default: the vehicle's frame)
    sitl_args: tuple = ()                              # more sitl options (e.g. a longer lockstep --timeout)
    at_auto: object = None                             # called (rig, t_auto_s) in AUTO while the clock is held


def sitl_has_current_option() -> bool:
    """sitl's --current N,E,D (the sitl branch's sea model); main's sitl has a calm sea only."""
    from sitl.cli import build_parser
    return any("--current" in a.option_strings for a in build_parser()._actions)


def is_home(item) -> bool:
    return item.seq == 0 and item.command == mavlink.MAV_CMD_NAV_WAYPOINT and item.frame in HOME_FRAMES


def nav_waypoints(items) -> list:
    """The NAV items that fly to a position, in list order (the home entry left out)."""
    return [it for it in items if it.command in NAV_COMMANDS and not is_home(it)
            and it.command in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_TIME)]


def _path_length_m(frame: LocalFrame, wps) -> float:
    pts = [(0.0, 0.0)] + [frame.to_ned(w.x, w.y) for w in wps]
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))


def _rms(xs) -> float:
    return math.sqrt(sum(x * x for x in xs) / len(xs)) if xs else float("nan")


def tracking_figures(truth, reached, wps, frame: LocalFrame, survey_from: int = 0, linear_depth: bool = True) -> dict:
    """Cross-track and depth errors along the legs between reached waypoints.

    ``truth``: (t_s, lat_deg, lon_deg, depth_m); ``reached``: (t_s, seq) in
    arrival order; ``wps``: the flown waypoints. The leg from waypoint k to
    k+1 is judged between the times they were reached, against the straight
    line between them (what the guidance laws follow) and the depth profile
    between their depths.
    """
    by_seq = {w.seq: w for w in wps}
    times = [(t, by_seq[s]) for t, s in reached if s in by_seq]
    xte, dz, legs = [], [], []
    for (t0, a), (t1, b) in list(zip(times, times[1:], strict=False))[survey_from:]:
        pa, pb = frame.to_ned(a.x, a.y), frame.to_ned(b.x, b.y)
        leg = []
        for t, lat, lon, depth in truth:
            if t0 <= t < t1:
                tr = track(pa, pb, frame.to_ned(lat, lon))
                leg.append(abs(tr.cross_m))
                xte.append(abs(tr.cross_m))
                f = min(max(tr.along_m / tr.length_m, 0.0), 1.0) if tr.length_m > 0 and linear_depth else 1.0
                dz.append(depth - (-a.z + f * (-b.z + a.z)))
        legs.append(round(sum(leg) / len(leg), 3) if leg else None)
    return {
        "cross_track_mae_legs_m": legs,
        "cross_track_mae_m": sum(xte) / len(xte) if xte else float("nan"),
        "cross_track_max_m": max(xte) if xte else float("nan"),
        "depth_rms_m": _rms(dz),
        "depth_max_err_m": max(map(abs, dz)) if dz else float("nan"),
        "samples": len(xte),
    }


def run_mission(items, options: MissionRunOptions | None = None, progress=None) -> dict:
    """Fly ``items`` (MISSION_ITEM-like, float degrees; mavwp's or tools.mavclient.mission_item's)."""
    o = options or MissionRunOptions()
    items = list(items)
    wps = nav_waypoints(items)
    sitl_args = []
    current_applied = False
    if any(o.current_ned_m_s):
        if sitl_has_current_option():
            sitl_args += ["--current", ",".join(f"{c:g}" for c in o.current_ned_m_s)]
            current_applied = True
        else:
            print("auv run: this sitl has no --current option (calm sea); running without the current",
                  file=sys.stderr)
    if o.perturb is not None:
        sitl_args += ["--perturb", o.perturb]
    sitl_args += list(o.sitl_args)
    truth: list[tuple[float, float, float, float]] = []
    attitude: list[tuple[float, float, float]] = []      # (t_s, pitch_rad, yaw_rad) on truth, for keep_series
    reached: list[tuple[float, int]] = []
    texts: list[str] = []
    finished = []
    nav: list[tuple] = []             # (t_s, nav lat, nav lon): the estimate, against truth afterwards

    # The autopilot's messages are timed by its own clock (time_boot_ms: simulated time in lockstep),
    # never by the last truth sample heard: sitl's truth and the autopilot's telemetry for one frame
    # race on the way to the ground station, and pairing by arrival made repeated runs differ.
    ap_time_s = [0.0]

    def record(msg):
        t = msg.get_type()
        comp = msg.get_srcComponent()
        if t == "HIL_STATE_QUATERNION" and comp == SITL_COMPONENT:
            truth.append((msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7, -msg.alt / 1000.0))
            if o.keep_series:
                _, pitch, yaw = quat_to_euler(msg.attitude_quaternion)
                attitude.append((msg.time_usec * 1e-6, float(pitch), float(yaw)))
            return
        if comp != AUTOPILOT_COMPONENT:
            return
        if hasattr(msg, "time_boot_ms"):
            ap_time_s[0] = msg.time_boot_ms * 1e-3
        if t == "GLOBAL_POSITION_INT":
            nav.append((ap_time_s[0], msg.lat * 1e-7, msg.lon * 1e-7))
        elif t == "MISSION_ITEM_REACHED":
            reached.append((ap_time_s[0], msg.seq))
        elif t == "STATUSTEXT":
            texts.append(msg.text)
            if msg.text.startswith("Mission complete"):
                finished.append(ap_time_s[0])

    rig = Rig(RigOptions(vehicle=o.vehicle, frame=o.frame, seed=o.seed, params=dict(o.params),
                         sitl_args=sitl_args + START_HELD,
                         tlog=o.tlog))
    rig.gcs.handlers.append(record)
    clock = SimClock(rig)                 # every step of the set-up on simulated time (tools/simtime.py)
    wall0 = time.monotonic()
    speed = float(o.params.get("WPNAV_SPEED", 1.0))
    for it in items:
        if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED and it.param2 > 0:
            speed = it.param2
            break
    try:
        rig.start()
        # Generous: on a loaded machine the two processes take many seconds to import and start.
        client = rig.gcs.client(timeout_s=60.0)
        client.wait_heartbeat(60.0)
        # The origin comes from the first surface GPS fix once the navigation has initialised.
        t_hold = clock.hold_at(0.0)
        while not (truth and any(t.startswith("Origin set") for t in texts)):
            if t_hold > 120.0:
                raise TimeoutError("no navigation origin after 120 s simulated")
            t_hold = clock.hold_at(t_hold + 1.0)
        frame = LocalFrame(truth[0][1], truth[0][2])
        # The origin is one fix; let the filter average the surface fixes before the dive takes GPS away.
        t_hold = clock.hold_at(t_hold + o.surface_wait_s)
        client.mission_upload(items)
        while True:
            try:
                client.arm()
                break
            except Refused:
                if clock.held_s - t_hold > 60.0:
                    raise
                clock.hold_at(clock.held_s + 0.5)
        client.set_mode(MODES["AUTO"])
        t_auto = clock.held_s
        if o.at_auto is not None:
            o.at_auto(rig, t_auto)
        clock.release()
        limit = o.time_limit_s
        if limit is None:
            limit = 1.6 * _path_length_m(frame, wps) / max(speed, 0.05) + 120.0
        last = t_auto
        while not finished and rig.sim_time_s() - t_auto < limit:
            if time.monotonic() - wall0 > o.wall_timeout_s:
                raise TimeoutError(f"wall-clock limit {o.wall_timeout_s:g} s reached")
            if rig.sitl.poll() is not None or rig.autopilot.poll() is not None:
                raise RuntimeError("a process exited during the run:\n" + rig.stderr())
            rig.gcs.poll(0.05)
            if progress is not None and rig.sim_time_s() - last >= 1.0:
                progress(rig.sim_time_s() - last)
                last = rig.sim_time_s()
        t_end = rig.sim_time_s()
    finally:
        rig.stop()
    stats = {}
    if rig.sitl is not None and rig.sitl.stdout is not None:
        for line in reversed(rig.sitl.stdout.read().strip().splitlines()):
            try:
                stats = json.loads(line)
                break
            except ValueError:
                continue
    wall = time.monotonic() - wall0
    expected = [w.seq for w in wps]
    got = [s for _, s in reached]
    in_order = got[:len(expected)] == expected[:len(got)] and len(got) == len(set(got))
    figures = tracking_figures(truth, reached, wps, frame, o.survey_from,
                               linear_depth=int(o.params.get("WPNAV_DPROF", 1)) == 1)
    complete = bool(finished) or (bool(got) and got[-1] == expected[-1])
    # The navigation's horizontal error (autopilot estimate against truth) over the judged legs: the
    # part of the cross-track error that no guidance law can remove.
    t_first = reached[o.survey_from][0] if len(reached) > o.survey_from else math.inf
    t_last = reached[-1][0] if reached else -math.inf
    truth_t = [row[0] for row in truth]

    def truth_at(t_s):
        # the last truth sample at or before t_s (truth comes at 10 Hz, the autopilot's stamps on frames)
        return truth[max(bisect.bisect_right(truth_t, t_s + 1e-6) - 1, 0)]

    def nav_error_m(t_s, lat, lon):
        return math.dist(frame.to_ned(lat, lon), frame.to_ned(*truth_at(t_s)[1:3]))

    nav_err = [nav_error_m(*row) for row in nav if t_first <= row[0] <= t_last]
    at_auto = [nav_error_m(*row) for row in nav if row[0] >= t_auto][:1]
    reached_truth = [(seq, *truth_at(t)[1:3]) for t, seq in reached] if truth else []
    # "Reached" on truth: the true horizontal distance at MISSION_ITEM_REACHED within the item's
    # acceptance radius (param2, else WPNAV_RADIUS) + 0.5 m; the autopilot's word alone is not enough.
    radius_default = float(o.params.get("WPNAV_RADIUS", 2.0))
    by_seq = {w.seq: w for w in wps}
    true_dist = {seq: math.dist(frame.to_ned(lat, lon), frame.to_ned(by_seq[seq].x, by_seq[seq].y))
                 for seq, lat, lon in reached_truth if seq in by_seq}
    too_far = {seq: round(d, 3) for seq, d in true_dist.items()
               if not d <= (by_seq[seq].param2 if by_seq[seq].param2 > 0 else radius_default) + REACHED_MARGIN_M}
    summary = {
        "waypoints_total": len(expected),
        "reached_true_distance_m": {str(k): round(v, 3) for k, v in true_dist.items()},
        "reached_too_far": too_far,
        "waypoints_reached": len(set(got) & set(expected)),
        "reached_seq": got,
        "reached_in_order": in_order,
        "mission_complete": complete,
        "mission_time_s": (finished[0] if finished else t_end) - t_auto,
        **figures,
        "nav_error_mean_m": sum(nav_err) / len(nav_err) if nav_err else float("nan"),
        "nav_error_at_auto_m": at_auto[0] if at_auto else float("nan"),
        "current_ned_m_s": list(o.current_ned_m_s) if current_applied else [0.0, 0.0, 0.0],
        "current_applied": current_applied,
        "sim_time_s": t_end,
        "wall_time_s": wall,
        "realtime_factor": t_end / wall if wall > 0 else float("nan"),
        "lockstep_timeouts": stats.get("lockstep_timeouts", -1),
        "tlog": str(o.tlog) if o.tlog else None,
    }
    verdicts = {"waypoints": summary["waypoints_reached"] == len(expected) and in_order and complete,
                "reached_on_truth": not too_far and len(true_dist) == len(set(got) & set(expected))}
    for figure, limit_value in o.criteria.items():
        value = summary.get(figure, float("nan"))
        verdicts[figure] = bool(math.isfinite(value) and value <= limit_value)
    summary["criteria"] = {k: {"max": v, "value": summary.get(k)} for k, v in o.criteria.items()}
    summary["failed"] = [k for k, v in verdicts.items() if not v]
    summary["ok"] = all(verdicts.values())
    if o.keep_series:
        summary["series"] = {"truth": truth, "attitude": attitude, "reached": reached, "statustexts": texts}
    return summary


def print_summary(summary: dict, out=sys.stdout) -> None:
    if "waypoints_total" not in summary:          # a scenario of its own figures (seed003-table1)
        print(json.dumps(summary, indent=1), file=out)
        return
    verdict = "PASS" if summary["ok"] else "FAIL (" + ", ".join(summary["failed"]) + ")"
    print(f"{verdict}: {summary['waypoints_reached']}/{summary['waypoints_total']} waypoints "
          f"{'in order' if summary['reached_in_order'] else 'OUT OF ORDER'}, "
          f"{'complete' if summary['mission_complete'] else 'not complete'} after {summary['mission_time_s']:.0f} s; "
          f"cross-track MAE {summary['cross_track_mae_m']:.3f} m (max {summary['cross_track_max_m']:.2f}), "
          f"depth RMS {summary['depth_rms_m']:.3f} m (max {summary['depth_max_err_m']:.2f}); "
          f"{summary['sim_time_s']:.0f} s simulated in {summary['wall_time_s']:.1f} s "
          f"({summary['realtime_factor']:.0f}x)" + (f"; log {summary['tlog']}" if summary.get("tlog") else ""),
          file=out)


# ----------------------------------------------------------------------------- CLI hooks
def add_arguments(p) -> None:
    """`auv run` flags for missions and named scenarios (tools/run.py calls this)."""
    p.add_argument("--mission", default=None, metavar="FILE", help="fly this QGC WPL 110 mission in AUTO")
    p.add_argument("--time-limit", type=float, default=None,
                   help="simulated seconds allowed for the mission (default: from the path length)")
    p.add_argument("--law", type=int, choices=(0, 1), default=None, help="WPNAV_LAW: 0 L1, 1 LOS")
    p.add_argument("--current", default=None, metavar="N,E,D", help="sea current (m/s), where sitl has it")


def builtin_scenarios() -> set[str]:
    """Scenario names run by code here (tools/scenarios_lawnmower.py) rather than by a YAML file."""
    from .scenarios_lawnmower import SCENARIOS
    return set(SCENARIOS)


def run_perturb_text(args) -> str | None:
    """sitl's --perturb SEED:SCALE for `auv run --perturb [SCALE]`: the plant draw follows the run's --seed."""
    scale = getattr(args, "perturb", None)
    return None if scale is None else f"{args.seed}:{scale:g}"


def main(args) -> int:
    """`auv run --mission FILE` or `auv run --scenario lawnmower` (parsed by tools/run.py)."""
    from .scenarios_lawnmower import SCENARIOS

    current = tuple(float(c) for c in args.current.split(",")) if getattr(args, "current", None) else None
    bar = None
    try:
        if getattr(args, "scenario", None):
            runner = SCENARIOS.get(args.scenario)
            if runner is None:
                print(f"auv run: unknown scenario {args.scenario!r}; built in: {' '.join(sorted(SCENARIOS))}",
                      file=sys.stderr)
                return 2
            kwargs = {"seed": args.seed, "tlog": args.tlog, "perturb": run_perturb_text(args)}
            if getattr(args, "param", None):
                from .campaign.cli import parse_params
                kwargs["params"] = parse_params(args.param)
            if args.law is not None:
                kwargs["law"] = args.law
            if current is not None:
                kwargs["current_ned_m_s"] = current
            summary = runner(**kwargs)
        else:
            items = load_mission_file(args.mission)
            params = {} if args.law is None else {"WPNAV_LAW": args.law}
            opts = MissionRunOptions(vehicle=args.vehicle, seed=args.seed, params=params, tlog=args.tlog,
                                     perturb=run_perturb_text(args),
                                     time_limit_s=args.time_limit, current_ned_m_s=current or (0.0, 0.0, 0.0))
            if not args.json and sys.stderr.isatty():
                from tqdm import tqdm
                bar = tqdm(unit="sim s", desc="mission", file=sys.stderr)
            summary = run_mission(items, opts, progress=bar.update if bar else None)
    except (NoVehicle, Refused, RuntimeError, TimeoutError, OSError, ValueError) as exc:
        print(f"auv run: {exc}", file=sys.stderr)
        return 2
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    return 0 if summary["ok"] else 1
