"""Seed 003's Table 1, in one process: the guidance and laws of the autopilot on sitl's ship plant.

    python -m tools.ship_table1 [--duration S] [--from S] [--plots DIR] [--json]
    python -m tools.ship_table1 --draws N | --sweep [--duration S] [--from S] ...

The autopilot's pure parts (the path, the virtual ship with L1, the
neural-damping law and the tuned-PID comparison) fly sitl's ship plant
(params/vehicles/ship.yaml: seed 003's m_u, m_v, m_r, damping and the
backlash-like hysteresis) with seed 003's disturbance, at seed 003's 0.01 s
Euler-step rate, judged on the plant's true state. This is the "same code in
one process" peer of a lockstep run: no EKF, no link. The laws see the
true state (the paper's assumption); tools/ship_hil.py flies the same over
MAVLink (docs/EXPERIMENTS.md).

Runs: our law and the comparison on the plant as configured, our law with
its hysteresis compensation (adaptive lambda-hat) off, and both laws with the
backlash removed from the plant. Printed: MAE of x_e, y_e, psi_e, MAI and
MTV of tau_u and tau_r (seed 003 eq. 45) beside the paper's Table 1; psi_e is
eq. 18's psi~ (the heading against the bearing to the virtual ship), and the
heading against the virtual ship's heading is printed beside it (mae_psid_deg).
--draws flies our law and the comparison on plant draws; --sweep scales both
laws' kinetic gains (tracking error against input effort, docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.control.backlash import BacklashInverse
from autopilot.control.neural_damping import (
    NeuralDampingController,
    NeuralDampingGains,
    ShipState,
    ShipTarget,
)
from autopilot.control.ship_pid import ShipPid, ShipPidGains
from autopilot.guidance.ship_path import ShipPath
from autopilot.guidance.virtual_ship import VirtualShip
from autopilot.mathutil import wrap_pi
from sitl.disturbance import seed003_wrench
from sitl.dynamics import Plant, PlantOptions, initial_state, quat_to_euler
from sitl.environment import Environment
from sitl.thrusters import ThrusterBank
from sitl.vehicle import load_vehicle

# Seed 003 section 5.2, signs restored (docs/EXPERIMENTS.md): a figure-eight of two 1000 m radius lobes.
WAYPOINTS = [(0, 0), (0, 1000), (2000, 1000), (2000, -1000), (0, -1000), (0, 1000), (-2000, 1000),
             (-3000, 0), (-2000, -1000), (0, -1000)]
ARC_RADIUS_M = 1000.0          # the 2000 m turning diameter of section 5.1; every arc fits W1-W10 exactly
SPEED_M_S = 6.0                # u_d
DT_S = 0.01                    # the paper's Euler step (sitl's physics step)
SHIP_START = (-70.0, -20.0, 0.0)   # x0, y0, psi0 (u0 = v0 = r0 = 0)
VIRTUAL_START = (0.0, 0.0, 0.0)
# The paper's laws output forces of order 1e7 (Table 1's MAI): the plant's actuators are given room
# for them, and no lag (the paper has none). See docs/EXPERIMENTS.md.
TAU_U_MAX_N = 4.0e6
TAU_R_MAX_NM = 4.0e7
U_MAX_M_S = 10.0               # the largest surge speed the laws may ask for
NOMINAL_M_U_KG = 121e3         # the laws' nominal model: seed 003's m_u, m_r (never the drawn plant's)
NOMINAL_M_R_KG_M2 = 637e5
# Plant draws (--draws): each of m_u, m_v, m_r and each damping coefficient scaled by an independent
# uniform factor in 1 +- the spread, reproducible from the draw's number.
MASS_SPREAD = 0.10
DAMPING_SPREAD = 0.30

PAPER = {   # seed 003 Table 1: the proposed scheme and the scheme of its ref. [42]
    "ours": {"mae_xe_m": 17.3266, "mae_ye_m": 18.7827, "mae_psie_deg": 1.5408, "mai_tau_u": 1.9457e7,
             "mai_tau_r": 3.1123e7, "mtv_tau_u": 2334.2767, "mtv_tau_r": 1.3150e5},
    "comparison": {"mae_xe_m": 48.2604, "mae_ye_m": 51.7442, "mae_psie_deg": 0.9544, "mai_tau_u": 5.8827e7,
                   "mai_tau_r": 9.7786e7, "mtv_tau_u": 7732.6765, "mtv_tau_r": 1.7026e5},
}
METRICS = list(PAPER["ours"])
REPORTED = METRICS + ["mae_psid_deg"]     # and the heading error against the virtual ship's heading


@dataclass(frozen=True)
class RunSpec:
    name: str
    law: str                   # "ndc" or "pid"
    backlash: str = "paper"    # "paper": seed 003's Lambda = 1 per newton; "file": ship.yaml's, per full scale; "none"
    compensation: bool = True
    inverse: bool = False      # send through the backlash inverse (autopilot/control/backlash.py)
    printed_feed_forward: bool = False   # our law with eq. 31's feed-forward as printed, beta_i' (not m_i beta_i' / c)
    gain_scale: float = 1.0    # the kinetic step's gains times this (--sweep): k_u, k_r; or the PIDs' kp, ki


RUNS = [RunSpec("ours", "ndc"), RunSpec("comparison", "pid"),
        RunSpec("ours, compensation off", "ndc", compensation=False),
        RunSpec("ours, no backlash", "ndc", backlash="none"),
        RunSpec("comparison, no backlash", "pid", backlash="none"),
        RunSpec("ours, file backlash", "ndc", backlash="file"),
        RunSpec("comparison, file backlash", "pid", backlash="file"),
        RunSpec("ours + inverse, file backlash", "ndc", backlash="file", inverse=True),
        RunSpec("comparison + inverse, file backlash", "pid", backlash="file", inverse=True)]


def _actuator(spec, limit: float, backlash: str):
    h = spec.hysteresis
    if backlash == "none":
        h = None
    elif backlash == "paper":
        # sitl applies eq. 3 to the normalised command v = tau / limit; seed 003's Lambda is per unit of
        # tau (newtons): d w_n / d v_n = Lambda limit sgn (c v_n - w_n) + B1, so Lambda_n = Lambda * limit.
        h = dataclasses.replace(h, lam=h.lam * limit)
    elif backlash != "file":
        raise ValueError(f"backlash {backlash!r}: paper, file or none")
    return dataclasses.replace(spec, time_constant_s=0.0, max_forward_n=limit, max_reverse_n=limit, hysteresis=h)


def drawn(vehicle, draw: int):
    """The ship with m_u, m_v, m_r and its damping drawn around the file's (draw 0: the file's)."""
    if draw == 0:
        return vehicle
    rng = np.random.default_rng(draw)
    f_mass = 1.0 + MASS_SPREAD * rng.uniform(-1.0, 1.0, 3)
    added = vehicle.added_mass.copy()
    inertia = vehicle.inertia_kg_m2.copy()
    diag = np.diag(vehicle.M).copy()
    for dof, f in zip((0, 1, 5), f_mass):
        total = diag[dof] * f
        if dof == 5:
            inertia[2] = total - added[5]
        else:
            added[dof] = total - vehicle.mass_kg
        diag[dof] = total
    lin = vehicle.linear_damping * (1.0 + DAMPING_SPREAD * rng.uniform(-1.0, 1.0, 6))
    quad = vehicle.quadratic_damping * (1.0 + DAMPING_SPREAD * rng.uniform(-1.0, 1.0, 6))
    return dataclasses.replace(vehicle, added_mass=added, inertia_kg_m2=inertia, linear_damping=lin,
                               quadratic_damping=quad, M=np.diag(diag), M_inv=np.diag(1.0 / diag))


def ship_plant(backlash: str = "paper", draw: int = 0) -> Plant:
    """sitl's ship with the actuators of seed 003's simulation: room for its forces, no lag, and its
    backlash in the paper's units (``paper``), the vehicle file's (``file``), or none."""
    env = Environment()
    vehicle = drawn(load_vehicle("ship", env), draw)
    surge, yaw = vehicle.thrusters
    thrusters = (_actuator(surge, TAU_U_MAX_N, backlash), _actuator(yaw, TAU_R_MAX_NM, backlash))
    return Plant(dataclasses.replace(vehicle, thrusters=thrusters), env, PlantOptions())


def make_law(spec: RunSpec, m_u: float, m_r: float):
    f = spec.gain_scale
    if spec.law == "ndc":
        d = NeuralDampingGains()
        gains = dataclasses.replace(d, mass_feed_forward=not spec.printed_feed_forward, k_u=f * d.k_u, k_r=f * d.k_r)
        return NeuralDampingController(m_u, m_r, TAU_U_MAX_N, TAU_R_MAX_NM, adapt=spec.compensation,
                                       u_max_m_s=U_MAX_M_S, gains=gains)
    p = ShipPidGains()
    gains = dataclasses.replace(p, surge_kp=f * p.surge_kp, surge_ki=f * p.surge_ki,
                                yaw_kp=f * p.yaw_kp, yaw_ki=f * p.yaw_ki)
    return ShipPid(m_u, m_r, TAU_U_MAX_N, TAU_R_MAX_NM, gains=gains, u_max_m_s=U_MAX_M_S)


def simulate(spec: RunSpec, duration_s: float | None = None, draw: int = 0) -> dict[str, np.ndarray]:
    """One run until the virtual ship ends the path (or ``duration_s``); the record of every step."""
    plant = ship_plant(spec.backlash, draw)
    v = plant.vehicle
    bank = ThrusterBank(v, DT_S)
    # The law's nominal model: seed 003's m_u and m_r (mass plus added mass).
    m_u, m_r = NOMINAL_M_U_KG, NOMINAL_M_R_KG_M2
    law = make_law(spec, m_u, m_r)
    path = ShipPath(WAYPOINTS, ARC_RADIUS_M)
    vs = VirtualShip(path, SPEED_M_S, start=VIRTUAL_START)
    inverses = [BacklashInverse(t.hysteresis.c, t.hysteresis.lam, t.hysteresis.b1) if spec.inverse and t.hysteresis
                else None for t in v.thrusters]
    x = plant.constrain(initial_state((SHIP_START[0], SHIP_START[1], 0.0), (0.0, 0.0, SHIP_START[2])).tolist())
    steps = round(duration_s / DT_S) if duration_s is not None else 10 ** 7
    cols = {k: [] for k in ("t", "x", "y", "psi", "xd", "yd", "psid", "u", "v", "r", "tau_u", "tau_r",
                            "thrust_u", "thrust_r", "lambda_u", "lambda_r")}
    t = 0.0
    for _ in range(steps):
        if vs.state.done:
            break
        psi = quat_to_euler(np.array(x[3:7]))[2]
        d = vs.state
        cmd = law.update(ShipState(x[0], x[1], psi, x[7], x[8], x[12]),
                         ShipTarget(d.x_m, d.y_m, d.heading_rad, d.speed_m_s), DT_S)
        commands = [cmd.tau_u_n / TAU_U_MAX_N, cmd.tau_r_nm / TAU_R_MAX_NM]
        commands = [c if inv is None else inv.command(c) for c, inv in zip(commands, inverses)]
        wrench = bank.step(commands)
        tau = [a + b for a, b in zip(wrench, seed003_wrench(t))]
        for k, val in (("t", t), ("x", x[0]), ("y", x[1]), ("psi", psi), ("xd", d.x_m), ("yd", d.y_m),
                       ("psid", d.heading_rad), ("u", x[7]), ("v", x[8]), ("r", x[12]), ("tau_u", cmd.tau_u_n),
                       ("tau_r", cmd.tau_r_nm), ("thrust_u", wrench[0]), ("thrust_r", wrench[5]),
                       ("lambda_u", getattr(law, "lambda_u", math.nan)),
                       ("lambda_r", getattr(law, "lambda_r", math.nan))):
            cols[k].append(val)
        x = plant.step(x, tau, DT_S)
        vs.update((x[0], x[1]), DT_S)
        t += DT_S
    return {k: np.asarray(val) for k, val in cols.items()}


def heading_errors_rad(x, y, psi, xd, yd, psid) -> tuple[np.ndarray, np.ndarray]:
    """(psi_e, psi_d - psi): psi_e is seed 003's psi~ = psi_R - psi (eq. 18), the heading against the
    bearing psi_R from the ship to the virtual ship (eq. 19) that the law steers on; psi_d - psi is the
    heading against the virtual ship's own, which also holds the crab angle a sway disturbance forces."""
    x, y, psi, xd, yd, psid = (np.asarray(a, dtype=float) for a in (x, y, psi, xd, yd, psid))
    psi_r = np.arctan2(yd - y, xd - x)
    return (np.array([wrap_pi(a) for a in psi_r - psi]), np.array([wrap_pi(a) for a in psid - psi]))


