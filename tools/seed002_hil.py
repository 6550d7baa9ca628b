"""Seed 002's 3-D trajectory over MAVLink: the torpedo in GUIDED under TRJ_LAW, judged on sitl's truth.

    python -m tools.seed002_hil [--laws 1,3,2] [--duration S] [--seeds A-B] [--plots DIR] [--json]
    auv run --scenario seed002-trajectory [--seed N] [--json]

One flight per law, from the same start: sitl runs seed 002's torpedo (params/vehicles/torpedo.yaml)
with seed 002's disturbance from the moment the trajectory starts (--disturbance seed002@T0). The
autopilot gets its surface fixes, dives in ALT_HOLD heading north to the paper's initial depth and,
at T0, is switched to GUIDED and streamed SET_POSITION_TARGET_LOCAL_NED at 5 Hz (position, velocity,
acceleration of seed 002 section 5.1's trajectory), placed so that the vehicle stands at the
paper's initial position [14, 6, 4] relative to it. The paper's z is shifted DEPTH_OFFSET_M down
(its trajectory starts at z = 0, the surface here). Judged on sitl's HIL_STATE_QUATERNION: each
axis's error against the analytic trajectory, the convergence time into BAND_M, the steady error,
the input variation (SERVO_OUTPUT_RAW at 10 Hz) and the RBF estimate (the autopilot's
NAMED_VALUE_FLOAT TRJ_FU/FQ/FR) against the disturbance sitl injected (its SIM_DST_X/M/N).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.control.predefined_time import FIXED_TIME, SEED002, SEED002_NO_RBF
from autopilot.guidance.geo import LocalFrame
from autopilot.vehicle import load_frame

from .files import PARAMS_DIR
from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT
from .harness import Rig, RigOptions
from .simtime import START_HELD, SimClock

VEHICLE = "torpedo"
GUIDED, ALT_HOLD = 4, 2
PAPER_START = (14.0, 6.0, 4.0)          # seed 002 section 5.1: eta(0) = [14, 6, 4, 0, 0]
DEPTH_OFFSET_M = 2.0                     # the paper's z shifted down: its trajectory starts at z = 0
SEAFLOOR_M = 15.0
SURFACE_S = 15.0                         # sim time at the surface before the dive
T0_S = 60.0                              # sim time the trajectory (and the disturbance) starts
DURATION_S = 60.0                        # of trajectory per law
PERIOD_S = 0.2                           # 5 Hz set-points
BAND_M = 0.5                             # |e_i| within this is "converged" (the criterion, per axis)
TC_S = 10.0                              # the paper's convergence, within its T_c (Table 2: 20 s)
RBF_S = 5.0                              # seed 002 Fig. 6: f_NN close to f after 5 s
STEADY_S = 20.0                          # the last seconds of each flight: the steady state
RBF_TOL = 1.0                            # |f_NN - f| (N, N m) counted close
CHATTER_FRACTION = 0.1                   # steady: no input steps more than this share of its range per 0.1 s
LAWS = {SEED002: "seed002", SEED002_NO_RBF: "seed002_no_rbf", FIXED_TIME: "fixed_time"}
PAPER = {"convergence_s": 10.0, "rbf_approach_s": 5.0, "tc_s": 20.0}
# The surge feed-forward is the torpedo's drag (-X_u, -X_uu), set as a user would. The start's half turn at up to
# 2 rad/s can take the EKF's health past its threshold for a moment (1 flight in 5): the scenario measures the law,
# so that failsafe warns instead of surfacing (as tools/ship_hil.py does for the thruster check); the judge
# reports the failsafes that fired.
PARAMS = {"DH_DEPTH_M": PAPER_START[2] + DEPTH_OFFSET_M, "DH_HEADING_DEG": 0.0, "DPP_SPEED": 0.5,
          "SPD_FF_LIN": 49.0, "SPD_FF_QUAD": 16.0, "FS_EKF_ACTION": 1}
IGNORE_YAW = mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE


def paper_reference(t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seed 002 section 5.1's eta_1d = [10 sin 0.06t + 10 cos 0.03t, 10 sin 0.03t + 10 cos 0.06t, 0.1 t], its
    velocity and acceleration (signs as printed)."""
    s6, c6, s3, c3 = math.sin(0.06 * t_s), math.cos(0.06 * t_s), math.sin(0.03 * t_s), math.cos(0.03 * t_s)
    p = np.array([10 * s6 + 10 * c3, 10 * s3 + 10 * c6, 0.1 * t_s])
    v = np.array([0.6 * c6 - 0.3 * s3, 0.3 * c3 - 0.6 * s6, 0.1])
    a = np.array([-0.036 * s6 - 0.009 * c3, -0.009 * s3 - 0.036 * c6, 0.0])
    return p, v, a


