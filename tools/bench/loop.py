"""The closed loop, two processes in lockstep: frames per second, real-time
factor and the autopilot's cycle time, against a single-process baseline.

The baseline is the simulator a Python user would write first: the same
plant (the straightforward numpy form of the same equations, RK4 at the same
physics rate) and the same PID depth and heading laws and allocation, in one
process with no MAVLink. The bar the project set itself is that the
two-process loop outruns it.

    python -m tools.bench.loop [--json]      or      auv bench loop [--json]
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from autopilot.app import all_param_defs
from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer
from autopilot.coordination.modes import Setpoints
from autopilot.params import ParamRegistry
from sitl.dynamics import Plant, initial_state, quat_to_euler
from sitl.environment import Environment
from sitl.thrusters import ThrusterBank
from sitl.vehicle import load_vehicle
from tools.harness import REPO, Rig, RigOptions

TARGET_REALTIME_FACTOR = 20.0
FRAME = REPO / "params" / "frames" / "arctic.yaml"     # the autopilot's own description


class _TruthNav:
    """What the baseline's controller sees: the true state (it has no estimator)."""

    def __init__(self, x: np.ndarray, t: float):
        roll, pitch, yaw = quat_to_euler(x[3:7])
        self.time_s, self.depth_m, self.yaw_rad = t, x[2], yaw
        self.depth_rate_m_s = float(x[9])                # level vehicle: w ~ depth rate
        self.body_rate_rad_s = tuple(x[10:13])


def baseline(duration_s: float, physics_hz: float = 100.0, control_hz: float = 50.0) -> dict:
    env = Environment()
    vehicle = load_vehicle("arctic", env)
    plant = Plant(vehicle, env)
    thrusters = ThrusterBank(vehicle)
    control = ControlLayer(ParamRegistry(all_param_defs()), Allocator(load_frame(FRAME)))
    x = initial_state()
    dt = 1.0 / physics_hz
    sub = int(round(physics_hz / control_hz))
    setpoints = Setpoints(depth_m=5.0, heading_rad=np.radians(90.0))
    frames = int(round(duration_s * control_hz))
    t0 = time.perf_counter()
    for k in range(frames):
        commands = control.update(setpoints, _TruthNav(x, k / control_hz), 1.0 / control_hz)
        for _ in range(sub):
            tau = thrusters.step(commands, dt)
            f = plant.reference_derivative
            k1 = f(x, tau); k2 = f(x + 0.5 * dt * k1, tau); k3 = f(x + 0.5 * dt * k2, tau); k4 = f(x + dt * k3, tau)
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[3:7] /= np.linalg.norm(x[3:7])
    wall = time.perf_counter() - t0
    return {"frames_per_s": frames / wall, "realtime_factor": duration_s / wall, "final_depth_m": float(x[2])}


def lockstep(duration_s: float) -> dict:
    with Rig(RigOptions(duration_s=duration_s, params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0},
                        autopilot_args=["--stats-json"])) as rig:
        rig.arm_when_ready()
        rig.gcs.set_mode(2)
        stats = rig.wait_sitl(timeout_s=duration_s * 2 + 60)
        rig.autopilot.terminate()
        out, _ = rig.autopilot.communicate(timeout=10)
    ap = json.loads(out.strip().splitlines()[-1])
    return {"frames_per_s": stats["frames"] / stats["wall_time_s"],
            "realtime_factor": stats["sim_time_s"] / stats["wall_time_s"],
            "lockstep_timeouts": stats["lockstep_timeouts"],
            "cycle_median_us": ap["cycle_median_us"], "cycle_p99_us": ap["cycle_p99_us"],
            "task_errors": sum(t["errors"] for t in ap["tasks"].values()),
            "final_depth_m": stats["final_depth_m"]}


def predictor_cost_us(calls: int = 2000) -> float:
    """One AUTO-cycle prediction (autopilot/guidance/predictor.py): 3.1 s ahead on 3 s of 50 Hz commands, best of 3."""
    from autopilot.coordination.faults import load_nominal_model
    from autopilot.guidance.predictor import HorizontalState, ManoeuvringPredictor

    pred = ManoeuvringPredictor.from_nominal(load_nominal_model(FRAME))
    for k in range(200):
        pred.record(0.02 * k, 40.0, 1.0 * (k % 5), 5.0 * (k % 3))
    state = HorizontalState(0.0, 0.0, 0.3, 0.5, 0.02, 0.01)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(calls):
            pred.predict(4.0, state, (0.0, 0.3))
        best = min(best, (time.perf_counter() - t0) / calls)
    return 1e6 * best


def run(duration_s: float = 60.0) -> dict:
    base = baseline(duration_s)
    loop = lockstep(duration_s)
    pred_us = predictor_cost_us()
    return {
        "predictor_us": pred_us,
        "predictor_share_of_cycle": pred_us / loop["cycle_median_us"],
        "sim_time_s": duration_s,
        "frames_per_s": loop["frames_per_s"],
        "realtime_factor": loop["realtime_factor"],
        "cycle_median_us": loop["cycle_median_us"],
        "cycle_p99_us": loop["cycle_p99_us"],
        "lockstep_timeouts": loop["lockstep_timeouts"],
        "baseline_frames_per_s": base["frames_per_s"],
        "baseline_ratio": loop["frames_per_s"] / base["frames_per_s"],
        "ok": loop["realtime_factor"] >= TARGET_REALTIME_FACTOR and loop["task_errors"] == 0,
    }


def print_human(r: dict, out=sys.stdout) -> None:
    print(f"lockstep loop, {r['sim_time_s']:.0f} s simulated (100 Hz physics, 50 Hz control):", file=out)
    print(f"  frames/s            {r['frames_per_s']:8.0f}", file=out)
    print(f"  real-time factor    {r['realtime_factor']:8.1f}   (target >= {TARGET_REALTIME_FACTOR:g})", file=out)
    print(f"  autopilot cycle     {r['cycle_median_us']:8.0f} us median, {r['cycle_p99_us']:.0f} us p99", file=out)
    print(f"  lockstep timeouts   {r['lockstep_timeouts']:8d}", file=out)
    print(f"  AUTO's predictor    {r['predictor_us']:8.0f} us a cycle, "
          f"{100 * r['predictor_share_of_cycle']:.0f} % of this (ALT_HOLD) cycle's median", file=out)
    print(f"  single-process baseline {r['baseline_frames_per_s']:8.0f} frames/s; "
          f"ratio two-process / baseline = {r['baseline_ratio']:.2f}", file=out)


if __name__ == "__main__":
    from tools.bench.cli import run_module

    sys.exit(run_module(sys.modules[__name__], sys.argv[1:]))
