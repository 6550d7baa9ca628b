"""Judges for seed 001's experiments (section 7) run as scenario files.

Each scenario under ``params/scenarios/`` (ident-*, selftune-*, predictive-*)
names one of these functions as its ``judge:``; tools.scenario calls it after
the run with the scenario, the ground truth and the run's .tlog, and merges
the figures it returns (plus ``ok`` and ``failures``) into the result. The
scenario's ``experiment:`` mapping carries the judge's own settings (the
paper's figures, tolerances, windows).

Units: the paper's control units (``U_HDG`` / ``U_DEP``), heading in deg,
depth in m, time in s (the autopilot's boot time = simulated time).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace

import numpy as np

# seed 001 section 7.1: the paper's identified models and buoyancy
PAPER = {
    "heading": {"tau_s": 3.3531, "K": 0.0286, "d": 6},
    "depth": {"tau_s": 0.4965, "K": 0.0042, "d": 0},
    "buoyancy_n": 2.7,
}
# The paper's depth loop is read in centimetres (docs/EXPERIMENTS.md): K = 0.0042 cm/s per unit.
DEPTH_K_SCALE = 100.0


def _within(value: float, target: float, rel: float) -> bool:
    return math.isfinite(value) and abs(value - target) <= rel * abs(target)


# -- the log ---------------------------------------------------------------------------------------
@dataclass
class Series:
    t: np.ndarray
    v: np.ndarray

    def at(self, t_s) -> np.ndarray:
        """Zero-order hold value at t_s (nan before the first sample)."""
        i = np.searchsorted(self.t, t_s, side="right") - 1
        out = np.where(i >= 0, self.v[np.clip(i, 0, len(self.v) - 1)], np.nan) if len(self.v) else np.full(
            np.shape(t_s), np.nan)
        return out


def read_named(path: str, names=None) -> dict[str, Series]:
    """NAMED_VALUE_FLOAT series of a tlog on the autopilot's boot time (s)."""
    from pymavlink import mavutil
    if not mavutil.mavlink20():
        os.environ["MAVLINK20"] = "1"
        mavutil.set_dialect(mavutil.current_dialect)
    mlog = mavutil.mavlink_connection(path, dialect="common")
    rows: dict[str, list] = {}
    try:
        while True:
            m = mlog.recv_match(type=["NAMED_VALUE_FLOAT"])
            if m is None:
                break
            name = m.name.decode() if isinstance(m.name, bytes) else m.name
            name = name.rstrip("\x00")
            if names is None or name in names:
                rows.setdefault(name, []).append((m.time_boot_ms / 1000.0, m.value))
    finally:
        mlog.close()
    out = {}
    for name, r in rows.items():
        a = np.array(r, dtype=float)
        order = np.argsort(a[:, 0], kind="stable")
        out[name] = Series(a[order, 0], a[order, 1])
    return out


def truth_arrays(truth) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t_s, depth_m, heading_deg unwrapped) from the rig's ground truth."""
    a = np.array(truth, dtype=float).reshape(-1, 3)
    return a[:, 0], a[:, 1], np.degrees(np.unwrap(a[:, 2]))


# -- section 7.1: identification -------------------------------------------------------------------
def _cu_force_n(sc) -> float:
    from autopilot.adaptive.layer import PARAMS as CU
    return float(sc.params.get("CU_FORCE_N", next(p.default for p in CU if p.name == "CU_FORCE_N")))


def identify_window(tlog: str, loop: str, after_s: float, before_s: float = math.inf, sample_s: float = 0.5,
                    g_units: float | None = None):
    """tools.ident on the part of the log in [after_s, before_s] (the excited, closed-loop part).

    ``g_units``: the depth loop's residual buoyancy g measured elsewhere (a hold); the input is then
    u_f = u + g (seed 001 eq. 55) and ident's own stationary-stretch estimate is not used."""
    from autopilot.adaptive.models import DEG_PER_RAD
    from tools.ident import identify_arrays, read_tlog, resample

    s = read_tlog(tlog)
    (tm, y, r), (tu, u) = (s.heading, s.u_hdg) if loop == "heading" else (s.depth, s.u_dep)
    t, ys, rs, us = resample(tm, y, r, tu, u, sample_s, angular=(loop == "heading"))
    keep = (t >= after_s) & (t <= before_s)
    t, ys, rs, us = t[keep], ys[keep], rs[keep], us[keep]
    if loop == "heading":
        ys, rs = ys * DEG_PER_RAD, rs * DEG_PER_RAD
    if loop == "depth" and g_units is not None:
        # ident's heading path is the plain one (no buoyancy step); the record is depth's
        rep = identify_arrays(t, ys, rs, us + g_units, loop="heading", sample_s=sample_s)
        rep.loop = "depth"
        rep.notes.insert(0, f"input u_f = u + g with g = {g_units:.4g} units from the hold (seed 001 eq. 55)")
        return rep
    return identify_arrays(t, ys, rs, us, loop=loop, sample_s=sample_s)


