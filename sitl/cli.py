"""auv-sitl: the vehicle and the sea behind a MAVLink sim link."""

from __future__ import annotations

import argparse
import json
import signal
import sys

from .dynamics import Plant, initial_state
from .environment import Environment
from .server import SimServer
from .vehicle import VehicleError, load_vehicle


def parse_address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        return host or "127.0.0.1", int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT") from None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv-sitl", description=__doc__)
    p.add_argument("--vehicle", default="arctic", help="vehicle name under params/vehicles/ or a YAML path")
    p.add_argument("--sim", type=parse_address, default=("127.0.0.1", 14560),
                   help="address the sim link binds (the autopilot connects here), default 127.0.0.1:14560")
    p.add_argument("--monitor", type=parse_address, action="append", default=[],
                   help="also send heartbeat and ground truth (HIL_STATE_QUATERNION) to HOST:PORT; repeatable")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock instead of lockstep")
    p.add_argument("--frame-rate", type=float, default=50.0, help="sensor frames per second (Hz)")
    p.add_argument("--physics-rate", type=float, default=100.0, help="RK4 steps per second (Hz)")
    p.add_argument("--duration", type=float, default=None, help="stop after this much simulated time (s)")
    p.add_argument("--timeout", type=float, default=0.5, help="lockstep reply timeout (wall s)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--depth", type=float, default=0.0, help="initial depth (m)")
    p.add_argument("--heading", type=float, default=0.0, help="initial heading (deg)")
    p.add_argument("--json", action="store_true", help="print the run's statistics as one JSON line at exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.sim[0].startswith("127."):
        print(f"auv-sitl: refusing to bind {args.sim[0]}: only loopback (127.0.0.0/8) is allowed", file=sys.stderr)
        return 2
    env = Environment()
    try:
        vehicle = load_vehicle(args.vehicle, env)
    except VehicleError as exc:
        print(f"auv-sitl: {exc}", file=sys.stderr)
        return 2
    import math
    x0 = initial_state((0.0, 0.0, args.depth), (0.0, 0.0, math.radians(args.heading)))
    server = SimServer(Plant(vehicle, env), x0, args.sim, args.monitor, args.frame_rate, args.physics_rate,
                       lockstep=not args.realtime, duration_s=args.duration, timeout_s=args.timeout, seed=args.seed)
    mode = "real time" if args.realtime else "lockstep"
    print(f"auv-sitl: {vehicle.name} on sim link {args.sim[0]}:{server.sim.address[1]} ({mode}, "
          f"{args.physics_rate:g} Hz physics, {args.frame_rate:g} Hz frames); bound to loopback only",
          file=sys.stderr, flush=True)
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    try:
        stats = server.run()
    except KeyboardInterrupt:
        stats = server.stats
        stats.sim_time_s = server.time_us / 1e6
    if args.json:
        print(json.dumps(stats.as_dict()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
