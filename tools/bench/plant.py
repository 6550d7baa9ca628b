"""The plant alone, no MAVLink: physics steps per second of the Arctic AUV
(RK4 at 100 Hz, six thrusters, sea, all sensors sampled at the 50 Hz frame
rate as the server does), next to the straightforward numpy implementation
(``Plant.reference_derivative`` with numpy RK4) measured in the same run.

    python -m tools.bench.plant [--json] [--profile]     or     auv bench plant [--json]

Target: >= 100x real time (>= 10,000 steps/s) for the whole plant on one
core. Every figure is the best of five repetitions (a shared machine only
ever adds time). The figures say where the time goes: microseconds per physics step
for the rigid body, the actuators, the sea and the sensors, each timed on
its own; ``--profile`` adds cProfile's top functions.
"""

from __future__ import annotations

import cProfile
import io
import json
import math
import pstats
import sys
import time

import numpy as np

from sitl.dynamics import Plant, initial_state, rk4_numpy
from sitl.environment import Environment
from sitl.sea import CurrentSettings, Sea
from sitl.sensors import SensorSuite
from sitl.thrusters import ThrusterBank
from sitl.vehicle import load_vehicle

PHYSICS_HZ = 100.0
FRAME_HZ = 50.0
TARGET_STEPS_PER_S = 10_000.0


class _Rig:
    """The server's per-frame work without the sockets."""

    def __init__(self, vehicle: str = "arctic", seed: int = 0):
        self.env = Environment()
        self.vehicle = load_vehicle(vehicle, self.env)
        self.plant = Plant(self.vehicle, self.env)
        self.dt = 1.0 / PHYSICS_HZ
        self.sub = int(round(PHYSICS_HZ / FRAME_HZ))
        self.bank = ThrusterBank(self.vehicle, self.dt)
        self.sensors = SensorSuite(self.vehicle.sensors, self.env, seed)
        self.sea = Sea(CurrentSettings(base_ned_m_s=(0.2, 0.1, 0.0), gm_speed_sigma_m_s=0.05,
                                       gm_direction_sigma_rad=0.1, gm_time_constant_s=60.0), self.sensors.sea_seed)
        self.x = self.plant.constrain(initial_state((0.0, 0.0, 5.0)))
        self.tau = [0.0] * 6
        self.t = 0.0

    def commands(self, k: int) -> list[float]:
        s = 0.3 * math.sin(0.01 * k)
        return [s, -s, 0.5 * s, -0.5 * s, 0.1 + 0.2 * s, 0.1 - 0.2 * s]

    def frame(self, k: int) -> None:
        plant, x = self.plant, self.x
        self.sensors.sample(self.t, x, lambda: plant.derivative(x, self.tau)[7:13])
        cmd = self.commands(k)
        for _ in range(self.sub):
            self.t += self.dt
            plant.set_current(self.sea.update(self.t, self.dt))
            self.tau = self.bank.step(cmd)
            self.x = plant.step(self.x, self.tau, self.dt)