def metrics(rec: dict[str, np.ndarray], from_s: float = 0.0) -> dict[str, float]:
    """Seed 003 eq. 45 on the record (from ``from_s`` on): time means of |e|, |tau| and
    |tau(k+1) - tau(k)|; e is eq. 18's x~, y~, psi~ (Table 1's x_e, y_e, psi_e), and beside them
    the heading error against the virtual ship's heading (mae_psid_deg)."""
    rec = {k: v[rec["t"] >= from_s] for k, v in rec.items()} if from_s > 0.0 else rec
    psi_e, psi_d_e = heading_errors_rad(rec["x"], rec["y"], rec["psi"], rec["xd"], rec["yd"], rec["psid"])
    return {"mae_xe_m": float(np.mean(np.abs(rec["xd"] - rec["x"]))),
            "mae_ye_m": float(np.mean(np.abs(rec["yd"] - rec["y"]))),
            "mae_psie_deg": float(np.degrees(np.mean(np.abs(psi_e)))),
            "mai_tau_u": float(np.mean(np.abs(rec["tau_u"]))),
            "mai_tau_r": float(np.mean(np.abs(rec["tau_r"]))),
            "mtv_tau_u": float(np.mean(np.abs(np.diff(rec["tau_u"])))),
            "mtv_tau_r": float(np.mean(np.abs(np.diff(rec["tau_r"])))),
            "mae_psid_deg": float(np.degrees(np.mean(np.abs(psi_d_e)))),
            "sim_time_s": float(rec["t"][-1]) if len(rec["t"]) else 0.0}


