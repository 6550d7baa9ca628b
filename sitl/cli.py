"""auv-sitl: the vehicle and the sea behind a MAVLink sim link."""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import sys

from .bathymetry import BathymetryError, load_grid
from .disturbance import seed002_wrench, seed003_wrench
from .dynamics import Plant, initial_state
from .environment import Environment
from .ice import IceError, load_ice
from .params import SimParamError, SimParams, load_fault_schedule, param_defs
from .perturb import PerturbError, parse_perturb, perturb_vehicle
from .sea import CurrentSettings
from .sensors import SensorConfigError
from .server import SimServer
from .vehicle import VehicleError, load_vehicle


def parse_address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        return host or "127.0.0.1", int(port)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT") from None


def parse_vector(text: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(c) for c in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not N,E,D") from None
    if len(v) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not N,E,D")
    return v


def parse_step(text: str) -> tuple[float, tuple[float, float, float]]:
    t, _, vec = text.partition(":")
    try:
        return float(t), parse_vector(vec)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not TIME:N,E,D") from None


def parse_speed(text: str) -> float:
    """--speed N|max: a positive factor, or max (inf)."""
    if text == "max":
        return math.inf
    with contextlib.suppress(ValueError):
        if float(text) > 0:
            return float(text)
    raise argparse.ArgumentTypeError(f"{text!r} is not a positive number or max")


def parse_disturbance(text: str):
    """``seed003[:SCALE]`` or ``seed002[:SCALE][@START_S]`` -> a function of time giving the body wrench,
    None if malformed (seed 002's starts at START_S, its t = 0; nothing before)."""
    text, _, start = text.partition("@")
    name, _, scale = text.partition(":")
    try:
        k = float(scale) if scale else 1.0
        t0 = float(start) if start else 0.0
    except ValueError:
        return None
    if name not in ("seed003", "seed002") or not (math.isfinite(k) and k >= 0.0 and math.isfinite(t0) and t0 >= 0.0):
        return None
    if name == "seed002":
        return lambda t_s: seed002_wrench(t_s - t0, scale=k)
    if start:
        return None                                   # seed 003's has no start
    return lambda t_s: seed003_wrench(t_s, scale=k)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv-sitl", description=__doc__)
    p.add_argument("--vehicle", default="arctic", help="vehicle name under params/vehicles/ or a YAML path")
    p.add_argument("--sim", type=parse_address, default=("127.0.0.1", 14560),
                   help="address the sim link binds (the autopilot connects here), default 127.0.0.1:14560")
    p.add_argument("--monitor", type=parse_address, action="append", default=[],
                   help="also send heartbeat and ground truth (HIL_STATE_QUATERNION) to HOST:PORT; repeatable")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock instead of lockstep")
    p.add_argument("--speed", type=parse_speed, default=None, metavar="N|max",
                   help="lockstep paced at N times real time (default 1, as a vehicle); max: as fast as both "
                        "programs go. Lockstep stays the clock, so runs repeat exactly at any speed")
    p.add_argument("--frame-rate", type=float, default=50.0, help="sensor frames per second (Hz)")
    p.add_argument("--physics-rate", type=float, default=100.0, help="RK4 steps per second (Hz)")
    p.add_argument("--duration", type=float, default=None, help="stop after this much simulated time (s)")
    p.add_argument("--timeout", type=float, default=0.5, help="lockstep reply timeout (wall s)")
    p.add_argument("--truth-rate", type=float, default=10.0,
                   help="ground truth (HIL_STATE_QUATERNION) rate on the monitor outputs (Hz), default 10")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--depth", type=float, default=0.0, help="initial depth (m)")
    p.add_argument("--heading", type=float, default=0.0, help="initial heading (deg)")
    p.add_argument("--settle", type=float, default=60.0, metavar="S",
                   help="simulated seconds the vehicle drifts without thrust before the run, at the surface: "
                        "it starts at its draft, moving with the current (0: exactly as given, at rest)")
    p.add_argument("--current", type=parse_vector, default=(0.0, 0.0, 0.0), metavar="N,E,D",
                   help="water current in the earth frame (m/s), default 0,0,0")
    p.add_argument("--current-step", type=parse_step, default=None, metavar="T:N,E,D",
                   help="step the current to N,E,D at T s (seed 000: 20:4,4,0.5)")
    p.add_argument("--current-gm", type=parse_vector, default=None, metavar="SPEED_STD,DIR_STD_DEG,TAU",
                   help="Gauss-Markov variation of the current's speed (m/s) and direction (deg), correlation time (s)")
    p.add_argument("--current-turb", type=parse_vector, default=None, metavar="H_STD,V_STD,TAU",
                   help="turbulence: Gauss-Markov velocity per axis, std horizontal and vertical (m/s), "
                        "correlation time (s); e.g. 0.05,0.025,5 (docs/PLANT.md)")
    p.add_argument("--seafloor", type=float, default=None,
                   help="seafloor mean depth (m), default 60 (sloped and rippled about it: SIM_FLOOR_*)")
    p.add_argument("--ice", default=None, metavar="FILE",
                   help="an ice canopy: a file or a shipped name (transect); format in sitl/ice.py")
    p.add_argument("--bathymetry", default=None, metavar="FILE",
                   help="seafloor from a grid file: a depth per node, bilinear (format in sitl/bathymetry.py)")
    p.add_argument("--faults", default=None, metavar="FILE",
                   help="fault schedule: YAML list of {time_s, param, value} with SIM_* parameter names")
    p.add_argument("--disturbance", default=None, metavar="seed003[:SCALE] | seed002[:SCALE][@START_S]",
                   help="time-varying body-frame disturbance wrench: seed 003 section 5's, or seed 002 section "
                        "5.1's from START_S on (sitl/disturbance.py)")
    p.add_argument("--hold", type=float, default=None, metavar="S",
                   help="lockstep: stand still at simulated time S until a ground station sends "
                        "MAV_CMD_DO_PAUSE_CONTINUE on the monitor link (scheduled actions, docs/CAMPAIGNS.md)")
    p.add_argument("--perturb", default=None, metavar="SEED[:SCALE]",
                   help="fly a plant drawn around the vehicle file (sitl/perturb.py's spreads times SCALE, "
                        "default 1); the draw is printed and sent to the monitor outputs as NAMED_VALUE_FLOAT")
    p.add_argument("--json", action="store_true", help="print the run's statistics as one JSON line at exit")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.sim[0].startswith("127."):
        print(f"auv-sitl: refusing to bind {args.sim[0]}: only loopback (127.0.0.0/8) is allowed", file=sys.stderr)
        return 2
    if args.realtime and args.speed is not None:
        print("auv-sitl: --speed paces lockstep; --realtime runs on the wall clock (choose one)", file=sys.stderr)
        return 2
    if not args.truth_rate > 0:
        print("auv-sitl: --truth-rate must be > 0", file=sys.stderr)
        return 2
    env = Environment()
    if args.bathymetry is not None:
        if args.seafloor is not None:
            print("auv-sitl: --bathymetry gives the depths; --seafloor does not apply", file=sys.stderr)
            return 2
        try:
            env.bottom = load_grid(args.bathymetry)
        except BathymetryError as exc:
            print(f"auv-sitl: {exc}", file=sys.stderr)
            return 2
        env.seafloor_depth_m = env.bottom.mean_m
    if args.ice is not None:
        try:
            env.ice = load_ice(args.ice)
        except IceError as exc:
            print(f"auv-sitl: {exc}", file=sys.stderr)
            return 2
    if args.seafloor is not None:
        if not 0.5 <= args.seafloor <= 12000.0:            # SIM_FLOOR_M's range
            print("auv-sitl: --seafloor must be in [0.5, 12000] m", file=sys.stderr)
            return 2
        env.seafloor_depth_m = args.seafloor
    current = CurrentSettings(base_ned_m_s=args.current)
    if args.current_step:
        current.step_time_s, current.step_ned_m_s = args.current_step
    if args.current_gm:
        current.gm_speed_sigma_m_s = args.current_gm[0]
        current.gm_direction_sigma_rad = math.radians(args.current_gm[1])
        current.gm_time_constant_s = args.current_gm[2]
    disturbance = None
    if args.disturbance is not None:
        disturbance = parse_disturbance(args.disturbance)
        if disturbance is None:
            print(f"auv-sitl: --disturbance {args.disturbance!r}: expected seed003[:SCALE] or "
                  f"seed002[:SCALE][@START_S] (SCALE, START_S >= 0)",
                  file=sys.stderr)
            return 2
    try:
        vehicle = load_vehicle(args.vehicle, env)
        draw = None
        if args.perturb is not None:
            vehicle, draw = perturb_vehicle(vehicle, *parse_perturb(args.perturb))
        table = SimParams(param_defs(args.bathymetry is not None))
        faults = load_fault_schedule(args.faults, table) if args.faults else []
        if args.current_turb:                    # checked against the SIM_CUR_TB_* ranges, as a set would be
            names = ("SIM_CUR_TB_H", "SIM_CUR_TB_V", "SIM_CUR_TB_TAU")
            current.turb_h_sigma_m_s, current.turb_v_sigma_m_s, current.turb_time_constant_s = (
                table.definition(n).check(v) for n, v in zip(names, args.current_turb, strict=True))
        x0 = initial_state((0.0, 0.0, args.depth), (0.0, 0.0, math.radians(args.heading)))
        server = SimServer(Plant(vehicle, env), x0, args.sim, args.monitor, args.frame_rate, args.physics_rate,
                           lockstep=not args.realtime, duration_s=args.duration, timeout_s=args.timeout,
                           truth_rate_hz=args.truth_rate,
                           seed=args.seed, current=current, faults=faults, settle_s=args.settle,
                           hold_at_s=args.hold)
        server.plant_draw = draw
    except (VehicleError, SimParamError, SensorConfigError, PerturbError) as exc:
        print(f"auv-sitl: {exc}", file=sys.stderr)
        return 2
    server.disturbance = disturbance
    mode = "real time" if args.realtime else "lockstep"
    if draw is not None:
        print(f"auv-sitl: plant drawn by --perturb {draw.seed}:{draw.scale:g}: " + ", ".join(draw.lines()),
              file=sys.stderr, flush=True)
    print(f"auv-sitl: {vehicle.name} on sim link {args.sim[0]}:{server.sim.address[1]} ({mode}, "
          f"{args.physics_rate:g} Hz physics, {args.frame_rate:g} Hz frames); bound to loopback only",
          file=sys.stderr, flush=True)
    server.speed = args.speed or 1.0                 # --speed: lockstep paced at N x real time (default 1)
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