class NumpyPlant:
    """The plant's f(x, tau) as a careful numpy programmer writes it: the benches' fair numpy peer.

    Constants hoisted into arrays once (mass and inertia per axis, added mass, damping, the
    masked inverse mass), cross products written out component-wise instead of ``np.cross``,
    the rotation built in place, no concatenation: one output array filled by slices. The same
    equations as ``Plant.reference_derivative``; tests/tools/bench/test_bench_plant.py holds them equal.
    """

    def __init__(self, plant: Plant):
        self.plant = plant
        self.rigid = np.concatenate([np.full(3, plant._m), plant._inertia])    # diag of M_RB
        self.added = np.concatenate([plant._added_lin, plant._added_rot])
        self.d_lin, self.d_quad = np.asarray(plant._d_lin, float), np.asarray(plant._d_quad, float)
        self.m_inv = np.diag(plant._M_inv).copy()                             # M is diagonal (Plant checks)
        self.W, self.B, self.r_b, self.height = plant._W, plant._B, np.asarray(plant._r_b, float), plant._height
        self.R = np.empty((3, 3))
        self.out = np.empty(13)

    @staticmethod
    def _cross(a, b) -> np.ndarray:
        return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))

    def derivative(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        cross, R, out = self._cross, self.R, self.out
        qw, qx, qy, qz = x[3], x[4], x[5], x[6]
        R[0, 0], R[0, 1], R[0, 2] = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)
        R[1, 0], R[1, 1], R[1, 2] = 2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)
        R[2, 0], R[2, 1], R[2, 2] = 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)
        v, w = x[7:10], x[10:13]
        current_b = np.asarray(self.plant.current_ned_m_s) @ R                 # R^T v_c
        nu_r = x[7:13].copy()
        nu_r[:3] -= current_b
        v_r = nu_r[:3]
        a = self.added * nu_r                                                  # A_l v_r, A_r w
        m_nu = self.rigid * x[7:13]                                            # m v, I w
        force = np.array(tau, dtype=float)
        force -= (self.d_lin + self.d_quad * np.abs(nu_r)) * nu_r              # seed 001 eq. 3-5
        force[:3] -= cross(w, m_nu[:3] + a[:3])                                # C_RB + C_A, seed 001 eq. 2
        force[3:] -= cross(w, m_nu[3:] + a[3:]) + cross(v_r, a[:3])
        force[:3] -= self.added[:3] * cross(w, current_b)                      # d/dt R^T v_c, v_c constant
        depth = x[2]
        s = (depth + 0.5 * self.height) / self.height
        sub = 0.0 if s <= 0.0 else 1.0 if s >= 1.0 else s
        down_b = R[2]
        f_b = (-self.B * sub) * down_b
        force[:3] += self.W * down_b + f_b
        force[3:] += cross(self.r_b, f_b)
        out[0:3] = R @ v
        p, q, r = w
        out[3] = 0.5 * (-qx * p - qy * q - qz * r)
        out[4] = 0.5 * (qw * p + qy * r - qz * q)
        out[5] = 0.5 * (qw * q + qz * p - qx * r)
        out[6] = 0.5 * (qw * r + qx * q - qy * p)
        out[7:13] = self.m_inv * force
        return out.copy()


REPEATS = 5


