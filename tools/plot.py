"""auv plot LOG.tlog [--out DIR] [--mission FILE]: the pictures of a run, from its telemetry log.

PNG files named after the log (``run-...-depth.png`` and so on), in ``--out`` (default: beside
the log):

- depth: depth against its set-point (sitl's ground truth, the autopilot's estimate, SP_DEP);
- heading: the same for heading (truth, ATTITUDE.yaw, SP_HDG);
- track: the plan view, north against east from the home position, truth and estimate, with the
  mission's waypoints and their acceptance circles (the mission items in the log, or --mission);
- thrusters: each thruster's command (SERVO_OUTPUT_RAW, -1..1);
- models: the identified models of both loops (tau, K, d, validity: NAMED_VALUE_FLOAT IDH_* and
  IDD_*) and the law each loop runs (LAW_H, LAW_D: 0 fixed, 1 self-tuning, 2 predictive).

Times are the autopilot's boot time and sitl's simulated time, which lockstep makes one clock.
Fault onsets and failsafe actions (the autopilot's STATUSTEXT of severity WARNING or worse, other
than pre-arm refusals) are marked on every time plot. A truncated log (a run killed while
writing) is plotted up to its last whole message, with a warning. matplotlib is the ``plot``
extra: ``pip install 'auvpilot[plot]'``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

os.environ.setdefault("MAVLINK20", "1")          # before mavutil: the autopilot logs MAVLink 2

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from autopilot.guidance.executor import PARAMS as GUIDANCE_PARAMS  # noqa: E402
from autopilot.guidance.geo import LocalFrame  # noqa: E402

from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT  # noqa: E402
from .harness import quat_yaw_rad  # noqa: E402
from .tlog import tlog_messages  # noqa: E402

FIGURES = ("depth", "heading", "track", "thrusters", "models")
MODEL_ROWS = (("tau (s)", "TAU"), ("K", "K"), ("d", "D"), ("validity", "VAL"))
LAW_NAMES = {0: "fixed", 1: "self-tuning", 2: "predictive"}
NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
WPNAV_RADIUS_M = next(p.default for p in GUIDANCE_PARAMS if p.name == "WPNAV_RADIUS")


@dataclass
class Waypoint:
    seq: int
    lat_deg: float
    lon_deg: float
    radius_m: float | None        # None: WPNAV_RADIUS


@dataclass
class RunLog:
    """The series a run's figures are drawn from: name -> rows of floats, first column the time (s)."""
    rows: dict[str, list] = field(default_factory=dict)
    marks: list[tuple[float, str]] = field(default_factory=list)
    waypoints: dict[int, Waypoint] = field(default_factory=dict)
    home: tuple[float, float] | None = None
    wpnav_radius_m: float = WPNAV_RADIUS_M
    warnings: list[str] = field(default_factory=list)

    def add(self, name: str, *values: float) -> None:
        self.rows.setdefault(name, []).append(values)

    def add_waypoint(self, item, degrees_per_unit: float = 1.0) -> None:
        """A mission item to draw if it is a waypoint to fly (not the home entry at seq 0)."""
        home = item.seq == 0 and item.frame in (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)
        if item.command == NAV_WAYPOINT and not home:
            self.waypoints[item.seq] = Waypoint(item.seq, item.x * degrees_per_unit, item.y * degrees_per_unit,
                                                item.param2 if item.param2 > 0 else None)

    def series(self, name: str) -> np.ndarray:
        """Rows of ``name`` as an array (n x columns), empty if the log has none."""
        return np.array(self.rows.get(name, []), dtype=float)


def _text(raw) -> str:
    return (raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)).rstrip("\x00")


