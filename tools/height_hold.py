"""The height-hold scenario's judge: height above the seabed on ground truth.

sitl sends the true height under the vehicle (NAMED_VALUE_FLOAT ``SIM_HGT_M``, sim milliseconds)
beside each HIL_STATE_QUATERNION on its monitor link; the rig's tlog holds both. The judged
window is the ``track_m`` metres of track after the first ``start_m`` (distance over the ground
from the start, from the truth's positions), so the figure is the track the issue asks for,
however long the descent or the spin-up took. Figures: RMS of (height - set height), the lowest
height, the relief of the bottom under the judged track (max - min of depth + height), the
track's length and mean speed.
"""

from __future__ import annotations

import math

import numpy as np

from sitl.geodesy import Geodesy
from tools.experiments import read_named
from tools.tlog import tlog_messages


def truth_track(tlog: str):
    """sitl's truth in the log as (time s, north-east m from the first sample (n x 2), depth m, to_ne),
    ``to_ne(lat, lon)`` the same local frame for other positions; None without truth."""
    rows = [(m.time_usec * 1e-6, m.lat * 1e-7, m.lon * 1e-7, -m.alt / 1000.0)
            for m in tlog_messages(tlog, "HIL_STATE_QUATERNION")]
    if not rows:
        return None
    a = np.array(rows)
    geo = Geodesy(a[0, 1], a[0, 2])

    def to_ne(lat, lon):
        return np.column_stack([np.radians(np.asarray(lat) - geo.origin_lat_deg) * geo.r_meridian_m,
                                np.radians(np.asarray(lon) - geo.origin_lon_deg) * geo.r_east_m])

    return a[:, 0], to_ne(a[:, 1], a[:, 2]), a[:, 3], to_ne


def height_figures(tlog: str, set_height_m: float, start_m: float, track_m: float) -> dict:
    track = truth_track(tlog)
    hgt = read_named(tlog, {"SIM_HGT_M"}).get("SIM_HGT_M")
    if track is None or hgt is None or not len(hgt.t):
        return {"why": "no ground truth (HIL_STATE_QUATERNION and SIM_HGT_M) in the log"}
    t_all, ne, depth, _ = track
    dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ne, axis=0).T))])
    window = (dist >= start_m) & (dist <= start_m + track_m)
    if not window.any() or dist[-1] < start_m + track_m:
        return {"why": f"the track is {dist[-1]:.1f} m, short of {start_m + track_m:g} m"}
    t = t_all[window]
    # the height sample sent with each truth sample (same sim millisecond)
    i = np.clip(np.searchsorted(hgt.t, t - 1e-4), 0, len(hgt.t) - 1)
    h = hgt.v[i]
    err = h - set_height_m
    bottom = depth[window] + h
    return {"height_rms_m": float(np.sqrt(np.mean(err ** 2))), "height_min_m": float(h.min()),
            "height_max_m": float(h.max()), "relief_m": float(bottom.max() - bottom.min()),
            "track_m": float(dist[window][-1] - dist[window][0]),
            "speed_m_s": float((dist[window][-1] - dist[window][0]) / max(t[-1] - t[0], 1e-9)),
            "judged_from_s": float(t[0]), "judged_to_s": float(t[-1])}


def judge_height_hold(sc, run: dict, tlog: str) -> dict:
    """experiment: {set_height_m, start_m, track_m, limits: {rms_m, min_height_m, relief_min_m}}."""
    x = sc.extra
    out = height_figures(tlog, float(x["set_height_m"]), float(x.get("start_m", 10.0)), float(x["track_m"]))
    if "why" in out:
        return {"ok": False, "failures": [out["why"]]}
    lim = x.get("limits", {})
    failures = []
    if out["height_rms_m"] > lim.get("rms_m", math.inf):
        failures.append(f"height error RMS {out['height_rms_m']:.3f} m > {lim['rms_m']} m")
    if out["height_min_m"] < lim.get("min_height_m", -math.inf):
        failures.append(f"lowest height {out['height_min_m']:.2f} m < {lim['min_height_m']} m")
    if out["relief_m"] < lim.get("relief_min_m", -math.inf):
        failures.append(f"relief under the track {out['relief_m']:.2f} m < {lim['relief_min_m']} m")
    return {**out, "ok": not failures, "failures": failures}


def judge_range_lost(sc, run: dict, tlog: str) -> dict:
    """The range taken away in flight (a SIM_DVL_DROP window in the scenario's faults):
    experiment: {lost_at_s, restored_at_s, depth_tol_m, set_height_m, settle_s}. The autopilot must say
    "Range lost: holding depth X m", hold X on truth (never deeper than X + tol) from a ping period after
    the loss to the restore, say "Range restored", and be back within tol of the set height settle_s later."""
    x = sc.extra
    lost_s, back_s, tol = float(x["lost_at_s"]), float(x["restored_at_s"]), float(x.get("depth_tol_m", 0.25))
    texts = list(run.get("statustexts", []))
    said = [t for t in texts if t.startswith("Range lost: holding depth ")]
    failures = []
    if not said:
        return {"ok": False, "failures": ["no 'Range lost' STATUSTEXT"]}
    held_m = float(said[0].split()[-2])
    if not any(t.startswith("Range restored") for t in texts):
        failures.append("no 'Range restored' STATUSTEXT")
    # from the timeout (SURFTRAK_TMO_S, 1 s by default) plus the depth loop's settling on the held depth
    window = [d for t, d, _ in run["truth"] if lost_s + 2.0 <= t <= back_s]
    if not window:
        return {"ok": False, "failures": ["no ground truth in the lost-range window"]}
    deepest = max(window)
    if deepest > held_m + tol or min(window) < held_m - tol:
        failures.append(f"depth {min(window):.2f}-{deepest:.2f} m while the range was lost, held {held_m:.2f} m")
    hgt = read_named(tlog, {"SIM_HGT_M"}).get("SIM_HGT_M")
    after = back_s + float(x.get("settle_s", 20.0))
    tail = hgt.v[hgt.t >= after] if hgt is not None else []
    if not len(tail):
        failures.append("no height after the restore")
    elif abs(float(tail.mean()) - float(x["set_height_m"])) > tol:
        failures.append(f"height {float(tail.mean()):.2f} m after the restore, set {x['set_height_m']} m")
    return {"ok": not failures, "failures": failures, "held_depth_m": held_m, "lost_depth_min_m": min(window),
            "lost_depth_max_m": deepest, "height_after_restore_m": float(tail.mean()) if len(tail) else math.nan}