def _time(fn, n: int) -> float:
    """Best of REPEATS runs of fn over n/REPEATS items, scaled to n: the least-disturbed
    figure on a shared machine (other processes only ever add time)."""
    chunk = max(1, n // REPEATS)
    best = float("inf")
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(chunk)
        best = min(best, time.perf_counter() - t0)
    return best * n / chunk


def run(duration_s: float = 60.0, profile: bool = False) -> dict:
    steps = int(round(duration_s * PHYSICS_HZ))
    frames = steps // int(round(PHYSICS_HZ / FRAME_HZ))
    rig = _Rig()

    done = 0

    def whole(n):
        nonlocal done
        for k in range(done, done + n):
            rig.frame(k)
        done += n

    wall_whole = _time(whole, frames)
    steps_done = frames * rig.sub                 # wall_whole is scaled to all frames

    # Components, each on its own (same work per physics step as above).
    part = _Rig()
    x, tau, dt = part.x, [5.0, 1.0, 2.0, 0.1, 0.2, 0.3], part.dt

    def rigid(n):
        nonlocal x
        for _ in range(n):
            x = part.plant.step(x, tau, dt)

    def thrusters(n):
        for k in range(n):
            part.bank.step(part.commands(k))

    def sea(n):
        for k in range(n):
            part.sea.update(k * dt, dt)

    frame_k = 0

    def sensors(n):
        nonlocal frame_k
        xs = part.x
        for k in range(frame_k, frame_k + n // part.sub):
            part.sensors.sample(k / FRAME_HZ, xs, lambda: part.plant.derivative(xs, tau)[7:13])
        frame_k += n // part.sub

    n_part = min(steps, 20_000)
    us = {name: _time(fn, n_part) / n_part * 1e6 for name, fn in
          (("rigid_body", rigid), ("thrusters", thrusters), ("sea", sea), ("sensors", sensors))}

    # The straightforward numpy plant: reference_derivative with numpy RK4, same step.
    base = _Rig()
    xb = np.array(base.x)
    tau_b = np.array(tau)
    n_base = max(200, min(steps, 5_000))

    def baseline(n):
        nonlocal xb
        for _ in range(n):
            xb = rk4_numpy(base.plant.reference_derivative, xb, tau_b, dt)

    baseline_us = _time(baseline, n_base) / n_base * 1e6

    # The fair numpy peer: the same RK4 on NumpyPlant's derivative.
    peer = NumpyPlant(base.plant)
    xp = np.array(base.x)

    def numpy_peer(n):
        nonlocal xp
        for _ in range(n):
            xp = rk4_numpy(peer.derivative, xp, tau_b, dt)

    peer_us = _time(numpy_peer, n_base) / n_base * 1e6

    steps_per_s = steps_done / wall_whole
    result = {
        "sim_time_s": steps_done / PHYSICS_HZ,
        "physics_hz": PHYSICS_HZ,
        "plant_steps_per_s": steps_per_s,
        "plant_realtime_factor": steps_per_s / PHYSICS_HZ,
        "plant_step_us": 1e6 / steps_per_s,
        "rigid_body_step_us": us["rigid_body"],
        "thrusters_step_us": us["thrusters"],
        "sea_step_us": us["sea"],
        "sensors_per_step_us": us["sensors"],
        "baseline_step_us": baseline_us,
        "baseline_steps_per_s": 1e6 / baseline_us,
        # like for like: the fused plain-float RK4 rigid body against the numpy RK4 of the same equations
        "baseline_ratio": baseline_us / us["rigid_body"],
        "whole_plant_vs_numpy_rigid_body": baseline_us / (1e6 / steps_per_s),
        "numpy_peer_step_us": peer_us,
        # the fair comparison: the fused plain-float RK4 against a well-written numpy RK4 of the same equations
        "numpy_peer_ratio": peer_us / us["rigid_body"],
        "target_steps_per_s": TARGET_STEPS_PER_S,
        "ok": steps_per_s >= TARGET_STEPS_PER_S,
    }
    if profile:
        pr = cProfile.Profile()
        prof = _Rig()
        pr.enable()
        for k in range(min(frames, 5_000)):
            prof.frame(k)
        pr.disable()
        buf = io.StringIO()
        pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(8)
        result["profile"] = buf.getvalue()
    return result


def print_human(r: dict, out=sys.stdout) -> None:
    print(f"plant alone (Arctic AUV, RK4 at {r['physics_hz']:.0f} Hz, six thrusters, sea, all sensors), "
          f"{r['sim_time_s']:.0f} s simulated:", file=out)
    print(f"  physics steps/s      {r['plant_steps_per_s']:9.0f}   ({r['plant_step_us']:.1f} us/step; "
          f"target >= {r['target_steps_per_s']:.0f})", file=out)
    print(f"  real-time factor     {r['plant_realtime_factor']:9.1f}", file=out)
    print("  where the time goes (us per physics step, each timed alone):", file=out)
    stages = (("rigid_body_step_us", "rigid body (fused RK4)"), ("thrusters_step_us", "thrusters"),
              ("sea_step_us", "sea (Gauss-Markov current)"), ("sensors_per_step_us", "sensors (50 Hz frames)"))
    for key, label in stages:
        print(f"    {label:28s} {r[key]:7.1f}", file=out)
    print(f"  naive numpy (reference_derivative + numpy RK4) {r['baseline_step_us']:.1f} us/step; "
          f"fused is {r['baseline_ratio']:.1f}x faster", file=out)
    print(f"  well-written numpy peer (NumpyPlant + numpy RK4) {r['numpy_peer_step_us']:.1f} us/step; "
          f"fused is {r['numpy_peer_ratio']:.1f}x faster", file=out)
    if "profile" in r:
        print(r["profile"], file=out)


if __name__ == "__main__":
    result = run(profile="--profile" in sys.argv)
    print_human(result)
    if "--json" in sys.argv:
        result.pop("profile", None)
        print(json.dumps(result))