def criteria(results: dict[str, dict[str, float]]) -> dict[str, bool]:
    """The issue's criteria: our MAE no worse than the paper's, MAI and MTV below the comparison's."""
    ours, comp = results["ours"], results["comparison"]
    out = {f"{k} <= paper": ours[k] <= PAPER["ours"][k] for k in ("mae_xe_m", "mae_ye_m", "mae_psie_deg")}
    out.update({f"{k} < comparison": ours[k] < comp[k] for k in ("mai_tau_u", "mai_tau_r", "mtv_tau_u", "mtv_tau_r")})
    return out


def plot(records: dict[str, dict[str, np.ndarray]], out_dir: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    ours, comp = records["ours"], records["comparison"]
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(ours["yd"], ours["xd"], "k--", lw=1, label="virtual ship")
    for name, rec in records.items():
        ax.plot(rec["y"], rec["x"], lw=1, label=name)
    wx, wy = zip(*WAYPOINTS)
    ax.plot(wy, wx, "o", ms=3, color="grey", label="W1-W10")
    ax.set_xlabel("east y (m)"), ax.set_ylabel("north x (m)"), ax.axis("equal"), ax.legend(fontsize=7)
    ax.set_title("seed 003 W1-W10: path and tracks")
    paths.append(out_dir / "seed003-tracks.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, rec in (("ours", ours), ("comparison", comp)):
        psi_e, psi_d_e = np.degrees(heading_errors_rad(rec["x"], rec["y"], rec["psi"], rec["xd"], rec["yd"],
                                                        rec["psid"]))
        axs[0].plot(rec["t"], rec["xd"] - rec["x"], lw=0.8, label=name)
        axs[1].plot(rec["t"], rec["yd"] - rec["y"], lw=0.8, label=name)
        axs[2].plot(rec["t"], psi_e, lw=0.8, label=f"{name}: psi_R - psi (eq. 18)")
        axs[2].plot(rec["t"], psi_d_e, lw=0.6, ls="--", label=f"{name}: psi_d - psi")
    for a, lab in zip(axs, ("x_e (m)", "y_e (m)", "psi_e (deg)")):
        a.set_ylabel(lab), a.legend(fontsize=7)
    axs[2].set_xlabel("t (s)")
    paths.append(out_dir / "seed003-errors.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, rec in (("ours", ours), ("comparison", comp)):
        axs[0].plot(rec["t"], rec["tau_u"], lw=0.8, label=name)
        axs[1].plot(rec["t"], rec["tau_r"], lw=0.8, label=name)
    axs[2].plot(ours["t"], ours["lambda_u"], lw=0.8, label="lambda-hat_u")
    axs[2].plot(ours["t"], ours["lambda_r"], lw=0.8, label="lambda-hat_r")
    for a, lab in zip(axs, ("tau_u (N)", "tau_r (N m)", "lambda-hat")):
        a.set_ylabel(lab), a.legend(fontsize=7)
    axs[2].set_xlabel("t (s)")
    paths.append(out_dir / "seed003-inputs.png")
    fig.savefig(paths[-1], dpi=120), plt.close(fig)
    return paths


def table(results: dict[str, dict[str, float]]) -> str:
    names = list(results)
    head = f"{'metric':<14}" + "".join(f"{n:>26}" for n in names) + f"{'paper_ours':>14}{'paper_comparison':>18}"
    lines = [head]
    for k in METRICS:
        lines.append(f"{k:<14}" + "".join(f"{results[n][k]:>26.5g}" for n in names)
                     + f"{PAPER['ours'][k]:>14.5g}{PAPER['comparison'][k]:>18.5g}")
    lines.append(f"{'mae_psid_deg':<14}" + "".join(f"{results[n]['mae_psid_deg']:>26.5g}" for n in names))
    lines.append(f"{'sim_time_s':<14}" + "".join(f"{results[n]['sim_time_s']:>26.1f}" for n in names))
    return "\n".join(lines)


def draws_main(n: int, duration_s: float | None, as_json: bool, from_s: float = 0.0) -> int:
    per_draw = []
    for draw in range(1, n + 1):
        res = {spec.name: metrics(simulate(spec, duration_s, draw), from_s) for spec in RUNS[:2]}
        res["criteria"] = criteria(res)
        per_draw.append(res)
        print(f"draw {draw}: " + ", ".join(f"{k} {'ok' if ok else 'FAIL'}" for k, ok in res["criteria"].items()),
              file=sys.stderr)
    summary = {}
    for name in ("ours", "comparison"):
        summary[name] = {k: {"median": float(np.median([d[name][k] for d in per_draw])),
                             "max": float(np.max([d[name][k] for d in per_draw]))} for k in REPORTED}
    passed = {k: sum(d["criteria"][k] for d in per_draw) for k in per_draw[0]["criteria"]}
    if as_json:
        print(json.dumps({"draws": n, "summary": summary, "criteria_passed": passed, "per_draw": per_draw}, indent=1))
    else:
        print(f"{'metric':<14}{'ours median':>14}{'ours max':>12}{'comp median':>14}{'comp max':>12}{'paper_ours':>12}")
        for k in REPORTED:
            o, c = summary["ours"][k], summary["comparison"][k]
            print(f"{k:<14}{o['median']:>14.5g}{o['max']:>12.5g}{c['median']:>14.5g}{c['max']:>12.5g}"
                  f"{PAPER['ours'].get(k, math.nan):>12.5g}")
        for k, count in passed.items():
            print(f"{count}/{n}  {k}")
    return 0 if all(count == n for count in passed.values()) else 1


SWEEP_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0)


def sweep_main(duration_s: float | None, from_s: float, as_json: bool, plots: Path | None) -> int:
    """Tracking error against input effort: both laws with their kinetic gains scaled (the PID's kp, ki;
    our k_u, k_r), the kinematic step and everything else as in the Table 1 runs. Our law's defaults are
    the paper's (scale 1); the other scales are a measurement, not a tuning."""
    points = []
    for law in ("ndc", "pid"):
        for f in SWEEP_SCALES:
            m = metrics(simulate(RunSpec(f"{law} x{f:g}", law, gain_scale=f), duration_s), from_s)
            points.append({"law": law, "gain_scale": f, **m})
            print(f"{law} x{f:g}: {m['sim_time_s']:.0f} s simulated", file=sys.stderr)
    if as_json:
        print(json.dumps({"from_s": from_s, "points": points}, indent=1))
    else:
        print(f"{'law':<5}{'scale':>7}" + "".join(f"{k:>14}" for k in METRICS))
        for pt in points:
            print(f"{pt['law']:<5}{pt['gain_scale']:>7g}" + "".join(f"{pt[k]:>14.5g}" for k in METRICS))
    if plots is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        plots.mkdir(parents=True, exist_ok=True)
        fig, axs = plt.subplots(1, 2, figsize=(10, 4.5))
        for law, label in (("ndc", "neural damping, k_u, k_r x scale"), ("pid", "tuned PID, kp, ki x scale")):
            pts = [pt for pt in points if pt["law"] == law]
            for ax, effort in zip(axs, ("mai_tau_r", "mtv_tau_r")):
                ax.plot([pt[effort] for pt in pts], [pt["mae_xe_m"] + pt["mae_ye_m"] for pt in pts], "o-", label=label)
                for pt in pts:
                    ax.annotate(f"x{pt['gain_scale']:g}", (pt[effort], pt["mae_xe_m"] + pt["mae_ye_m"]), fontsize=7)
        for ax, lab in zip(axs, ("MAI tau_r (N m)", "MTV tau_r (N m per step)")):
            ax.set_xlabel(lab), ax.set_ylabel("MAE x_e + MAE y_e (m)"), ax.legend(fontsize=7), ax.grid(alpha=0.3)
        fig.suptitle("seed 003 W1-W10: tracking error against yaw effort (scale 1: the paper's gains / the PID's)")
        out = plots / "seed003-sweep.png"
        fig.savefig(out, dpi=120), plt.close(fig)
        print(f"plot: {out}", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.ship_table1", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the whole path)")
    ap.add_argument("--plots", type=Path, default=None, help="write PNG plots to this folder")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    ap.add_argument("--from", dest="from_s", type=float, default=0.0,
                    help="judge from this simulated second on (default 0: the whole run, as the paper)")
    ap.add_argument("--draws", type=int, default=0,
                    help="instead: our law and the comparison on plant draws 1..N, the distribution of the figures")
    ap.add_argument("--sweep", action="store_true",
                    help="instead: both laws with their kinetic gains x 0.25-4, tracking error against input effort")
    args = ap.parse_args(argv)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        ap.error("--duration must be a positive number of seconds")
    if not (math.isfinite(args.from_s) and args.from_s >= 0.0):
        ap.error("--from must be a non-negative number of seconds")
    if args.draws < 0 or (args.draws and args.plots is not None):
        ap.error("--draws takes a positive count and no --plots")
    if args.sweep and args.draws:
        ap.error("--sweep and --draws are separate runs")
    if args.sweep:
        return sweep_main(args.duration, args.from_s, args.json, args.plots)
    if args.draws:
        return draws_main(args.draws, args.duration, args.json, args.from_s)
    records, results = {}, {}
    for spec in RUNS:
        t0 = time.perf_counter()
        records[spec.name] = simulate(spec, args.duration)
        results[spec.name] = metrics(records[spec.name], args.from_s)
        results[spec.name]["wall_s"] = time.perf_counter() - t0
        r = results[spec.name]
        print(f"{spec.name}: {r['sim_time_s']:.0f} s simulated in {r['wall_s']:.0f} s",
              file=sys.stderr)
    verdict = criteria(results)
    if args.json:
        print(json.dumps({"results": results, "paper": PAPER, "criteria": verdict}, indent=1))
    else:
        print(table(results))
        for k, ok in verdict.items():
            print(f"{'PASS' if ok else 'FAIL'}  {k}")
    if args.plots is not None:
        for p in plot(records, args.plots):
            print(f"plot: {p}", file=sys.stderr)
    return 0 if all(verdict.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
