"""`auv ident LOG [--loop heading|depth|both] [--sample 0.5]`: offline identification (seed 001 section 7.1.1).

Reads a MAVLink .tlog, resamples it at the adaptive period and prints, for
each loop, the residual variance and the identified tau and K for every
delay d = 0..9 and the chosen model, in the form of seed 001 Tables 2-5.

From the log (time base: the messages' time_boot_ms, or the tlog stamps if
no message carries one):
- heading: ATTITUDE.yaw (rad, unwrapped, in degrees) and ATTITUDE.yawspeed
  (rad/s, in deg/s), so K is in deg/s per control unit as in the paper;
- depth: -GLOBAL_POSITION_INT.relative_alt / 1000 (m, down) and
  GLOBAL_POSITION_INT.vz / 100 (m/s, down);
- the control quantities: NAMED_VALUE_FLOAT "U_HDG" and "U_DEP"
  (autopilot.adaptive.telemetry), held between messages and averaged over
  each sample period (the zero-order hold the discrete models assume).

Methods per loop (the identification study, docs/REFERENCES.md): the paper's angle ARX
(eq. 43, to compare), the rate ARX and an output-error fit; for depth also
the two-b ARX, with the residual buoyancy (section 7.1.2) taken out of the
input first. The chosen model is the output-error fit when its delay agrees
with the rate ARX's (which the notes found right in every run), otherwise
the rate ARX's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from autopilot.adaptive.batch import (
    DEFAULT_DELAYS,
    DelayScan,
    ModelFit,
    fit_angle_arx,
    fit_angle_arx2b,
    fit_output_error,
    fit_rate_arx,
    scan_delays,
)
from autopilot.adaptive.buoyancy import BuoyancyEstimate, residual_buoyancy
from autopilot.adaptive.models import DEG_PER_RAD
from autopilot.adaptive.telemetry import U_DEP, U_HDG

from .tlog import tlog_messages

LOOPS = ("heading", "depth")
METHOD_TITLES = {
    "angle_arx": "Paper's angle ARX (seed 001 eq. 43, tau/K by eqs. 46-47)",
    "angle_arx2b": "Two-b angle ARX (exact hold form)",
    "rate_arx": "Rate ARX r_k = a r_k-1 + b u_k-1-d",
    "output_error": "Output-error fit (simulation error)",
}


@dataclass
class IdentReport:
    loop: str
    sample_s: float
    n: int
    scans: dict[str, DelayScan]
    chosen: ModelFit
    buoyancy: BuoyancyEstimate | None = None
    notes: list[str] = field(default_factory=list)


def identify_arrays(t, y, rate, u, *, loop: str = "heading", sample_s: float = 0.5,
                    delays: Sequence[int] = DEFAULT_DELAYS, y_sigma: float | None = None,
                    rate_sigma: float | None = None) -> IdentReport:
    """Identify one loop from uniformly sampled arrays in model units.

    ``t`` (s, spacing ``sample_s``), ``y`` (deg or m), ``rate`` (deg/s or m/s),
    ``u`` (control units, held over [t_k, t_k+1)). For the depth loop the
    residual buoyancy is estimated from the stationary stretches and taken
    out of u (u_f = u + g, seed 001 eq. 55); without one, the output-error fit
    estimates a constant input bias instead.
    """
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {LOOPS}, got {loop!r}")
    t, y, rate, u = (np.asarray(a, dtype=float) for a in (t, y, rate, u))
    if not (t.shape == y.shape == rate.shape == u.shape) or t.ndim != 1:
        raise ValueError("t, y, rate and u must be 1-D arrays of equal length")
    if not np.all(np.isfinite(np.concatenate([t, y, rate, u]))):
        raise ValueError("the arrays hold non-finite values")
    if len(t) < 3 * (max(delays) + 4):
        raise ValueError(f"{len(t)} samples are too few to scan delays up to {max(delays)}")
    dts = np.diff(t)
    if np.any(np.abs(dts - sample_s) > 1e-6 * max(1.0, sample_s)):
        raise ValueError(f"samples are not uniformly spaced at {sample_s} s")
    notes: list[str] = []
    buoy = None
    u_in = u
    oe_bias = False
    if loop == "depth":
        ref = _section_start(y, rate, rate_max=0.02)
        buoy = residual_buoyancy(t, u, y, rate, ref)
        if buoy is not None:
            u_in = u + buoy.g
            notes.append(f"residual buoyancy: mean hold control U = {buoy.u_hold:.4g} over {buoy.duration_s:.0f} s, "
                         f"g = {buoy.g:.4g} (u_f = u + g)")
        else:
            oe_bias = True
            notes.append("no stationary depth hold found: the output-error fit estimates the input bias")
    # noise levels for fusing angle and rate in the output-error fit: from the ARX residuals if not given
    scans: dict[str, DelayScan] = {}
    scans["angle_arx"] = scan_delays(fit_angle_arx, y, u_in, sample_s=sample_s, delays=delays)
    if loop == "depth":
        scans["angle_arx2b"] = scan_delays(fit_angle_arx2b, y, u_in, sample_s=sample_s, delays=delays)
    scans["rate_arx"] = scan_delays(fit_rate_arx, rate, u_in, sample_s=sample_s, delays=delays)
    r_sig = rate_sigma if rate_sigma is not None else math.sqrt(max(scans["rate_arx"].best.residual_var, 1e-12))
    if y_sigma is None:
        # white noise of sigma on y leaves (1 + a1^2 + a2^2) sigma^2 in the angle ARX residual
        ab = scans["angle_arx"].best
        gain = 1.0 + ab.coeffs["a1"] ** 2 + ab.coeffs["a2"] ** 2
        y_sigma = math.sqrt(max(ab.residual_var / gain, 1e-18))
    y_sig = y_sigma
    scans["output_error"] = scan_delays(fit_output_error, y, u_in, sample_s=sample_s, delays=delays, rate=rate,
                                        y_sigma=y_sig, rate_sigma=r_sig, input_bias=oe_bias)
    oe, ra = scans["output_error"].best, scans["rate_arx"].best
    chosen = oe if oe.delay_steps == ra.delay_steps and math.isfinite(oe.tau_s) else ra
    if chosen is ra:
        notes.append(f"output-error delay {oe.delay_steps} differs from the rate ARX's {ra.delay_steps}: "
                     "rate ARX chosen")
    return IdentReport(loop, sample_s, len(t), scans, chosen, buoy, notes)


def _section_start(depth: np.ndarray, rate: np.ndarray, rate_max: float) -> np.ndarray:
    """A stand-in reference: the depth at the start of each run of |rate| <= rate_max."""
    ref = np.empty_like(depth)
    start = None
    for k in range(len(depth)):
        if abs(rate[k]) <= rate_max:
            start = depth[k] if start is None else start
        else:
            start = None
        ref[k] = depth[k] if start is None else start
    return ref


# -- log reading -------------------------------------------------------------------------------

@dataclass
class LogSeries:
    heading: tuple[np.ndarray, np.ndarray, np.ndarray]     # t, yaw_rad, yawspeed_rad_s
    depth: tuple[np.ndarray, np.ndarray, np.ndarray]       # t, depth_m, depth_rate_m_s
    u_hdg: tuple[np.ndarray, np.ndarray]
    u_dep: tuple[np.ndarray, np.ndarray]


def read_tlog(path: str) -> LogSeries:
    """The series ident needs from a .tlog (times in s)."""
    att, gpi, uh, ud = [], [], [], []
    for m in tlog_messages(path, ["ATTITUDE", "GLOBAL_POSITION_INT", "NAMED_VALUE_FLOAT"]):
        times = (getattr(m, "time_boot_ms", 0) / 1000.0, float(getattr(m, "_timestamp", 0.0)))
        kind = m.get_type()
        if kind == "ATTITUDE":
            att.append((*times, m.yaw, m.yawspeed))
        elif kind == "GLOBAL_POSITION_INT":
            gpi.append((*times, -m.relative_alt / 1000.0, m.vz / 100.0))
        else:
            name = m.name.decode() if isinstance(m.name, bytes) else m.name
            name = name.rstrip("\x00")
            if name == U_HDG:
                uh.append((*times, m.value))
            elif name == U_DEP:
                ud.append((*times, m.value))

    # one time base for the whole log: the autopilot's boot time (simulated time in lockstep runs)
    # unless no message carries it, then the tlog's receive stamps
    use_boot = any(r[0] > 0.0 for rows in (att, gpi, uh, ud) for r in rows)

    def cols(rows, n):
        a = np.array(rows, dtype=float).reshape(-1, n + 2)
        a = np.delete(a, 1 if use_boot else 0, axis=1)
        order = np.argsort(a[:, 0], kind="stable")
        return tuple(a[order, i] for i in range(n + 1))
    return LogSeries(cols(att, 2), cols(gpi, 2), cols(uh, 1), cols(ud, 1))


def resample(t_meas, y, rate, t_u, u, sample_s: float, angular: bool = False):
    """Uniform (t, y, rate, u): y and rate interpolated (angles unwrapped first), u the mean
    of the held control over each [t_k, t_k + T)."""
    t_meas, y, rate, t_u, u = (np.asarray(a, dtype=float) for a in (t_meas, y, rate, t_u, u))
    if len(t_meas) < 2 or len(t_u) < 1:
        raise ValueError("too few measurements or control samples to resample")
    if angular:
        y = np.unwrap(y)
    t0 = max(t_meas[0], t_u[0])
    t1 = min(t_meas[-1], t_u[-1] + sample_s)
    n = int(math.floor((t1 - t0) / sample_s)) + 1
    if n < 2:
        raise ValueError("the measurements and the control quantity do not overlap in time")
    if n > 10_000_000:
        raise ValueError(f"{t1 - t0:.3g} s at {sample_s} s is too long a record: mixed time bases?")
    t = t0 + sample_s * np.arange(n)
    y_s = np.interp(t, t_meas, y)
    r_s = np.interp(t, t_meas, rate)
    # cumulative integral of the held control: piecewise linear, so interp is exact
    knots = np.concatenate([t_u, [max(t_u[-1], t[-1]) + 2 * sample_s]])
    cum = np.concatenate([[0.0], np.cumsum(u * np.diff(knots))])
    c = np.interp(np.concatenate([t, [t[-1] + sample_s]]), knots, cum)
    u_s = np.diff(c) / sample_s
    return t, y_s, r_s, u_s


def identify_log(path: str, loops: Sequence[str] = LOOPS, sample_s: float = 0.5,
                 delays: Sequence[int] = DEFAULT_DELAYS) -> list[IdentReport]:
    series = read_tlog(path)
    reports = []
    for loop in loops:
        if loop == "heading":
            (tm, y, r), (tu, u) = series.heading, series.u_hdg
            name = U_HDG
        else:
            (tm, y, r), (tu, u) = series.depth, series.u_dep
            name = U_DEP
        if len(tm) < 2 or len(tu) < 1:
            need = "ATTITUDE" if loop == "heading" else "GLOBAL_POSITION_INT"
            raise ValueError(f"{path}: no {loop} data (need {need} and NAMED_VALUE_FLOAT {name})")
        t, ys, rs, us = resample(tm, y, r, tu, u, sample_s, angular=(loop == "heading"))
        if loop == "heading":
            ys, rs = ys * DEG_PER_RAD, rs * DEG_PER_RAD
        reports.append(identify_arrays(t, ys, rs, us, loop=loop, sample_s=sample_s, delays=delays))
    return reports


# -- output ------------------------------------------------------------------------------------

def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "nan"
    return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"


def format_report(rep: IdentReport) -> str:
    units = ("deg", "deg/s per unit") if rep.loop == "heading" else ("m", "m/s per unit")
    lines = [f"{rep.loop} loop: {rep.n} samples at {rep.sample_s:g} s ({rep.n * rep.sample_s:g} s); "
             f"y in {units[0]}, K in {units[1]}"]
    lines += ["  " + n for n in rep.notes]
    for method, scan in rep.scans.items():
        ds = [f.delay_steps for f in scan.fits]
        w = 11
        lines.append("")
        lines.append(METHOD_TITLES.get(method, method))
        lines.append(f"{'Delay time d':<24}" + "".join(f"{d:>{w}}" for d in ds))
        lines.append(f"{'Residual variance V(n)':<24}" + "".join(f"{_fmt(f.residual_var):>{w}}" for f in scan.fits))
        lines.append(f"{'Time constant tau (s)':<24}" + "".join(f"{_fmt(f.tau_s):>{w}}" for f in scan.fits))
        lines.append(f"{'Steady state gain K':<24}" + "".join(f"{_fmt(f.K):>{w}}" for f in scan.fits))
        b = scan.best
        co = ", ".join(f"{k} = {_fmt(v)}" for k, v in b.coeffs.items())
        lines.append(f"  least variance at d = {b.delay_steps} ({b.delay_s:g} s): {co}, "
                     f"tau = {_fmt(b.tau_s)} s, K = {_fmt(b.K)}")
    c = rep.chosen
    lines.append("")
    lines.append(f"chosen ({c.method}): G(s) = {_fmt(c.K)} / ({_fmt(c.tau_s)} s + 1) / s * e^(-{c.delay_s:g} s)")
    return "\n".join(lines)


def report_json(rep: IdentReport) -> dict:
    c = rep.chosen
    out = {"loop": rep.loop, "samples": rep.n, "sample_s": rep.sample_s, "method": c.method,
           "delay_steps": c.delay_steps, "delay_s": c.delay_s, "tau_s": c.tau_s, "K": c.K,
           "scans": {m: [{"d": f.delay_steps, "residual_var": f.residual_var, "tau_s": f.tau_s, "K": f.K}
                         for f in s.fits] for m, s in rep.scans.items()}}
    if rep.buoyancy is not None:
        out["buoyancy_g"] = rep.buoyancy.g
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="auv ident", description="Identify the heading / depth loops from a .tlog "
                                 "(seed 001 Tables 2-5)")
    ap.add_argument("log", help="MAVLink telemetry log (.tlog)")
    ap.add_argument("--loop", choices=("heading", "depth", "both"), default="both")
    ap.add_argument("--sample", type=float, default=0.5, help="sample period in s (default 0.5)")
    ap.add_argument("--max-delay", type=int, default=9, help="largest delay d in samples (default 9)")
    ap.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    args = ap.parse_args(argv)
    if not (args.sample > 0):
        print("auv ident: --sample must be positive", file=sys.stderr)
        return 2
    loops = LOOPS if args.loop == "both" else (args.loop,)
    try:
        reports = identify_log(args.log, loops, args.sample, range(args.max_delay + 1))
    except (OSError, ValueError) as exc:
        print(f"auv ident: {exc}", file=sys.stderr)
        return 1
    for i, rep in enumerate(reports):
        if i:
            print()
        print(format_report(rep))
    if args.json:
        print(json.dumps({"ok": True, "loops": [report_json(r) for r in reports]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