class Placement:
    """The paper's frame in the autopilot's local NED: the vehicle at T0 is the paper's initial position."""

    def __init__(self, north_m: float, east_m: float):
        self.offset = np.array([north_m - PAPER_START[0], east_m - PAPER_START[1], DEPTH_OFFSET_M])

    def reference(self, t_s: float):
        p, v, a = paper_reference(t_s)
        return p + self.offset, v, a


def input_limits(frame: str = VEHICLE) -> list[tuple[float, float]]:
    """(reverse, forward) limit of each actuator (tau_u N, tau_q N m, tau_r N m) from the frame file."""
    return [(t.max_reverse_n, t.max_forward_n) for t in load_frame(PARAMS_DIR / "frames" / f"{frame}.yaml")]


def fly(law: int, seed: int = 0, duration_s: float = DURATION_S, perturb: str | None = None, tlog=None,
        params: dict | None = None, t0_s: float = T0_S, wall_timeout_s: float = 600.0, actions=()) -> dict:
    """One flight: truth, set-point placement, inputs, the RBF estimate and the injected disturbance.
    ``actions``: (time from the trajectory's start, function of the rig) done while the clock is held there."""
    truth, estimate, servo, named, injected, texts, text_times = [], [], [], {}, {}, [], []

    def record(msg):
        kind, comp = msg.get_type(), msg.get_srcComponent()
        if kind == "HIL_STATE_QUATERNION" and comp == SITL_COMPONENT:
            truth.append((msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7, -msg.alt / 1000.0))
        elif kind == "NAMED_VALUE_FLOAT" and truth:
            name = msg.name if isinstance(msg.name, str) else msg.name.decode()
            store = injected if comp == SITL_COMPONENT else named
            if name.startswith(("SIM_DST", "TRJ_F")):
                store.setdefault(name, []).append((truth[-1][0], msg.value))
        elif kind == "LOCAL_POSITION_NED" and comp == AUTOPILOT_COMPONENT and truth:
            estimate.append((truth[-1][0], msg.x, msg.y, msg.z))
        elif kind == "SERVO_OUTPUT_RAW" and comp == AUTOPILOT_COMPONENT and truth:
            servo.append((truth[-1][0], (msg.servo1_raw - 1500) / 400.0, (msg.servo2_raw - 1500) / 400.0,
                          (msg.servo3_raw - 1500) / 400.0))
        elif kind == "STATUSTEXT" and comp == AUTOPILOT_COMPONENT:
            texts.append(msg.text)
            text_times.append(truth[-1][0] if truth else 0.0)

    p = {**PARAMS, "TRJ_LAW": law, **(params or {})}
    # Dropped in at rest at the surface (--settle 0): the neutrally buoyant torpedo sinks below the GPS antenna's
    # depth within 2 s, and adrift at its draft (sitl's default) it never has a fix, so no origin.
    # A 15 m seafloor keeps the slanted beams of a pitched vehicle within the DVL's range (at sitl's default 60 m
    # they run past it); past ~30 deg of pitch they graze the bottom anyway (the pitch envelope, TRJ_PITCH_MAX).
    sitl_args = START_HELD + ["--settle", "0", "--seafloor", f"{SEAFLOOR_M:g}", "--disturbance", f"seed002@{t0_s:g}"]
    sitl_args += ["--perturb", perturb] if perturb else []
    wall0 = time.monotonic()
    with Rig(RigOptions(vehicle=VEHICLE, seed=seed, params=p, sitl_args=sitl_args, tlog=tlog)) as rig:
        gcs, clock = rig.gcs, SimClock(rig)
        gcs.handlers.append(record)
        gcs.wait_autopilot(60.0)
        clock.hold_at(SURFACE_S)                   # the origin from the first fixes, before the hull sinks
        for msg_id in (mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT):
            gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e5)     # 10 Hz
        clock.arm_when_ready()
        if gcs.set_mode(ALT_HOLD) != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError("ALT_HOLD refused: " + "; ".join(gcs.statustexts[-3:]))
        # Held at T0: the autopilot's position now places the trajectory; GUIDED and its first set-point
        # take effect on that frame, then one set-point every PERIOD_S of simulated time.
        t_start = clock.hold_at(t0_s, wall_timeout_s=wall_timeout_s)
        home, here = gcs.get("HOME_POSITION"), gcs.get("LOCAL_POSITION_NED")
        if home is None or here is None:
            raise RuntimeError("no HOME_POSITION or LOCAL_POSITION_NED by T0: " + "; ".join(gcs.statustexts[-3:]))
        place = Placement(here.x, here.y)
        if gcs.set_mode(GUIDED) != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError("GUIDED refused: " + "; ".join(gcs.statustexts[-3:]))
        actions = sorted(actions, key=lambda a: a[0])
        for k in range(int(round(duration_s / PERIOD_S)) + 1):
            if k:
                clock.hold_at(t_start + k * PERIOD_S)
            while actions and actions[0][0] <= k * PERIOD_S:
                actions.pop(0)[1](rig)
            (n, e, d), (vn, ve, vd), (an, ae, ad) = place.reference(k * PERIOD_S)
            gcs.send(gcs.mav.set_position_target_local_ned_encode(
                0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, IGNORE_YAW, n, e, d, vn, ve, vd, an, ae, ad, 0.0, 0.0))
        clock.release()
        rig.stop()
        stderr = rig.stderr()
    frame = LocalFrame(home.latitude * 1e-7, home.longitude * 1e-7)
    local = [(t, *frame.to_ned(lat, lon), d) for t, lat, lon, d in truth]
    at_start = next(r for r in local if r[0] >= t_start)
    # The judge's trajectory: placed from where the vehicle truly was at T0 (the paper's start is relative),
    # so the navigation's error at that moment (a few GPS fixes before the torpedo sank) is not counted; its
    # drift during the run is.
    return {"law": law, "seed": seed, "t_start": t_start, "duration_s": duration_s,
            "place": Placement(at_start[1], at_start[2]), "set_point_place": place,
            "nav_offset_at_start_m": [float(x) for x in place.offset[:2] - Placement(*at_start[1:3]).offset[:2]],
            "truth": local, "estimate": estimate, "servo": servo,
            "named": named, "injected": injected, "texts": texts,
            "text_times_s": text_times, "wall_time_s": time.monotonic() - wall0,
            "stderr": stderr}


