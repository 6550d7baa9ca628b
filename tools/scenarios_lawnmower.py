"""The lawnmower survey scenario: 10 waypoints at 10 m depth, Arctic AUV at 1 knot,
0.3 m/s current across the lanes, flown in AUTO after an upload over MAVLink.

Lanes run north-south, so a current to the east is a cross current on every
survey lane. The mission is what a ground station would send (and what
`auv mission upload` sends from a QGC WPL file):

    seq 0   home (NAV_WAYPOINT, MAV_FRAME_GLOBAL: stored, never flown)
    seq 1   DO_CHANGE_SPEED 0.514 m/s (1 knot)
    seq 2   waypoint 1: start of lane 1, reached on the way down to 10 m
    ...     waypoints 2-10 along 5 lanes joined by short cross legs

Pass: every MISSION_ITEM_REACHED in order, cross-track mean absolute error
<= 0.5 m and depth RMS <= 0.1 m over the survey (waypoint 1 to 10), from
sitl's ground truth.

    auv run --scenario lawnmower [--law 0|1] [--current N,E,D] [--json]
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from autopilot.guidance.geo import LocalFrame

from .mavclient import mission_item
from .mission_run import MissionRunOptions, run_mission

KNOT_M_S = 0.514
ORIGIN = (63.44, 10.40)            # sitl's start position (sitl/environment.py)
CRITERIA = {"cross_track_mae_m": 0.5, "depth_rms_m": 0.1}


def lawnmower_waypoints_ne(lanes: int = 5, lane_m: float = 25.0, spacing_m: float = 8.0,
                           start_n_m: float = 20.0) -> list[tuple[float, float]]:
    """2 * lanes waypoints (north, east): lanes north-south, stepping east by ``spacing_m``."""
    pts = []
    for k in range(lanes):
        a, b = (start_n_m, start_n_m + lane_m) if k % 2 == 0 else (start_n_m + lane_m, start_n_m)
        pts += [(a, k * spacing_m), (b, k * spacing_m)]
    return pts


def lawnmower_mission(depth_m: float = 10.0, speed_m_s: float = KNOT_M_S, origin=ORIGIN,
                      accept_radius_m: float = 0.0, **layout) -> list:
    """The mission as MISSION_ITEMs (float degrees), home first; acceptance radius 0 means WPNAV_RADIUS."""
    frame = LocalFrame(*origin)
    items = [mission_item(0, mavlink.MAV_CMD_NAV_WAYPOINT, origin[0], origin[1], 0.0,
                          frame=mavlink.MAV_FRAME_GLOBAL, current=1),
             mission_item(1, mavlink.MAV_CMD_DO_CHANGE_SPEED, params=(0.0, speed_m_s, -1.0, 0.0),
                          frame=mavlink.MAV_FRAME_MISSION)]
    for n, e in lawnmower_waypoints_ne(**layout):
        lat, lon = frame.to_geo(n, e)
        items.append(mission_item(len(items), mavlink.MAV_CMD_NAV_WAYPOINT, lat, lon, -depth_m,
                                  params=(0.0, accept_radius_m, 0.0, 0.0)))
    return items


def run_lawnmower(law: int = 1, current_ned_m_s=(0.0, 0.3, 0.0), seed: int = 0, tlog=None,
                  params: dict | None = None, depth_m: float = 10.0, speed_m_s: float = KNOT_M_S,
                  time_limit_s: float | None = None, progress=None, perturb: str | None = None,
                  frame: str | None = None, sitl_args: tuple = (),
                  **layout) -> dict:
    """Fly the survey with WPNAV_LAW ``law``; the summary of tools.mission_run.run_mission plus the set-up.

    The default law is LOS (1): on seed 0 it meets the criteria in the current
    (0.32 m), where L1 (0) does not (1.16 m); docs/CLIENTS.md has the figures.
    """
    p = {"WPNAV_LAW": law, **(params or {})}
    opts = MissionRunOptions(seed=seed, params=p, current_ned_m_s=tuple(current_ned_m_s), tlog=tlog,
                             time_limit_s=time_limit_s, criteria=dict(CRITERIA), perturb=perturb,
                             frame=frame, sitl_args=tuple(sitl_args))
    summary = run_mission(lawnmower_mission(depth_m, speed_m_s, **layout), opts, progress=progress)
    summary.update({"scenario": "lawnmower", "law": {0: "L1", 1: "LOS"}[law], "depth_target_m": depth_m,
                    "speed_m_s": speed_m_s, "current_requested_ned_m_s": list(current_ned_m_s)})
    return summary


def _seed003_table1(**kwargs) -> dict:
    # the ship's scenario (issue 18), beside the AUV's
    from .ship_hil import run_table1
    return run_table1(**kwargs)


def _seed000_goal(**kwargs) -> dict:
    # seed 000's finned torpedo (issue 17)
    from .seed000_goal import run_goal
    return run_goal(**kwargs)


def _seed002_trajectory(current_ned_m_s=None, law=None, **kwargs) -> dict:
    # the torpedo's scenario (issue 17): seed 002's law, without its RBF term, and the fixed-time comparison
    if current_ned_m_s is not None and any(current_ned_m_s):
        raise ValueError("seed002-trajectory has seed 002's disturbance, not a current: --current does not apply")
    if law is not None:
        raise ValueError("seed002-trajectory flies its three laws side by side: --law does not apply")
    from .seed002_hil import run_scenario
    return run_scenario(**kwargs)


SCENARIOS = {"lawnmower": run_lawnmower, "seed003-table1": _seed003_table1,
             "seed002-trajectory": _seed002_trajectory, "seed000-goal": _seed000_goal}
