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
from pathlib import Path

import numpy as np

from tools.tlog import tlog_messages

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
    rows: dict[str, list] = {}
    for m in tlog_messages(path, "NAMED_VALUE_FLOAT"):
        name = m.name.decode() if isinstance(m.name, bytes) else m.name
        name = name.rstrip("\x00")
        if names is None or name in names:
            rows.setdefault(name, []).append((m.time_boot_ms / 1000.0, m.value))
    out = {}
    for name, r in rows.items():
        a = np.array(r, dtype=float)
        order = np.argsort(a[:, 0], kind="stable")
        out[name] = Series(a[order, 0], a[order, 1])
    return out


def truth_from_tlog(path: str) -> list[tuple[float, float, float]]:
    """sitl's ground truth (HIL_STATE_QUATERNION on the monitor link) as the rig records it."""
    from tools.harness import quat_yaw_rad
    return [(m.time_usec * 1e-6, -m.alt / 1000.0, quat_yaw_rad(m.attitude_quaternion))
            for m in tlog_messages(path, "HIL_STATE_QUATERNION")]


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


_DRAW = ("mass", "Iz", "MA_w", "MA_r", "DL_w", "DL_r", "delay_s", "buoy_res",
         "thr1_gain", "thr2_gain", "thr3_gain", "thr4_gain", "thr5_gain", "thr6_gain")


def plant_reference(sc, tlog: str | None, sample_s: float = 0.5) -> dict:
    """The loops' tau, K, d and the residual buoyancy the plant itself implies, analytically.

    Heading: rate / u = K / (tau s + 1) e^(-d T s) with tau = (I_z - N_rdot) / -N_r, K = CU_MOMENT_NM
    g / -N_r in deg/s per unit, d = dead time / T; depth (cm): tau = (m - Z_wdot) / -Z_w + the
    thrusters' lag (the first-order model with the lag-plus-pole plant's DC gain and low-frequency
    group delay, sampled at T: docs/EXPERIMENTS.md), K = CU_FORCE_N
    g / -Z_w x 100. g: the mean thrust gain of the thrusters on that axis (1 without --perturb). The
    coefficients are sitl's: the plant drawn by --perturb (its NAMED_VALUE_FLOAT in the tlog), else
    the scenario's vehicle file. The judge may read the plant; the autopilot never does.
    """
    from autopilot.adaptive.layer import PARAMS as CU
    from sitl.vehicle import load_vehicle

    drawn = {k: float(v.v[-1]) for k, v in (read_named(tlog, set(_DRAW)) if tlog else {}).items() if len(v.v)}
    veh = load_vehicle(sc.vehicle)
    delays = [t.delay_s for t in veh.thrusters if t.delay_s > 0]
    lag = float(np.mean([t.time_constant_s for t in veh.thrusters]))
    base = {"mass": veh.mass_kg, "Iz": veh.inertia_kg_m2[2], "MA_w": veh.added_mass[2], "MA_r": veh.added_mass[5],
            "DL_w": veh.linear_damping[2], "DL_r": veh.linear_damping[5], "delay_s": max(delays, default=0.0),
            "buoy_res": veh.buoyancy_n - veh.weight_n}
    v = {**base, **{k: drawn[k] for k in base if k in drawn}}
    gains = [drawn.get(f"thr{i + 1}_gain", 1.0) for i in range(len(veh.thrusters))]
    col = veh.thrust_matrix()
    yaw_gain = float(np.mean([g for g, c in zip(gains, col[5], strict=False) if abs(c) > 1e-9] or [1.0]))
    heave_gain = float(np.mean([g for g, c in zip(gains, col[2], strict=False) if abs(c) > 1e-9] or [1.0]))
    cu = {p.name: float(sc.params.get(p.name, p.default)) for p in CU if p.name in ("CU_FORCE_N", "CU_MOMENT_NM")}
    v = {k: float(x) for k, x in v.items()}
    return {
        "heading": {"tau_s": (v["Iz"] + v["MA_r"]) / v["DL_r"],
                    "K": cu["CU_MOMENT_NM"] * yaw_gain / v["DL_r"] * math.degrees(1.0),
                    "d": round(v["delay_s"] / sample_s)},
        "depth": {"tau_s": (v["mass"] + v["MA_w"]) / v["DL_w"] + lag,
                  "K": cu["CU_FORCE_N"] * heave_gain / v["DL_w"] * DEPTH_K_SCALE, "d": 0},
        "buoyancy_n": v["buoy_res"],
        "source": "perturb draw" if drawn else str(sc.vehicle),
    }