def read_run(path: str | os.PathLike) -> RunLog:
    """Everything the figures need from one tlog, in log order."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such log: {path}")
    run = RunLog()
    t_ap = 0.0                                    # the autopilot's latest time: for messages without one
    consumed = 0
    for m in tlog_messages(path, dialect="ardupilotmega"):
        consumed += 8 + len(m.get_msgbuf())
        kind, comp = m.get_type(), m.get_srcComponent()
        if kind == "HIL_STATE_QUATERNION" and comp == SITL_COMPONENT:
            t = m.time_usec * 1e-6
            run.add("truth", t, -m.alt / 1000.0, math.degrees(quat_yaw_rad(m.attitude_quaternion)) % 360.0,
                    m.lat * 1e-7, m.lon * 1e-7)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            run.add_waypoint(m, 1e-7 if kind == "MISSION_ITEM_INT" else 1.0)
        elif comp != AUTOPILOT_COMPONENT:
            continue
        elif kind == "GLOBAL_POSITION_INT":
            t_ap = m.time_boot_ms / 1000.0
            run.add("estimate", t_ap, -m.relative_alt / 1000.0, m.lat * 1e-7, m.lon * 1e-7)
        elif kind == "ATTITUDE":
            t_ap = m.time_boot_ms / 1000.0
            run.add("heading_estimate", t_ap, math.degrees(m.yaw) % 360.0)
        elif kind == "NAMED_VALUE_FLOAT":
            t_ap = m.time_boot_ms / 1000.0
            run.add(_text(m.name), t_ap, m.value)
        elif kind == "SERVO_OUTPUT_RAW":
            pwm = [getattr(m, f"servo{k}_raw") for k in range(1, 17)]
            run.add("servo", m.time_usec * 1e-6, *pwm)
        elif kind == "HOME_POSITION":
            run.home = (m.latitude * 1e-7, m.longitude * 1e-7)
        elif kind == "PARAM_VALUE" and _text(m.param_id) == "WPNAV_RADIUS":
            run.wpnav_radius_m = float(m.param_value)
        elif kind == "STATUSTEXT" and m.severity <= mavlink.MAV_SEVERITY_WARNING:
            text = _text(m.text)
            if not text.startswith("PreArm"):
                run.marks.append((t_ap, text))
    size = path.stat().st_size
    if consumed < size:
        last = max((rows[-1][0] for rows in run.rows.values() if rows), default=0.0)
        run.warnings.append(f"{path}: the last {size - consumed} bytes are not a whole message (a truncated log?); "
                            f"plotted up to its last whole message, t = {last:.1f} s")
    return run


def thruster_commands(run: RunLog) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, commands n x k) from SERVO_OUTPUT_RAW: pwm = 1500 + 400 * command; channels never set are left out."""
    servo = run.series("servo")
    if not len(servo):
        return np.empty(0), np.empty((0, 0))
    used = [k for k in range(1, servo.shape[1]) if np.any(servo[:, k] != 0)]
    return servo[:, 0], (servo[:, used] - 1500.0) / 400.0