def judge_ident(sc, run: dict, tlog: str) -> dict:
    """Seed 001 section 7.1: identified tau, K, d of the loop(s) within ``rel`` of the paper's,
    and for depth the residual buoyancy from the mean depth-hold control (section 7.1.2)."""
    from tools.ident import format_report

    x = sc.extra
    rel = float(x.get("rel", 0.15))
    out: dict = {"figures_text": [], "failures": []}
    for loop in x.get("loops", ["heading"]):
        g_units = None
        if loop == "depth" and "hold_s" in x:
            # seed 001 7.1.2: "the average value of the output data of the control quantity
            # in the stability section" (Fig. 12), here a designated hold
            u = read_named(tlog, {"U_DEP"}).get("U_DEP")
            a, b = (float(v) for v in x["hold_s"])
            k = (u.t >= a) & (u.t <= b) if u is not None else np.zeros(0, bool)
            if not np.any(k):
                out["residual_buoyancy_n"] = math.nan
                out["failures"].append(f"no U_DEP samples in the hold [{a:g}, {b:g}] s")
            else:
                u_hold = float(np.mean(u.v[k]))
                bn = u_hold * _cu_force_n(sc)
                out["residual_buoyancy_n"], out["residual_buoyancy_units"] = bn, u_hold
                g_units = -u_hold
                out["figures_text"].append(f"residual buoyancy: mean control U = {u_hold:.4g} units over "
                                           f"[{a:g}, {b:g}] s = {bn:.4g} N (paper U = 55.062, 2.7 N)")
                if not _within(bn, PAPER["buoyancy_n"], rel):
                    out["failures"].append(f"residual buoyancy {bn:.4g} N, not within {rel:.0%} of 2.7 N")
        rep = identify_window(tlog, loop, float(x.get("after_s", 0.0)), float(x.get("before_s", math.inf)),
                              g_units=g_units)
        paper = PAPER[loop]
        # Depth K in the paper's units: cm/s per control unit (docs/EXPERIMENTS.md); ident works in m.
        ks = DEPTH_K_SCALE if loop == "depth" else 1.0
        if ks != 1.0:
            rep.scans = {m: replace(sc_, fits=tuple(replace(f, K=f.K * ks) for f in sc_.fits))
                         for m, sc_ in rep.scans.items()}
            rep.chosen = replace(rep.chosen, K=rep.chosen.K * ks)
        method = x.get("method")         # the pass figure's estimator; default ident's choice
        c = rep.scans[method].best if method else rep.chosen
        out[f"{loop}_tau_s"], out[f"{loop}_k"], out[f"{loop}_delay_steps"] = c.tau_s, c.K, c.delay_steps
        out[f"{loop}_method"] = c.method
        ra, ang, oe = rep.scans["rate_arx"].best, rep.scans["angle_arx"].best, rep.scans["output_error"].best
        out[f"{loop}_output_error"] = {"tau_s": oe.tau_s, "K": oe.K, "d": oe.delay_steps}
        out[f"{loop}_rate_arx"] = {"tau_s": ra.tau_s, "K": ra.K, "d": ra.delay_steps}
        out[f"{loop}_angle_arx"] = {"tau_s": ang.tau_s, "K": ang.K, "d": ang.delay_steps,
                                    "coeffs": dict(ang.coeffs)}
        out["figures_text"].append(
            f"{loop}: {c.method} d = {c.delay_steps}, tau = {c.tau_s:.4g} s, K = {c.K:.4g} "
            f"(paper d = {paper['d']}, tau = {paper['tau_s']}, K = {paper['K']}); rate ARX d = {ra.delay_steps}, "
            f"tau = {ra.tau_s:.4g}, K = {ra.K:.4g}; output error d = {oe.delay_steps}, tau = {oe.tau_s:.4g}, "
            f"K = {oe.K:.4g}; paper's angle ARX d = {ang.delay_steps}, tau = {ang.tau_s:.4g}, "
            f"K = {ang.K:.4g}")
        if x.get("print_tables", True):
            out["figures_text"] += format_report(rep).splitlines()
        if c.delay_steps != paper["d"]:
            out["failures"].append(f"{loop} delay d = {c.delay_steps}, paper {paper['d']}")
        for key, name in (("tau_s", "tau"), ("K", "K")):
            v = getattr(c, key)
            if not _within(v, paper[key], rel):
                out["failures"].append(f"{loop} {name} = {v:.4g}, not within {rel:.0%} of {paper[key]}")
        if loop == "depth" and "hold_s" not in x:
            if rep.buoyancy is None:
                out["residual_buoyancy_n"] = math.nan
                out["failures"].append("no stationary depth hold: no residual buoyancy")
            else:
                b = rep.buoyancy.u_hold * _cu_force_n(sc)
                out["residual_buoyancy_n"] = b
                out["residual_buoyancy_units"] = rep.buoyancy.u_hold
                out["figures_text"].append(f"residual buoyancy: mean hold control U = {rep.buoyancy.u_hold:.4g} "
                                           f"units = {b:.4g} N (paper U = 55.062, 2.7 N)")
                if not _within(b, PAPER["buoyancy_n"], rel):
                    out["failures"].append(f"residual buoyancy {b:.4g} N, not within {rel:.0%} of 2.7 N")
    out["ok"] = not out["failures"]
    return out


def rejudge(scenario: str, tlog: str, run: dict | None = None) -> dict:
    """Judge a recorded run again (``python -m tools.experiments SCENARIO TLOG``): no simulation."""
    import importlib

    from tools.scenario import load_scenario, resolve

    sc = load_scenario(resolve(scenario))
    module, _, fn = sc.judge.rpartition(".")
    return getattr(importlib.import_module(module), fn)(sc, run or {}, tlog)


if __name__ == "__main__":
    import json
    import sys

    res = rejudge(sys.argv[1], sys.argv[2])
    for line in res.pop("figures_text", []):
        print(line)
    print(json.dumps(res, default=str))
