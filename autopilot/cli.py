"""auv-autopilot: the flight-side program."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from pathlib import Path

from . import shell
from .app import Autopilot, all_param_defs
from .control.allocation import load_frame
from .files import PARAMS_DIR
from .links.udp import MavlinkUdp, load_signing_key, parse_address
from .params import ParamError, ParamRegistry, load_yaml_defaults

# The autopilot's own vehicle descriptions (geometry, limits, nominal model): never the simulator's plant files.
FRAME_DIR = PARAMS_DIR / "frames"


def default_state_dir() -> Path:
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "auvpilot"


def parse_param(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r} is not NAME=VALUE")
    return name.strip(), value.strip()


def parse_speed(text: str) -> float:
    """--speed N|max: a positive factor, or max (inf)."""
    try:
        value = math.inf if text == "max" else float(text)
    except ValueError:
        value = math.nan
    if not 0 < value <= math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number or max")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv-autopilot", description=__doc__)
    p.add_argument("--sim", type=parse_address, default=("127.0.0.1", 14560),
                   help="sitl's sim-link address, default 127.0.0.1:14560")
    p.add_argument("--gcs", type=parse_address, action="append", default=None,
                   help="send telemetry to this ground station HOST:PORT; repeatable (default 127.0.0.1:14550)")
    p.add_argument("--gcs-px4", type=parse_address, action="append", default=[], metavar="HOST:PORT",
                   help="a ground station that reads modes the PX4 way (MAVSDK: telemetry.flight_mode): like --gcs, "
                        "with HEARTBEAT.custom_mode in PX4's numbering; repeatable (docs/CLIENTS.md)")
    p.add_argument("--gcs-bind", type=parse_address, default=("127.0.0.1", 0),
                   help="address the ground-station socket binds (default: any free loopback port)")
    p.add_argument("--vehicle", default="arctic",
                   help="this vehicle's own description (frame and nominal model): a name under params/frames/ "
                        "or a YAML path")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock instead of lockstep")
    p.add_argument("--speed", type=parse_speed, default=None, metavar="N|max",
                   help="lockstep paced at N times real time (default 1, as a vehicle): a frame is handled no "
                        "earlier than its time; max: as fast as sitl sends them")
    p.add_argument("--param", type=parse_param, action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter default for this run; repeatable")
    p.add_argument("--defaults", default=str(PARAMS_DIR / "autopilot.yaml"),
                   help="YAML file of parameter defaults (default params/autopilot.yaml)")
    p.add_argument("--state-dir", default=None,
                   help="where the user's parameters and the mission are kept (default $XDG_STATE_HOME/auvpilot)")
    p.add_argument("--signing-key", metavar="FILE", default=None,
                   help="MAVLink 2 signing on the ground-station link: FILE holds the 32-byte key, or a passphrase "
                        "(hashed with SHA-256 as MAVProxy's 'signing key' does). Unsigned packets other than "
                        "HEARTBEAT are refused and counted")
    p.add_argument("--stats-json", action="store_true",
                   help="at exit, print the scheduler's task figures and cycle times as one JSON line")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    gcs_outputs = (args.gcs or ([] if args.gcs_px4 else [("127.0.0.1", 14550)])) + args.gcs_px4
    if args.realtime and args.speed is not None:
        print("auv-autopilot: --speed paces lockstep; --realtime runs on the wall clock (choose one)", file=sys.stderr)
        return 2
    params = ParamRegistry(all_param_defs())
    state_dir = Path(args.state_dir) if args.state_dir else default_state_dir()
    try:
        state_dir.mkdir(parents=True, exist_ok=True)
        if args.defaults:
            load_yaml_defaults(params, args.defaults)
        params.set_defaults(dict(args.param), "--param")
    except (ParamError, OSError) as exc:
        print(f"auv-autopilot: {exc}", file=sys.stderr)
        return 2
    vehicle = Path(args.vehicle) if args.vehicle.endswith((".yaml", ".yml")) else FRAME_DIR / f"{args.vehicle}.yaml"
    try:
        frame = load_frame(vehicle)
        sim = MavlinkUdp(("127.0.0.1", 0), [args.sim])
        sim.accept_only_output()
        gcs = MavlinkUdp(args.gcs_bind, gcs_outputs)
        if args.signing_key:
            gcs.setup_signing(load_signing_key(args.signing_key))
    except (OSError, ValueError) as exc:
        print(f"auv-autopilot: {exc}", file=sys.stderr)
        return 2
    app = Autopilot(params, frame, sim, gcs, lockstep=not args.realtime, state_dir=state_dir, vehicle_file=vehicle,
                    speed=args.speed or 1.0)
    try:
        app.param_store.load(params)
        if app.param_store.unknown:
            print(f"auv-autopilot: {app.param_store.path}: kept, not applied (this build has no such parameter): "
                  f"{' '.join(sorted(app.param_store.unknown))}", file=sys.stderr)
    except ParamError as exc:
        # Never overwritten silently: the next save keeps the bad file aside (ParamStore).
        print(f"auv-autopilot: saved parameters not loaded: {exc}", file=sys.stderr)
    app.param_store.attach(params)
    app.gcs.px4_mode_peers = set(args.gcs_px4)
    app.load_mission()
    app.scheduler.keep_cycle_times = args.stats_json
    outs = ", ".join(f"{h}:{p}" for h, p in gcs_outputs)
    print(f"auv-autopilot: sim link to {args.sim[0]}:{args.sim[1]}, ground stations {outs} "
          f"(socket {gcs.address[0]}:{gcs.address[1]}), {'real time' if args.realtime else 'lockstep'}; "
          f"{'MAVLink 2 signing on the ground-station link; ' if gcs.signing else ''}bound to loopback only",
          file=sys.stderr, flush=True)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    if args.stats_json:   # the figures so far, on demand (benches read cycle counts over a window)
        signal.signal(signal.SIGUSR1, lambda *_: print(json.dumps(app.statistics()), flush=True))
    try:
        shell.run(app, stop=lambda: bool(stopping))
    except KeyboardInterrupt:
        pass
    if args.stats_json:
        stats = app.statistics()
        stats["gcs_signing"] = gcs.signing_stats()
        print(json.dumps(stats), flush=True)
    if app.dispatcher.reboot_requested:
        # MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: start again from the saved state, as a board would.
        sim.sock.close()
        gcs.sock.close()
        print("auv-autopilot: rebooting", file=sys.stderr, flush=True)
        os.execv(sys.executable, [sys.executable, "-m", "autopilot", *(argv if argv is not None else sys.argv[1:])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