def ident_reference(sc) -> str:
    """What identification is judged against: ``experiment.reference`` if the file says, else the
    paper's identified models (seed 001) on the nominal plant and the plant's own analytic values
    on a drawn one (--perturb: the paper's numbers are not that plant's, docs/EXPERIMENTS.md)."""
    reference = sc.extra.get("reference", "plant" if sc.perturb else "paper")
    if reference not in ("paper", "plant"):
        raise ValueError(f"experiment.reference {reference!r} is neither paper nor plant")
    return reference


def judge_ident(sc, run: dict, tlog: str) -> dict:
    """Seed 001 section 7.1: identified tau, K, d of the loop(s) within ``rel`` of the paper's,
    and for depth the residual buoyancy from the mean depth-hold control (section 7.1.2)."""
    from tools.ident import format_report

    x = sc.extra
    rel = float(x.get("rel", 0.15))
    out: dict = {"figures_text": [], "failures": []}
    reference = ident_reference(sc)
    expected = PAPER if reference == "paper" else plant_reference(sc, tlog)
    out["reference"] = {k: expected[k] for k in ("heading", "depth", "buoyancy_n")}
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
                if not _within(bn, expected["buoyancy_n"], rel):
                    out["failures"].append(f"residual buoyancy {bn:.4g} N, not within {rel:.0%} of "
                                           f"{expected['buoyancy_n']:.4g} N")
        rep = identify_window(tlog, loop, float(x.get("after_s", 0.0)), float(x.get("before_s", math.inf)),
                              g_units=g_units)
        paper = expected[loop]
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
            f"({reference} d = {paper['d']}, tau = {paper['tau_s']:.4g}, K = {paper['K']:.4g}); "
            f"rate ARX d = {ra.delay_steps}, "
            f"tau = {ra.tau_s:.4g}, K = {ra.K:.4g}; output error d = {oe.delay_steps}, tau = {oe.tau_s:.4g}, "
            f"K = {oe.K:.4g}; paper's angle ARX d = {ang.delay_steps}, tau = {ang.tau_s:.4g}, "
            f"K = {ang.K:.4g}")
        if x.get("print_tables", True):
            out["figures_text"] += format_report(rep).splitlines()
        if c.delay_steps != paper["d"]:
            out["failures"].append(f"{loop} delay d = {c.delay_steps}, {reference} {paper['d']}")
        for key, name in (("tau_s", "tau"), ("K", "K")):
            v = getattr(c, key)
            if not _within(v, paper[key], rel):
                out["failures"].append(f"{loop} {name} = {v:.4g}, not within {rel:.0%} of the {reference}'s "
                                       f"{paper[key]:.4g}")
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
                if not _within(b, expected["buoyancy_n"], rel):
                    out["failures"].append(f"residual buoyancy {b:.4g} N, not within {rel:.0%} of "
                                           f"{expected['buoyancy_n']:.4g} N")
    out["ok"] = not out["failures"]
    return out


def rejudge(scenario: str, tlog: str, run: dict | None = None) -> dict:
    """Judge a recorded run again (``python -m tools.experiments SCENARIO TLOG``): no simulation."""
    import importlib

    from tools.scenario import load_scenario, resolve

    sc = load_scenario(resolve(scenario))
    module, _, fn = sc.judge.rpartition(".")
    return getattr(importlib.import_module(module), fn)(sc, run or {"truth": truth_from_tlog(tlog)}, tlog)


if __name__ == "__main__":
    import json
    import sys

    res = rejudge(sys.argv[1], sys.argv[2])
    for line in res.pop("figures_text", []):
        print(line)
    print(json.dumps(res, default=str))


