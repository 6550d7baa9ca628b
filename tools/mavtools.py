"""The `auv` tools for people: talk to a running autopilot over MAVLink.

    auv mission upload FILE | download FILE | clear
    auv param list [PATTERN] | get NAME | set NAME VALUE | save FILE | load FILE
    auv mode NAME            (MANUAL STABILIZE ALT_HOLD AUTO GUIDED SURFACE POSHOLD SURFTRAK ICE_RETURN)
    auv arm | auv disarm
    auv watch [--count N | --seconds S] [--json]

Each connects with ``--connect`` (a pymavlink connection string; default
udpin:127.0.0.1:14550, where the autopilot's default --gcs output goes) and
waits ``--timeout`` seconds for the autopilot's heartbeat. Exit codes: 0 done,
1 the vehicle refused (the reason is printed), 2 nothing answered or a bad
file or argument.

Mission files are QGC WPL 110 (MAVProxy's `wp save`/`wp load`), read with
pymavlink's mavwp and uploaded line for line: a seq 0 home line
(`0 1 0 16 ...`, MAV_FRAME_GLOBAL) is stored and never flown
(docs/MISSIONS.md); or QGroundControl's `.plan` (JSON, tools/qgcplan.py), whose
plannedHomePosition becomes that home line. Parameter files are `NAME VALUE` lines (.param).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import sys
import time

from .mavclient import (
    DEFAULT_CONNECTION,
    MODE_NAMES,
    MODES,
    MavutilLink,
    NoVehicle,
    Refused,
    VehicleClient,
    load_mission_file,
    save_mission_file,
)

TOOLS = ("mission", "param", "mode", "arm", "disarm", "watch")

# The adaptive layer's supervisor streams the active law per loop under these
# NAMED_VALUE_FLOAT names (0 fixed PID, 1 self-tuning, 2 predictive).
CONTROLLER_VALUES = {"CTL_HDG": "heading", "CTL_DEP": "depth"}
CONTROLLER_NAMES = {0: "fixed", 1: "self-tuning", 2: "predictive"}


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--connect", default=DEFAULT_CONNECTION, metavar="CONN",
                   help=f"pymavlink connection string (default {DEFAULT_CONNECTION})")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the autopilot (default 5)")


def register(sub) -> None:
    """Add the tools as `auv` subcommands (``sub`` from ArgumentParser.add_subparsers)."""
    p = sub.add_parser("mission", help="upload, download or clear the mission (QGC WPL 110 or .plan file)")
    msub = p.add_subparsers(dest="action", required=True)
    for action, helptext in (("upload", "upload FILE"), ("download", "download into FILE")):
        a = msub.add_parser(action, help=helptext)
        a.add_argument("file")
        _common(a)
    _common(msub.add_parser("clear", help="clear the mission"))

    p = sub.add_parser("param", help="list, get, set, save or load parameters")
    psub = p.add_subparsers(dest="action", required=True)
    a = psub.add_parser("list", help="every parameter (optionally matching a shell PATTERN, e.g. 'WPNAV_*')")
    a.add_argument("pattern", nargs="?", default="*")
    _common(a)
    a = psub.add_parser("get", help="one parameter")
    a.add_argument("name")
    _common(a)
    a = psub.add_parser("set", help="set one parameter")
    a.add_argument("name")
    a.add_argument("value", type=float)
    _common(a)
    for action, helptext in (("save", "write every parameter to FILE (NAME VALUE)"),
                             ("load", "set the parameters in FILE (NAME VALUE; unknown names skipped)")):
        a = psub.add_parser(action, help=helptext)
        a.add_argument("file")
        _common(a)

    p = sub.add_parser("mode", help="change the flight mode")
    p.add_argument("name", help=" ".join(n for n in MODES if n not in ("ACRO", "CIRCLE")))
    _common(p)
    _common(sub.add_parser("arm", help="arm the thrusters"))
    _common(sub.add_parser("disarm", help="disarm the thrusters"))
    p = sub.add_parser("watch", help="a live one-screen view of the vehicle")
    bound = p.add_mutually_exclusive_group()
    bound.add_argument("--count", type=int, default=None, help="stop after N screens")
    bound.add_argument("--seconds", type=float, default=None, help="stop after S seconds")
    p.add_argument("--rate", type=float, default=2.0, help="screens per second (default 2)")
    p.add_argument("--json", action="store_true", help="one JSON object per screen instead of text")
    _common(p)


def main(argv: list[str] | None = None) -> int:
    """``auv TOOL ...`` for one of TOOLS (argv starts with the tool's name); returns the exit code."""
    parser = argparse.ArgumentParser(prog="auv", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    register(parser.add_subparsers(dest="tool", required=True))
    return run(parser.parse_args(sys.argv[1:] if argv is None else argv))


def run(args) -> int:
    """Run the tool named by ``args.tool`` (parsed by ``register``'s parsers)."""
    link = None
    try:
        link = MavutilLink(args.connect)
        client = VehicleClient(link, timeout_s=args.timeout)
        client.wait_heartbeat(args.timeout)
        return _RUN[args.tool](client, args)
    except NoVehicle as exc:
        print(f"auv {args.tool}: {exc} on {args.connect} (is the autopilot running, with --gcs pointing here?)",
              file=sys.stderr)
        return 2
    except Refused as exc:
        print(f"auv {args.tool}: {exc}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as exc:
        print(f"auv {args.tool}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        if link is not None:
            link.close()


# ----------------------------------------------------------------------------- tools
def _mission(client: VehicleClient, args) -> int:
    if args.action == "upload":
        items = load_mission_file(args.file)
        client.mission_upload(items)
        print(f"uploaded {len(items)} items from {args.file}")
    elif args.action == "download":
        items = client.mission_download()
        save_mission_file(args.file, items)
        print(f"downloaded {len(items)} items into {args.file}")
    else:
        client.mission_clear()
        print("mission cleared")
    return 0


def _fmt(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:.7g}"


def _param(client: VehicleClient, args) -> int:
    from autopilot.params import ParamError, format_param_text, from_real32, parse_param_text

    if args.action == "list":
        values = client.param_list(timeout_s=max(args.timeout, 10.0))
        for name, value in values.items():
            if fnmatch.fnmatchcase(name, args.pattern.upper()):
                print(f"{name:<16} {_fmt(value)}")
    elif args.action == "get":
        print(f"{args.name.upper():<16} {_fmt(client.param_get(args.name.upper()))}")
    elif args.action == "set":
        stored = client.param_set(args.name.upper(), args.value)
        print(f"{args.name.upper():<16} {_fmt(stored)}")
    elif args.action == "save":
        values = client.param_list(timeout_s=max(args.timeout, 10.0))
        text = format_param_text({n: from_real32(v) for n, v in values.items()},
                                 header=f"auv param save: {len(values)} parameters")
        with open(args.file, "w", encoding="utf-8") as f:
            f.write(text)
        print(f"saved {len(values)} parameters into {args.file}")
    else:
        try:
            with open(args.file, encoding="utf-8") as f:
                lines = parse_param_text(f.read(), args.file)
        except ParamError as exc:
            raise ValueError(str(exc)) from None
        current = client.param_list(timeout_s=max(args.timeout, 10.0))
        changed, same, unknown, refused = 0, 0, [], []
        for line in lines:
            if line.name not in current:
                unknown.append(line.name)
                continue
            if _same32(current[line.name], line.value):
                same += 1
                continue
            try:
                client.param_set(line.name, line.value)
                changed += 1
            except Refused as exc:
                refused.append(str(exc))
        print(f"loaded {args.file}: {changed} changed, {same} unchanged, {len(unknown)} unknown"
              + (f" ({' '.join(unknown[:10])}{' ...' if len(unknown) > 10 else ''})" if unknown else "")
              + (f", {len(refused)} refused" if refused else ""))
        for r in refused:
            print(f"  {r}", file=sys.stderr)
        return 1 if refused else 0
    return 0


def _same32(a: float, b: float) -> bool:
    import struct
    return struct.pack("<f", a) == struct.pack("<f", b)


def _mode(client: VehicleClient, args) -> int:
    client.set_mode(args.name)
    print(f"mode {args.name.upper()}")
    return 0


def _arm(client: VehicleClient, args) -> int:
    client.arm()
    print("armed")
    return 0


def _disarm(client: VehicleClient, args) -> int:
    client.disarm()
    print("disarmed")
    return 0


# ----------------------------------------------------------------------------- watch
def snapshot(client: VehicleClient) -> dict:
    """What `auv watch` shows, from the client's latest messages."""
    hb = client.latest.get("HEARTBEAT")
    pos = client.latest.get("GLOBAL_POSITION_INT")
    hud = client.latest.get("VFR_HUD")
    att = client.latest.get("ATTITUDE")
    cur = client.latest.get("MISSION_CURRENT")
    out = {"mode": None, "armed": None, "depth_m": None, "heading_deg": None, "lat_deg": None, "lon_deg": None,
           "speed_m_s": None, "mission_seq": None, "controller": {}, "faults": [], "named_values": {}}
    if hb is not None:
        out["mode"] = MODE_NAMES.get(hb.custom_mode, str(hb.custom_mode))
        out["armed"] = bool(hb.base_mode & 128)               # MAV_MODE_FLAG_SAFETY_ARMED
    if pos is not None:
        out["depth_m"] = -pos.relative_alt / 1000.0           # ArduSub: depth is negative altitude
        out["lat_deg"], out["lon_deg"] = pos.lat * 1e-7, pos.lon * 1e-7
        out["heading_deg"] = pos.hdg / 100.0 if pos.hdg != 65535 else None
    if hud is not None:
        out["speed_m_s"] = hud.airspeed                       # surge through the water
        if out["depth_m"] is None:
            out["depth_m"] = -hud.alt
    if out["heading_deg"] is None and att is not None:
        out["heading_deg"] = math.degrees(att.yaw) % 360.0
    if cur is not None:
        out["mission_seq"] = cur.seq
    for name, loop in CONTROLLER_VALUES.items():
        if name in client.named_values:
            out["controller"][loop] = CONTROLLER_NAMES.get(int(client.named_values[name]), "?")
    out["named_values"] = dict(client.named_values)
    out["faults"] = [t for sev, t in client.statustexts if sev <= 4][-5:]   # MAV_SEVERITY_WARNING or worse
    return out


def render(s: dict) -> str:
    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    ctl = ", ".join(f"{k} {v}" for k, v in s["controller"].items()) or "fixed (no CTL_* values)"
    nv = "  ".join(f"{k}={v:.4g}" for k, v in sorted(s["named_values"].items()))
    lines = [
        f"mode {s['mode'] or '-'}   {'ARMED' if s['armed'] else 'disarmed' if s['armed'] is not None else '-'}"
        f"   mission item {f(s['mission_seq'], 'd')}",
        f"depth {f(s['depth_m'], '.2f')} m   heading "
        f"{f(None if s['heading_deg'] is None else round(s['heading_deg'], 1) % 360.0, '.1f')} deg   "
        f"speed {f(s['speed_m_s'], '.2f')} m/s",
        f"position {f(s['lat_deg'], '.7f')} {f(s['lon_deg'], '.7f')}",
        f"controller {ctl}",
        f"values {nv or '-'}",
        "faults " + (" | ".join(s["faults"]) if s["faults"] else "none"),
    ]
    return "\n".join(lines)


def _watch(client: VehicleClient, args) -> int:
    tty = sys.stdout.isatty() and not args.json
    period = 1.0 / max(args.rate, 0.1)
    start = time.monotonic()
    screens = 0
    next_screen = start
    while True:
        now = time.monotonic()
        if args.seconds is not None and now - start >= args.seconds:
            break
        if args.count is not None and screens >= args.count:
            break
        if now >= next_screen:
            next_screen += period
            if client.heartbeat_at is not None and now - client.heartbeat_at > 3.0:
                raise NoVehicle("the autopilot's heartbeat stopped")
            s = snapshot(client)
            if args.json:
                print(json.dumps(s), flush=True)
            else:
                print(("\x1b[H\x1b[2J" if tty else "") + render(s) + ("" if tty else "\n"), flush=True)
            screens += 1
            continue
        client.recv(min(next_screen - now, 0.1))
    return 0


_RUN = {"mission": _mission, "param": _param, "mode": _mode, "arm": _arm, "disarm": _disarm, "watch": _watch}
