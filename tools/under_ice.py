"""The under-ice scenario's judge, on ground truth only.

sitl sends, beside each HIL_STATE_QUATERNION on its monitor link, the ice over the vehicle
(NAMED_VALUE_FLOAT ``SIM_ICE_DR``, 0 in open water), the hull top's clearance below it
(``SIM_ICE_CL``, inf in open water) and the contacts so far (``SIM_ICE_N``; sitl also says each
one in a STATUSTEXT and counts them in its end-of-run figures). The judge asks: no contact; every
truth sample shallower than ``surfaced_depth_m`` has open water over it; the vehicle ends surfaced
in open water; it went ``transect_m`` from the start; every text of ``reports`` was said. Figures
beside: the lowest clearance, the deepest keel passed under, the autopilot's horizontal position
error against truth (GLOBAL_POSITION_INT - what navigation believed - never used to judge).
"""

from __future__ import annotations

import math

import numpy as np

from tools.experiments import read_named
from tools.height_hold import truth_track
from tools.tlog import tlog_messages


def _at(series, t):
    """The series' sample sent with each truth sample (the same sim millisecond)."""
    i = np.clip(np.searchsorted(series.t, t - 1e-4), 0, len(series.t) - 1)
    return series.v[i]


def ice_figures(tlog: str, surfaced_depth_m: float) -> dict:
    track = truth_track(tlog)
    named = read_named(tlog, {"SIM_ICE_DR", "SIM_ICE_CL", "SIM_ICE_N"})
    if track is None or any(n not in named for n in ("SIM_ICE_DR", "SIM_ICE_N")):
        return {"why": "no ground truth (HIL_STATE_QUATERNION and SIM_ICE_*) in the log: was sitl given --ice?"}
    t, ne, depth, to_ne = track
    draft = _at(named["SIM_ICE_DR"], t)
    surfaced = depth < surfaced_depth_m
    under = surfaced & (draft > 0.0)
    clr = named.get("SIM_ICE_CL")
    finite = clr.v[np.isfinite(clr.v)] if clr is not None else np.array([])
    out = {"contacts": int(named["SIM_ICE_N"].v.max()),
           "surfaced_under_ice_samples": int(under.sum()),
           "surfaced_samples": int(surfaced.sum()),
           "min_clearance_m": float(finite.min()) if len(finite) else math.inf,
           "deepest_keel_m": float(draft.max()),
           "transect_m": float(np.hypot(ne[:, 0], ne[:, 1]).max()),
           "final_depth_m": float(depth[-1]), "final_draft_m": float(draft[-1]),
           "final_from_start_m": float(np.hypot(*ne[-1]))}
    if under.any():
        out["first_surfaced_under_ice_s"] = float(t[under][0])
    # What navigation believed, against truth (a figure only): the autopilot's GLOBAL_POSITION_INT.
    est = [(m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7) for m in tlog_messages(tlog, "GLOBAL_POSITION_INT")
           if (m.lat or m.lon) and t[0] <= m.time_boot_ms * 1e-3 <= t[-1]]        # only where truth is known
    if est:
        e = np.array(est)
        e_ne = to_ne(e[:, 1], e[:, 2])
        i = np.clip(np.searchsorted(t, e[:, 0]), 0, len(t) - 1)
        err = np.hypot(*(e_ne - ne[i]).T)
        out["nav_error_max_m"], out["nav_error_final_m"] = float(err.max()), float(err[-1])
    return out


def judge_under_ice(sc, run: dict, tlog: str) -> dict:
    """experiment: {transect_m, surfaced_depth_m, reports: [texts], limits: {contacts}}."""
    x = sc.extra
    out = ice_figures(tlog, float(x.get("surfaced_depth_m", 1.0)))
    if "why" in out:
        return {"ok": False, "failures": [out["why"]]}
    failures = []
    if out["contacts"] > x.get("limits", {}).get("contacts", 0):
        failures.append(f"{out['contacts']} contacts with the ice")
    if out["surfaced_under_ice_samples"]:
        failures.append(f"surfaced under the ice ({out['surfaced_under_ice_samples']} truth samples, "
                        f"first at {out['first_surfaced_under_ice_s']:.1f} s)")
    if out["final_depth_m"] >= float(x.get("surfaced_depth_m", 1.0)) or out["final_draft_m"] > 0.0:
        failures.append(f"not surfaced in open water at the end (depth {out['final_depth_m']:.2f} m, "
                        f"draft over it {out['final_draft_m']:.2f} m)")
    if out["transect_m"] < float(x.get("transect_m", 0.0)):
        failures.append(f"went {out['transect_m']:.1f} m from the start, short of {x['transect_m']:g} m")
    texts = list(run.get("statustexts", []))
    missing = [r for r in x.get("reports", []) if not any(r in text for text in texts)]
    if missing:
        failures.append(f"not reported: {', '.join(missing)}")
    return {**out, "ok": not failures, "failures": failures}