def series(flight: dict) -> dict:
    """Arrays from the trajectory's start: t, truth, desired, error (x north, y east, z down)."""
    t0 = flight["t_start"]
    rows = [r for r in flight["truth"] if t0 <= r[0] <= t0 + flight["duration_s"]]
    t = np.array([r[0] - t0 for r in rows])
    pos = np.array([r[1:4] for r in rows])
    des = np.array([flight["place"].reference(tt)[0] for tt in t])
    est = np.array([r for r in flight["estimate"] if t0 <= r[0] <= t0 + flight["duration_s"]]).reshape(-1, 4)
    sp = np.array([flight["set_point_place"].reference(tt - t0)[0] for tt in est[:, 0]]).reshape(-1, 3)
    est_err = est[:, 1:] - sp
    return {"t": t, "pos": pos, "des": des, "err": pos - des, "est_t": est[:, 0] - t0, "est_err": est_err}


def convergence_time_s(t: np.ndarray, err: np.ndarray, band_m: float = BAND_M) -> float:
    """The first time after which every axis's |error| stays within ``band_m`` (nan if never)."""
    outside = np.nonzero(np.any(np.abs(err) > band_m, axis=1))[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.nan


def inputs(flight: dict, limits) -> tuple[np.ndarray, np.ndarray]:
    """(t from the start, tau n x 3) from the autopilot's commands and the frame's limits."""
    rows = [r for r in flight["servo"] if r[0] >= flight["t_start"]]
    t = np.array([r[0] - flight["t_start"] for r in rows])
    c = np.array([r[1:4] for r in rows]).reshape(-1, 3)
    tau = np.where(c >= 0.0, c * np.array([f for _, f in limits]), c * np.array([r for r, _ in limits]))
    return t, tau


def rbf_versus_injected(flight: dict) -> dict:
    """f_NN (TRJ_F*) against the disturbance sitl injected (f = -SIM_DST_*), interpolated on f_NN's times."""
    out = {}
    for est, inj in (("TRJ_FU", "SIM_DST_X"), ("TRJ_FQ", "SIM_DST_M"), ("TRJ_FR", "SIM_DST_N")):
        e, i = np.array(flight["named"].get(est, [])), np.array(flight["injected"].get(inj, []))
        if len(e) == 0 or len(i) == 0:
            return {}
        e = e[e[:, 0] >= flight["t_start"]]
        out[est] = (e[:, 0] - flight["t_start"], e[:, 1], -np.interp(e[:, 0], i[:, 0], i[:, 1]))
    return out


def judge(flight: dict, limits=None) -> dict:
    limits = limits or input_limits()
    s = series(flight)
    t, err = s["t"], s["err"]
    late = t >= TC_S
    tail = t >= t[-1] - STEADY_S
    est_t, est_err = s["est_t"], s["est_err"]
    ti, tau = inputs(flight, limits)
    ranges = np.array([f + r for r, f in limits])

    def steps(mask):
        return np.abs(np.diff(tau[mask], axis=0)) / ranges if np.count_nonzero(mask) > 1 else np.zeros((1, 3))

    out = {"law": LAWS[flight["law"]], "seed": flight["seed"],
           "convergence_s": convergence_time_s(t, err),
           "max_error_after_tc_m": [float(x) for x in np.abs(err[late]).max(axis=0)],
           "steady_rms_m": [float(x) for x in np.sqrt((err[tail] ** 2).mean(axis=0))],
           "steady_max_m": float(np.abs(err[tail]).max()),
           # the same on the autopilot's own estimate against its set-points: control alone, without navigation
           "estimate_convergence_s": convergence_time_s(est_t, est_err),
           "estimate_max_error_after_tc_m": [float(x) for x in np.abs(est_err[est_t >= TC_S]).max(axis=0)],
           "estimate_steady_rms_m": [float(x) for x in np.sqrt((est_err[est_t >= t[-1] - STEADY_S] ** 2)
                                                                .mean(axis=0))],
           "input_step_max_share": [float(x) for x in steps(ti >= TC_S).max(axis=0)],
           "steady_input_step_max_share": [float(x) for x in steps(ti >= t[-1] - STEADY_S).max(axis=0)],
           "steady_input_step_mean_share": [float(x) for x in steps(ti >= t[-1] - STEADY_S).mean(axis=0)],
           "failsafes": sorted({x for x in flight["texts"] if x.startswith("Failsafe")}),
           "samples": len(t), "wall_time_s": flight["wall_time_s"]}
    rbf = rbf_versus_injected(flight) if flight["law"] == SEED002 else {}
    if rbf:
        out["rbf_error_after_5s"] = [float(np.mean(np.abs(est - inj)[tt >= RBF_S])) for tt, est, inj in rbf.values()]
        out["rbf_steady_error"] = [float(np.mean(np.abs(est - inj)[tt >= t[-1] - STEADY_S]))
                                   for tt, est, inj in rbf.values()]
        # the first time after which |f_NN - f| stays within RBF_TOL on every axis
        out["rbf_approach_s"] = float(max(_approach(tt, est - inj) for tt, est, inj in rbf.values()))
        out["paper_rbf_approach_s"] = PAPER["rbf_approach_s"]
    if flight["law"] == SEED002:
        out["paper_convergence_s"] = PAPER["convergence_s"]
    return out


def _approach(t: np.ndarray, e: np.ndarray) -> float:
    far = np.nonzero(np.abs(e) > RBF_TOL)[0]
    if len(far) == 0:
        return float(t[0])
    return float(t[far[-1] + 1]) if far[-1] + 1 < len(t) else math.nan


def criteria(result: dict) -> dict:
    """Pass/fail of the proposed law's figures on truth (issue 17's criteria), and the same on the autopilot's
    estimate (``estimate_*``: control alone, the navigation's error left out)."""
    out = {"convergence_s": {"max": TC_S, "value": result["convergence_s"]},
           "max_error_after_tc_m": {"max": BAND_M, "value": max(result["max_error_after_tc_m"])},
           "estimate_convergence_s": {"max": TC_S, "value": result["estimate_convergence_s"]},
           "estimate_max_error_after_tc_m": {"max": BAND_M, "value": max(result["estimate_max_error_after_tc_m"])},
           "steady_input_step_max_share": {"max": CHATTER_FRACTION,
                                           "value": max(result["steady_input_step_max_share"])}}
    if "rbf_approach_s" in result:
        out["rbf_approach_s"] = {"max": RBF_S, "value": result["rbf_approach_s"]}
    for c in out.values():
        c["ok"] = bool(c["value"] <= c["max"])          # nan fails
    return out


def run_scenario(seed: int = 0, tlog=None, perturb: str | None = None, params: dict | None = None,
                 laws=(SEED002, SEED002_NO_RBF, FIXED_TIME), duration_s: float = DURATION_S,
                 keep_flights: bool = False) -> dict:
    """``auv run --scenario seed002-trajectory``: the three laws side by side, each judged; paper_* beside."""
    results, flights = {}, {}
    for law in laws:
        log = None if tlog is None else f"{str(tlog).removesuffix('.tlog')}-{LAWS[law]}.tlog"
        flights[law] = fly(law, seed, duration_s, perturb, log, params)
        results[LAWS[law]] = judge(flights[law])
    main = results.get(LAWS[SEED002])
    summary = {"scenario": "seed002-trajectory", "seed": seed, "perturb": perturb, "band_m": BAND_M,
               "laws": results, **{f"paper_{k}": v for k, v in PAPER.items()}}
    if main is not None:
        summary["criteria"] = criteria(main)
        summary["failed"] = [k for k, c in summary["criteria"].items() if not c["ok"]]
        summary["ok"] = not summary["failed"]
    else:
        summary["ok"] = True
    summary = _finite_or_none(summary)              # strict JSON: a figure never reached is null, not NaN
    if keep_flights:
        summary["flights"] = flights
    return summary


def _finite_or_none(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def plot(flights: dict, out_dir) -> list:
    """docs/img/seed002-*.png: trajectory, errors, inputs, network output."""
    from pathlib import Path

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    limits = input_limits()
    paths = []
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(flights.values()))
    s0 = series(first)
    ax.plot(s0["des"][:, 1], s0["des"][:, 0], -s0["des"][:, 2], "k--", lw=1, label="desired")
    for law, f in flights.items():
        s = series(f)
        ax.plot(s["pos"][:, 1], s["pos"][:, 0], -s["pos"][:, 2], lw=1, label=LAWS[law])
    ax.set_xlabel("east (m)"), ax.set_ylabel("north (m)"), ax.set_zlabel("-depth (m)"), ax.legend(fontsize=7)
    ax.set_title("seed 002 trajectory on truth")
    paths.append(out_dir / "seed002-trajectory.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for law, f in flights.items():
        s = series(f)
        for k in range(3):
            axs[k].plot(s["t"], s["err"][:, k], lw=0.8, label=LAWS[law])
    for a, lab in zip(axs, ("x_e north (m)", "y_e east (m)", "z_e down (m)"), strict=True):
        a.axhspan(-BAND_M, BAND_M, color="0.9"), a.axvline(TC_S, color="0.6", lw=0.6), a.set_ylabel(lab)
        a.legend(fontsize=7)
    axs[2].set_xlabel("t from the trajectory's start (s)")
    paths.append(out_dir / "seed002-errors.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for law, f in flights.items():
        t, tau = inputs(f, limits)
        for k in range(3):
            axs[k].plot(t, tau[:, k], lw=0.7, label=LAWS[law])
    for a, lab in zip(axs, ("tau_u (N)", "tau_q (N m)", "tau_r (N m)"), strict=True):
        a.set_ylabel(lab), a.legend(fontsize=7)
    axs[2].set_xlabel("t from the trajectory's start (s)")
    paths.append(out_dir / "seed002-inputs.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    if SEED002 in flights:
        rbf = rbf_versus_injected(flights[SEED002])
        fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for a, (name, (t, est, inj)), lab in zip(axs, rbf.items(), ("f1 (N)", "f2 (N m)", "f3 (N m)"), strict=True):
            a.plot(t, inj, "k--", lw=1, label="injected f (sitl)")
            a.plot(t, est, lw=0.8, label=f"f_NN ({name})")
            a.set_ylabel(lab), a.legend(fontsize=7)
        axs[2].set_xlabel("t from the trajectory's start (s)")
        paths.append(out_dir / "seed002-network.png")
        fig.savefig(paths[-1], dpi=120), plt.close(fig)
    return paths


def offline(law: int = SEED002, duration_s: float = DURATION_S, rate_hz: float = 50.0, params: dict | None = None,
            disturbance: bool = True) -> dict:
    """The law on sitl's plant in one process, on the true state (the paper's assumption: no EKF, no noise), at
    ``rate_hz``: what the law does without the navigation. Same start, trajectory and disturbance."""
    from autopilot.control import predefined_time as pt
    from autopilot.control.predefined_time import PARAMS as LAW_PARAMS
    from autopilot.coordination.trajectory import M_MARGIN, actuated_model
    from autopilot.params import ParamRegistry
    from autopilot.vehicle import load_nominal_model
    from sitl.disturbance import seed002_wrench
    from sitl.dynamics import Plant, PlantOptions, initial_state, quat_to_euler
    from sitl.environment import Environment
    from sitl.vehicle import load_vehicle
    registry = ParamRegistry(LAW_PARAMS)
    registry.load_overrides({"TRJ_LAW": law, **(params or {})})
    model = actuated_model(load_nominal_model(PARAMS_DIR / "frames" / f"{VEHICLE}.yaml"))
    gains = pt.Gains.from_params(registry, M_MARGIN * max(model.inertia))
    tracker = pt.TrajectoryTracker(law, gains, pt.DisturbanceObserver(model, registry["TRJ_OBS_TC"]))
    env = Environment()
    plant = Plant(load_vehicle(PARAMS_DIR / "vehicles" / f"{VEHICLE}.yaml", env), env, PlantOptions())
    start = np.array(PAPER_START) + np.array([0.0, 0.0, DEPTH_OFFSET_M])
    x = plant.constrain(initial_state(tuple(start), (0.0, 0.0, 0.0)).tolist())
    place = Placement(*start[:2])
    lo, hi = (np.array(v) for v in zip(*input_limits(), strict=True))
    dt = 1.0 / rate_hz
    substeps = max(1, int(round(dt / 0.01)))                     # sitl's 100 Hz physics, or the law's rate if faster
    rows = []
    for k in range(int(round(duration_s * rate_hz))):
        t = k * dt
        _, pitch, yaw = quat_to_euler(np.array(x[3:7]))
        state = pt.TrackingState(tuple(x[0:3]), pitch, yaw, tuple(x[7:10]), x[11], x[12])
        p, v, _ = place.reference(t)
        out = tracker.update(t, state, pt.TrackingReference(tuple(p), tuple(v)), dt)
        tau = np.clip(out.tau, -lo, hi)
        tracker.applied(tau)
        wrench = np.array([tau[0], 0.0, 0.0, 0.0, tau[1], tau[2]])
        for j in range(substeps):
            d = seed002_wrench(t + j * dt / substeps) if disturbance else (0.0,) * 6
            x = plant.step(x, wrench + np.array(d), dt / substeps)
        rows.append((t, *(np.array(x[0:3]) - p), *tau))
    a = np.array(rows)
    t, err, tau = a[:, 0], a[:, 1:4], a[:, 4:7]
    late, tail = t >= TC_S, t >= t[-1] - STEADY_S
    ranges = hi + lo
    steps = np.abs(np.diff(tau[tail], axis=0)) / ranges * (0.1 / dt)     # per 0.1 s, as the HIL judge's
    return {"law": LAWS[law], "rate_hz": rate_hz, "convergence_s": convergence_time_s(t, err),
            "max_error_after_tc_m": [float(v) for v in np.abs(err[late]).max(axis=0)],
            "steady_rms_m": [float(v) for v in np.sqrt((err[tail] ** 2).mean(axis=0))],
            "steady_input_rate_max_share": [float(v) for v in steps.max(axis=0)]}


def _seed_range(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.seed002_hil", description=__doc__.splitlines()[0])
    ap.add_argument("--laws", default="1,3,2", help="TRJ_LAW values to fly, in order (default 1,3,2)")
    ap.add_argument("--duration", type=float, default=DURATION_S, help="simulated seconds of trajectory per law")
    ap.add_argument("--seeds", default="0", metavar="A-B", help="sensor seeds (default 0)")
    ap.add_argument("--plots", default=None, metavar="DIR", help="write the PNGs of the first seed here")
    ap.add_argument("--offline", type=float, default=None, metavar="RATE_HZ",
                    help="fly the laws in one process on sitl's plant and the true state at this rate instead")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    laws = tuple(int(x) for x in args.laws.split(","))
    if any(law not in LAWS for law in laws) or not (math.isfinite(args.duration) and args.duration > TC_S):
        ap.error(f"--laws from {sorted(LAWS)}; --duration > {TC_S:g} s")
    if args.offline is not None:
        res = [offline(law, args.duration, args.offline) for law in laws]
        print(json.dumps(res, indent=None if args.json else 1))
        return 0
    runs = []
    for seed in _seed_range(args.seeds):
        res = run_scenario(seed, laws=laws, duration_s=args.duration, keep_flights=args.plots is not None)
        flights = res.pop("flights", None)
        if flights is not None and not runs:
            res["plots"] = [str(p) for p in plot(flights, args.plots)]
        runs.append(res)
    print(json.dumps(runs if len(runs) > 1 else runs[0], indent=None if args.json else 1))
    return 0 if all(r["ok"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