# -- shared: set-point schedule, steps, servo saturation ---------------------------------------------
def heading_schedule(sc, initial_deg: float | None = None) -> list[tuple[float, float]]:
    """(time_s, target_deg) of DH_HEADING_DEG: the start value, then every param action."""
    out = [(0.0, float(sc.params.get("DH_HEADING_DEG", sc.initial_heading_deg if initial_deg is None
                                     else initial_deg)))]
    for a in sc.actions:
        if a.kind == "param" and "DH_HEADING_DEG" in a.value:
            out.append((a.at_s, float(a.value["DH_HEADING_DEG"])))
    return out


def _wrap(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def read_servo(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, commands in [-1, 1], one column per output) from SERVO_OUTPUT_RAW (1500 + 400 c)."""
    rows = []
    for m in tlog_messages(path, "SERVO_OUTPUT_RAW"):
        raw = [getattr(m, f"servo{i}_raw") for i in range(1, 9)]
        # 0 = an output with no thruster behind it
        rows.append([m.time_usec * 1e-6] + [(r - 1500) / 400.0 if r else 0.0 for r in raw])
    a = np.array(rows, dtype=float).reshape(-1, 9)
    return a[:, 0], a[:, 1:]


@dataclass
class StepFigures:
    start_s: float
    end_s: float
    from_deg: float
    to_deg: float
    step_deg: float              # signed, the short way
    overshoot_pct: float
    settling_s: float            # 2 % band, from the step; inf if it never stays inside
    steady_error_deg: float      # mean |error| over the last ``steady_s`` of the window
    iae_deg_s: float
    effort: float                # integral |u| dt (control unit s)
    peak_u: float
    saturated: bool

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in self.__dict__.items()}


def step_figures(t, hdg_deg, schedule, u: Series | None = None, servo=None, steady_s: float = 10.0,
                 band: float = 0.02) -> list[StepFigures]:
    """Overshoot, 2 % settling, steady-state error, IAE and effort of every set-point step."""
    t = np.asarray(t)
    out = []
    for i in range(1, len(schedule)):
        t0, target = schedule[i]
        prev = schedule[i - 1][1]
        t1 = schedule[i + 1][0] if i + 1 < len(schedule) else t[-1]
        k = (t >= t0) & (t <= t1)
        if k.sum() < 3:
            continue
        tt = t[k]
        step = float(_wrap(target - prev))
        err = _wrap(target - hdg_deg[k])                    # signed, short way
        # progress along the step direction: overshoot = how far past the target, in % of the step
        past = -err * np.sign(step)
        overshoot = max(0.0, float(past.max())) / abs(step) * 100.0 if step else 0.0
        inside = np.abs(err) <= band * abs(step)
        outside = np.nonzero(~inside)[0]
        if not inside[-1]:
            settle = math.inf
        else:
            settle = float(tt[outside[-1] + 1] - t0) if len(outside) else 0.0
        ks = tt >= t1 - steady_s
        steady = float(np.mean(np.abs(err[ks])))
        iae = float(np.trapezoid(np.abs(err), tt))
        effort = peak = math.nan
        if u is not None and len(u.t):
            ku = (u.t >= t0) & (u.t <= t1)
            if ku.sum() > 1:
                effort = float(np.trapezoid(np.abs(u.v[ku]), u.t[ku]))
                peak = float(np.max(np.abs(u.v[ku])))
        sat = False
        if servo is not None and len(servo[0]):
            kk = (servo[0] >= t0) & (servo[0] <= t1)
            sat = bool(np.any(np.abs(servo[1][kk]) >= 0.999))
        out.append(StepFigures(t0, t1, prev, target, step, overshoot, settle, steady, iae, effort, peak, sat))
    return out


# -- section 7.2: self-tuning with fallback (Fig. 17) -------------------------------------------------
def law_switches(law: Series | None, after_s: float = 0.0) -> tuple[int, int, list]:
    """Counts of switches to the fixed law (LAW_H -> 0) and to an adaptive law (0 -> >= 1), with times."""
    if law is None or len(law.v) < 2:
        return 0, 0, []
    to_fixed = to_adaptive = 0
    events = []
    for k in range(1, len(law.v)):
        if law.t[k] < after_s:
            continue
        a, b = law.v[k - 1], law.v[k]
        if a >= 1 and b == 0:
            to_fixed += 1
            events.append((float(law.t[k]), "fixed"))
        elif a == 0 and b >= 1:
            to_adaptive += 1
            events.append((float(law.t[k]), "adaptive"))
    return to_fixed, to_adaptive, events


def judge_selftune(sc, run: dict, tlog: str) -> dict:
    """Fig. 17: fixed PID while the identification is invalid, self-tuning after it converges; a
    disturbance that spoils the identification sends it back to the fixed PID, and it returns.
    Pass: a switch to fixed after having been adaptive, a switch back after it, final |error| < max."""
    x = sc.extra
    named = read_named(tlog, {"LAW_H", "IDH_VAL", "IDH_K", "IDH_TAU", "IDH_D", "U_HDG"})
    law = named.get("LAW_H")
    to_fixed, to_adaptive, events = law_switches(law)
    t, _, hdg = truth_arrays(run["truth"])
    sched = heading_schedule(sc)
    final_target = sched[-1][1]
    final_s = float(x.get("final_s", 10.0))
    k = t >= t[-1] - final_s
    truth_err = float(np.max(np.abs(_wrap(final_target - hdg[k]))))
    # The pass figure is the true heading error (sitl's HIL_STATE_QUATERNION); the vehicle's own
    # (ATTITUDE.yaw, the paper's Fig. 17 is its compass) is printed beside it and decides nothing.
    from tools.ident import read_tlog
    tm, yaw, _ = read_tlog(tlog).heading
    km = tm >= tm[-1] - final_s
    measured_err = float(np.max(np.abs(_wrap(final_target - np.degrees(yaw[km])))))
    first_adaptive = next((e for e in events if e[1] == "adaptive"), None)
    fell_back = first_adaptive is not None and any(e[1] == "fixed" and e[0] > first_adaptive[0] for e in events)
    last_fixed = max((e[0] for e in events if e[1] == "fixed"), default=None)
    returned = last_fixed is not None and any(e[1] == "adaptive" and e[0] > last_fixed for e in events)
    out = {"switches_to_fixed": to_fixed, "switches_to_adaptive": to_adaptive, "final_error_deg": truth_err,
           "final_measured_error_deg": measured_err,
           "law_events": events, "failures": [],
           "final_law": float(law.v[-1]) if law is not None and len(law.v) else math.nan}
    out["figures_text"] = [f"law switches (t s, law): {', '.join(f'{a:.1f} {b}' for a, b in events) or 'none'}",
                           f"switches to fixed {to_fixed}, to adaptive {to_adaptive}; final heading error "
                           f"{truth_err:.3f} deg true, {measured_err:.3f} deg measured (target {final_target:g}, "
                           f"last {final_s:g} s)"]
    for name in ("IDH_K", "IDH_TAU", "IDH_D"):
        s = named.get(name)
        if s is not None and len(s.v):
            out["figures_text"].append(f"{name} at the end: {s.v[-1]:.4g}")
    if not fell_back:
        out["failures"].append("no switch to the fixed PID after the self-tuning law had taken over")
    if not returned:
        out["failures"].append("no return to the self-tuning law after the last fallback")
    if not truth_err < float(x.get("final_error_max_deg", 1.0)):
        out["failures"].append(f"final true heading error {truth_err:.3f} deg")
    out["ok"] = not out["failures"]
    return out


# -- Figs. 18-20: adaptive predictive PID against the traditional PID ---------------------------------
def _run_variant(sc, params: dict, tlog: str) -> dict:
    """The same scenario again with other autopilot parameters (same seed, same sea)."""
    import tempfile

    import yaml

    from tools.scenario import run_scenario

    doc = yaml.safe_load(sc.path.read_text())
    doc["params"] = {**doc.get("params", {}), **params}
    doc.pop("judge", None)
    doc.pop("experiment", None)
    if isinstance(doc.get("faults"), str):
        doc["faults"] = str((sc.path.parent / doc["faults"]).resolve())
    if isinstance(doc.get("vehicle"), str) and doc["vehicle"].endswith((".yaml", ".yml")):
        doc["vehicle"] = str((sc.path.parent / doc["vehicle"]).resolve())
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", dir=sc.path.parent, prefix=".variant-",
                                     delete=False) as f:
        yaml.safe_dump(doc, f)
    try:
        return run_scenario(f.name, tlog=tlog)
    finally:
        os.unlink(f.name)


def compare_steps(sc, tlog_a: str, truth_a, tlog_b: str, truth_b, x: dict) -> dict:
    """Figures of run A (adaptive predictive) against run B (traditional PID) over the schedule."""
    sched = heading_schedule(sc)
    judged_after = float(x.get("judged_after_s", 0.0))
    large = float(x.get("large_step_deg", 45.0))
    figs = {}
    for name, tlog, truth in (("predictive", tlog_a, truth_a), ("pid", tlog_b, truth_b)):
        t, _, hdg = truth_arrays(truth)              # judged on sitl's truth, never the vehicle's estimate
        u = read_named(tlog, {"U_HDG"}).get("U_HDG")
        servo = read_servo(tlog)
        steps = [s for s in step_figures(t, hdg, sched, u, servo, steady_s=float(x.get("steady_s", 10.0)))
                 if s.start_s >= judged_after]
        figs[name] = steps
    a, b = figs["predictive"], figs["pid"]
    big = [(p, q) for p, q in zip(a, b, strict=False) if abs(p.step_deg) >= large]
    small = [(p, q) for p, q in zip(a, b, strict=False) if abs(p.step_deg) < large]
    out = {
        "overshoot_pct": max((p.overshoot_pct for p in a), default=math.nan),
        "steady_error_deg": max((p.steady_error_deg for p in a), default=math.nan),
        "settling_ratio_vs_pid": max((p.settling_s / q.settling_s if math.isfinite(q.settling_s) and q.settling_s > 0
                                      else (0.0 if not math.isfinite(q.settling_s) and math.isfinite(p.settling_s)
                                            else math.inf) for p, q in big), default=math.nan),
        "small_step_iae_ratio_vs_pid": max((p.iae_deg_s / q.iae_deg_s for p, q in small), default=math.nan),
        "small_steps_saturated": any(p.saturated or q.saturated for p, q in small),
        "steps": {"predictive": [s.as_dict() for s in a], "pid": [s.as_dict() for s in b]},
    }
    lines = [f"{'step':>16} {'law':>10} {'overshoot %':>11} {'settle 2% s':>11} {'steady deg':>10} "
             f"{'IAE deg s':>10} {'effort u s':>10} {'peak u':>8} sat"]
    for p, q in zip(a, b, strict=False):
        for name, s in (("predictive", p), ("pid", q)):
            lines.append(f"{s.from_deg:>6.0f} -> {s.to_deg:>5.0f} {name:>10} {s.overshoot_pct:>11.2f} "
                         f"{s.settling_s:>11.1f} {s.steady_error_deg:>10.3f} {s.iae_deg_s:>10.1f} "
                         f"{s.effort:>10.0f} {s.peak_u:>8.0f} {'yes' if s.saturated else 'no'}")
    out["figures_text"] = lines
    return out


def judge_predictive(sc, run: dict, tlog: str) -> dict:
    """Figs. 18-20: the scenario as written (adaptive predictive PID) against the same scenario
    with ``experiment.pid_params`` (the traditional PID), same seed. Criteria from ``experiment``."""
    import tempfile

    x = sc.extra
    with tempfile.TemporaryDirectory(prefix="auv-pid-") as d:
        pid_tlog = str(Path(d) / "pid.tlog")
        res_b = _run_variant(sc, dict(x.get("pid_params", {"HDG_LAW": 0})), pid_tlog)
        out = {"failures": []}
        if not res_b.get("ok"):
            out["failures"].append("the traditional-PID run failed: " + "; ".join(res_b.get("failures", [])))
            out["ok"] = False
            return out
        out.update(compare_steps(sc, tlog, truth_from_tlog(tlog), pid_tlog, truth_from_tlog(pid_tlog), x))
    named = read_named(tlog, {"LAW_H"})
    law = named.get("LAW_H")
    after = float(x.get("judged_after_s", 0.0))
    if law is not None:
        k = law.t >= after
        out["predictive_share"] = float(np.mean(law.v[k] == 2)) if k.any() else 0.0
    lim = x.get("limits", {})
    checks = [("overshoot_pct", "<=", lim.get("overshoot_pct", 2.0)),
              ("steady_error_deg", "<=", lim.get("steady_error_deg", 0.5)),
              ("settling_ratio_vs_pid", "<=", lim.get("settling_ratio", 0.7)),
              ("small_step_iae_ratio_vs_pid", "<=", lim.get("small_step_iae_ratio", 0.7))]
    for key, _, limit in checks:
        v = out.get(key, math.nan)
        if isinstance(v, float) and math.isnan(v):
            if key == "settling_ratio_vs_pid" and not any(abs(s["step_deg"]) >= float(x.get("large_step_deg", 45.0))
                                                          for s in out["steps"]["predictive"]):
                continue                  # no large step in this (shortened) schedule
            if key == "small_step_iae_ratio_vs_pid" and not any(
                    abs(s["step_deg"]) < float(x.get("large_step_deg", 45.0)) for s in out["steps"]["predictive"]):
                continue
            out["failures"].append(f"{key}: no figure")
        elif not v <= limit:
            out["failures"].append(f"{key} = {v:.4g} > {limit:g}")
    if out.get("small_steps_saturated"):
        out["failures"].append("a thruster saturated during a small step (the IAE comparison needs unsaturated steps)")
    out["ok"] = not out["failures"]
    return out


# -- benchmark judge: the figures of one run's steps, no pass criteria ------------------------------------
def judge_steps(sc, run: dict, tlog: str) -> dict:
    """Step figures of one loop (``experiment.loop``: heading or depth) after ``judged_after_s``;
    for tools/bench/control.py. Always ok (a benchmark compares, it does not pass)."""
    x = sc.extra
    loop = x.get("loop", "heading")
    after = float(x.get("judged_after_s", 0.0))
    t, depth, hdg = truth_arrays(run["truth"])      # sitl's truth, never the vehicle's estimate
    if loop == "heading":
        y = hdg
        sched = heading_schedule(sc)
        u = read_named(tlog, {"U_HDG"}).get("U_HDG")
    else:
        y = depth
        sched = [(0.0, float(sc.params.get("DH_DEPTH_M", 5.0)))] + [
            (a.at_s, float(a.value["DH_DEPTH_M"])) for a in sc.actions if a.kind == "param" and "DH_DEPTH_M" in a.value]
        u = read_named(tlog, {"U_DEP"}).get("U_DEP")
    steps = [s for s in step_figures(t, y, sched, u, read_servo(tlog), steady_s=float(x.get("steady_s", 10.0)))
             if s.start_s >= after]
    law = read_named(tlog, {"LAW_H" if loop == "heading" else "LAW_D"})
    law = next(iter(law.values()), None)
    share = {}
    if law is not None:
        k = law.t >= after
        for i, name in enumerate(("fixed", "selftuning", "predictive")):
            share[name] = float(np.mean(law.v[k] == i)) if k.any() else 0.0

    def agg(f):
        v = [f(s) for s in steps]
        return float(np.mean(v)) if v else math.nan
    return {"ok": True, "steps": [s.as_dict() for s in steps], "law_share": share,
            "overshoot_pct": agg(lambda s: s.overshoot_pct), "settling_s": agg(lambda s: s.settling_s),
            "iae": agg(lambda s: s.iae_deg_s), "effort": agg(lambda s: s.effort),
            "saturated": any(s.saturated for s in steps)}


def shortened(scenario: str, duration_s: float, directory, **experiment) -> Path:
    """A copy of a shipped scenario cut to ``duration_s`` (later actions and faults dropped,
    sim_time_s criterion moved), with ``experiment`` keys overridden; for the tests."""
    import yaml

    from tools.scenario import resolve

    src = resolve(scenario)
    doc = yaml.safe_load(src.read_text())
    doc["duration_s"] = duration_s
    doc["actions"] = [a for a in doc.get("actions", []) if a["at_s"] < duration_s]
    if isinstance(doc.get("faults"), list):
        doc["faults"] = [f for f in doc["faults"] if f["time_s"] < duration_s]
    doc["pass"] = [c for c in doc.get("pass", []) if "sim_time_s" not in c] + [
        {"sim_time_s": {"min": duration_s - 0.1}}]
    doc["experiment"] = {**doc.get("experiment", {}), **experiment}
    p = Path(directory) / src.name
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p