def break_wraps(t: np.ndarray, heading_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The heading series with a NaN where it wraps through north, so the line is not drawn across the plot."""
    if len(t) < 2:
        return t, heading_deg
    cut = np.flatnonzero(np.abs(np.diff(heading_deg)) > 180.0) + 1
    return np.insert(t, cut, np.nan), np.insert(heading_deg, cut, np.nan)


def _marks(ax, run: RunLog, label: bool) -> None:
    for t, text in run.marks:
        ax.axvline(t, color="tab:red", linestyle=":", linewidth=1.0)
        if label:
            ax.annotate(text, (t, 1.0), xycoords=("data", "axes fraction"), rotation=90, fontsize=6,
                        va="top", ha="right", color="tab:red")


def _time_figure(plt, run: RunLog, title: str, ylabel: str, lines) -> object | None:
    """One time plot: ``lines`` is [(label, t, y, style)], empty series left out; None if all are empty."""
    lines = [ln for ln in lines if len(ln[1])]
    if not lines:
        return None
    fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
    for label, t, y, style in lines:
        ax.plot(t, y, style, label=label, linewidth=1.2)
    _marks(ax, run, label=True)
    ax.set(title=title, xlabel="time (s)", ylabel=ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def figures(run: RunLog) -> dict:
    """name -> matplotlib Figure, for each figure the log has data for."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    truth, est = run.series("truth"), run.series("estimate")
    hdg, sp_dep, sp_hdg = run.series("heading_estimate"), run.series("SP_DEP"), run.series("SP_HDG")
    empty = np.empty(0)
    def col(a, k):
        return (a[:, k] if len(a) else empty)
    out = {}
    out["depth"] = _time_figure(plt, run, "Depth", "depth (m, down)", [
        ("truth", col(truth, 0), col(truth, 1), "-"), ("estimate", col(est, 0), col(est, 1), "-"),
        ("set-point", col(sp_dep, 0), col(sp_dep, 1), "--")])
    if out["depth"] is not None:
        out["depth"].axes[0].invert_yaxis()
    out["heading"] = _time_figure(plt, run, "Heading", "heading (deg)", [
        ("truth", *break_wraps(col(truth, 0), col(truth, 2)), "-"),
        ("estimate", *break_wraps(col(hdg, 0), col(hdg, 1)), "-"),
        ("set-point", *break_wraps(col(sp_hdg, 0), col(sp_hdg, 1)), "--")])
    if out["heading"] is not None:
        out["heading"].axes[0].set_ylim(0.0, 360.0)
    out["track"] = _track_figure(plt, run, truth, est)
    t, commands = thruster_commands(run)
    out["thrusters"] = _time_figure(plt, run, "Thruster commands", "command (-1..1)",
                                    [(f"T{k + 1}", t, commands[:, k], "-") for k in range(commands.shape[1])])
    out["models"] = _models_figure(plt, run)
    return {name: fig for name, fig in out.items() if fig is not None}


def _track_figure(plt, run: RunLog, truth: np.ndarray, est: np.ndarray):
    if not len(truth) and not len(est):
        return None
    origin = run.home or ((truth[0, 3], truth[0, 4]) if len(truth) else (est[0, 2], est[0, 3]))
    frame = LocalFrame(*origin)
    fig, ax = plt.subplots(figsize=(7, 7), layout="constrained")
    for label, rows, lat_col in (("truth", truth, 3), ("estimate", est, 2)):
        if len(rows):
            ne = np.array([frame.to_ned(lat, lon) for lat, lon in rows[:, lat_col:lat_col + 2]])
            ax.plot(ne[:, 1], ne[:, 0], "-", label=label, linewidth=1.2)
    if run.waypoints:
        wps = [run.waypoints[s] for s in sorted(run.waypoints)]
        ne = np.array([frame.to_ned(w.lat_deg, w.lon_deg) for w in wps])
        ax.plot(ne[:, 1], ne[:, 0], "k^", label="waypoints")
        for w, (n, e) in zip(wps, ne, strict=False):
            ax.add_patch(plt.Circle((e, n), w.radius_m or run.wpnav_radius_m, fill=False, linestyle="--",
                                    color="0.4", linewidth=0.8))
            ax.annotate(str(w.seq), (e, n), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set(title="Track (plan view)", xlabel="east (m)", ylabel="north (m)", aspect="equal")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def _models_figure(plt, run: RunLog):
    rows = [(title, [(loop, run.series(f"{prefix}_{key}")) for loop, prefix in (("heading", "IDH"), ("depth", "IDD"))])
            for title, key in MODEL_ROWS]
    rows.append(("law", [("heading", run.series("LAW_H")), ("depth", run.series("LAW_D"))]))
    rows = [(title, [(loop, s) for loop, s in series if len(s)]) for title, series in rows]
    rows = [r for r in rows if r[1]]
    if not rows:
        return None
    fig, axes = plt.subplots(len(rows), 1, figsize=(9, 2.0 * len(rows) + 0.6), sharex=True, squeeze=False,
                             layout="constrained")
    for ax, (title, series) in zip(axes[:, 0], rows, strict=False):
        for loop, s in series:
            style = {"drawstyle": "steps-post"} if title == "law" else {}
            ax.plot(s[:, 0], s[:, 1], label=loop, linewidth=1.2, **style)
        if title == "law":
            ax.set_yticks(list(LAW_NAMES), list(LAW_NAMES.values()))
        ax.set_ylabel(title)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
        _marks(ax, run, label=False)
    axes[0, 0].set_title("Identified models and active laws")
    axes[-1, 0].set_xlabel("time (s)")
    return fig


def write_plots(tlog: str | os.PathLike, out_dir: str | os.PathLike | None = None, mission=None) -> tuple[list, list]:
    """Write the PNGs of ``tlog``; returns (paths written, warnings). ``mission``: MISSION_ITEM-like
    items to draw when the log has none (a mission file's items)."""
    import matplotlib.pyplot as plt

    tlog = Path(tlog)
    run = read_run(tlog)
    if mission and not run.waypoints:
        for it in mission:
            run.add_waypoint(it)
    out = Path(out_dir) if out_dir is not None else tlog.parent
    out.mkdir(parents=True, exist_ok=True)
    written = []
    figs = figures(run)
    for name in FIGURES:
        if name not in figs:
            run.warnings.append(f"{tlog}: nothing to draw for the {name} figure")
            continue
        path = out / f"{tlog.stem}-{name}.png"
        figs[name].savefig(path, dpi=110)
        plt.close(figs[name])
        written.append(path)
    return written, run.warnings


def require_matplotlib() -> None:
    """Raise ImportError with the install hint when the plot extra is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ImportError("plots need matplotlib: pip install 'auvpilot[plot]'") from None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="auv plot", description=__doc__.split("\n\n")[0])
    p.add_argument("log", help="a MAVLink telemetry log (.tlog)")
    p.add_argument("--out", default=None, metavar="DIR", help="where the PNGs go (default: beside the log)")
    p.add_argument("--mission", default=None, metavar="FILE",
                   help="draw this mission's waypoints (.waypoints or .plan) when the log carries none")
    args = p.parse_args(argv)
    try:
        require_matplotlib()
        mission = None
        if args.mission:
            from .mavclient import load_mission_file
            mission = load_mission_file(args.mission)
        written, warnings = write_plots(args.log, args.out, mission)
    except (ImportError, OSError, ValueError) as exc:
        print(f"auv plot: {exc}", file=sys.stderr)
        return 2
    for w in warnings:
        print(f"auv plot: warning: {w}", file=sys.stderr)
    for path in written:
        print(path)
    return 0 if written else 1


if __name__ == "__main__":
    sys.exit(main())
