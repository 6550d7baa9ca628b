"""Plant error as a sitl option: ``--perturb SEED[:SCALE]`` draws a plant around the vehicle file.

The autopilot flies its own nominal model (params/frames/); the plant it meets
is the vehicle file with its coefficients drawn from the distributions below,
each spread multiplied by SCALE (default 1; 0 gives the file's plant). Every
draw is uniform on [nominal - spread, nominal + spread] (a bounded spread: a
"+/-20 %" an engineer quotes is a range, not a standard deviation), from a
generator seeded by SEED alone, so the same SEED[:SCALE] gives the same plant
on any machine and is independent of the sensor noise seed.

| quantity | spread (SCALE 1) | why |
|---|---|---|
| added mass, linear and quadratic damping (each coefficient) | +/-20 % | hydrodynamic estimates before sea trials |
| mass | +/-5 % | a vehicle is weighed, but payload and floats change |
| inertia (each axis) | +/-20 % | computed from a CAD model or a box |
| thrust of each thruster (forward and reverse together) | +/-10 % | thruster-to-thruster and voltage spread |
| transport delay of thrusters that have one | +/-0.5 s | seed 001's 3 s heading dead time, not measured on this hull |
| residual buoyancy | +/-1.5 N | trim changes between dives (nominal 2.7 N) |

A draw that is not physical (mass, inertia or a thrust gain <= 0, a negative
added mass, damping or delay) is refused with PerturbError: it can only happen
with SCALE large enough that the spread crosses zero.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .vehicle import VehicleModel

HYDRO_SPREAD = 0.20
MASS_SPREAD = 0.05
INERTIA_SPREAD = 0.20
THRUST_SPREAD = 0.10
DELAY_SPREAD_S = 0.5
BUOYANCY_SPREAD_N = 1.5
# Seeds the plant's generator apart from the sensor noise (SensorSuite's) for the same integer.
_STREAM = 0x504C414E  # "PLAN"

_DOF = ("u", "v", "w", "p", "q", "r")


class PerturbError(ValueError):
    """A --perturb value that cannot be used, or a draw that is not physical."""


def parse_perturb(text: str) -> tuple[int, float]:
    """``SEED`` or ``SEED:SCALE`` -> (seed, scale); a bad value raises PerturbError."""
    seed_text, _, scale_text = str(text).strip().partition(":")
    try:
        seed = int(seed_text)
    except ValueError:
        raise PerturbError(f"--perturb {text!r}: SEED must be a non-negative integer") from None
    if seed < 0:
        raise PerturbError(f"--perturb {text!r}: SEED must be a non-negative integer")
    scale = 1.0
    if scale_text:
        try:
            scale = float(scale_text)
        except ValueError:
            raise PerturbError(f"--perturb {text!r}: SCALE must be a number (a multiplier of the spreads)") from None
        if not math.isfinite(scale) or scale < 0:
            raise PerturbError(f"--perturb {text!r}: SCALE must be finite and >= 0")
    return seed, scale


@dataclasses.dataclass(frozen=True)
class Draw:
    """The drawn plant's figures, by short name (<= 10 characters: NAMED_VALUE_FLOAT's name)."""

    seed: int
    scale: float
    values: dict          # name -> drawn value (SI)
    nominal: dict         # name -> the vehicle file's value

    def lines(self) -> list[str]:
        out = []
        for k, v in self.values.items():
            n = self.nominal[k]
            rel = f" ({100.0 * (v / n - 1.0):+.1f} %)" if n else ""
            out.append(f"{k} {v:.6g}{rel}")
        return out


def perturb_vehicle(vehicle: VehicleModel, seed: int, scale: float = 1.0) -> tuple[VehicleModel, Draw]:
    """The vehicle with its plant drawn around the file's values (see the module's table)."""
    rng = np.random.default_rng([_STREAM, int(seed)])

    def factor(spread: float, n: int) -> np.ndarray:
        return 1.0 + scale * spread * rng.uniform(-1.0, 1.0, n)

    # Fixed draw order: the same seed gives the same plant whatever the vehicle's values.
    mass = vehicle.mass_kg * float(factor(MASS_SPREAD, 1)[0])
    inertia = vehicle.inertia_kg_m2 * factor(INERTIA_SPREAD, 3)
    added = vehicle.added_mass * factor(HYDRO_SPREAD, 6)
    lin = vehicle.linear_damping * factor(HYDRO_SPREAD, 6)
    quad = vehicle.quadratic_damping * factor(HYDRO_SPREAD, 6)
    residual0 = vehicle.buoyancy_n - vehicle.weight_n
    residual = residual0 + scale * BUOYANCY_SPREAD_N * float(rng.uniform(-1.0, 1.0))
    delay_offset = scale * DELAY_SPREAD_S * float(rng.uniform(-1.0, 1.0))
    gains = factor(THRUST_SPREAD, len(vehicle.thrusters))

    values, nominal = {"mass": mass}, {"mass": vehicle.mass_kg}
    for i, a in enumerate("xyz"):
        values[f"I{a}"], nominal[f"I{a}"] = float(inertia[i]), float(vehicle.inertia_kg_m2[i])
    for prefix, drawn, nom in (("MA_", added, vehicle.added_mass), ("DL_", lin, vehicle.linear_damping),
                               ("DQ_", quad, vehicle.quadratic_damping)):
        for i, d in enumerate(_DOF):
            values[prefix + d], nominal[prefix + d] = float(drawn[i]), float(nom[i])
    values["buoy_res"], nominal["buoy_res"] = residual, residual0
    thrusters = []
    delays = [t.delay_s for t in vehicle.thrusters if t.delay_s > 0]
    for i, (t, g) in enumerate(zip(vehicle.thrusters, gains)):
        values[f"thr{i + 1}_gain"], nominal[f"thr{i + 1}_gain"] = float(g), 1.0
        delay = t.delay_s + delay_offset if t.delay_s > 0 else 0.0
        thrusters.append(dataclasses.replace(t, max_forward_n=t.max_forward_n * float(g),
                                             max_reverse_n=t.max_reverse_n * float(g), delay_s=delay,
                                             lift_n_s2_m2_rad=t.lift_n_s2_m2_rad * float(g)))   # a fin's gain
    if delays:
        values["delay_s"], nominal["delay_s"] = max(delays) + delay_offset, max(delays)

    bad = [k for k in ("mass", "Ix", "Iy", "Iz") if not values[k] > 0]
    bad += [k for k in values if k.startswith(("MA_", "DL_", "DQ_")) and values[k] < 0]
    bad += [k for k in values if k.startswith("thr") and not values[k] > 0]
    bad += ["delay_s"] if delays and values["delay_s"] < 0 else []
    if bad:
        raise PerturbError(f"--perturb {seed}:{scale:g} draws a plant that is not physical "
                           f"({', '.join(f'{k} = {values[k]:.4g}' for k in bad)}); use a smaller SCALE")
    g = vehicle._g
    M = np.diag(np.concatenate([[mass] * 3, inertia]) + added)
    drawn = dataclasses.replace(
        vehicle, mass_kg=mass, inertia_kg_m2=inertia, added_mass=added, linear_damping=lin,
        quadratic_damping=quad, buoyancy_n=mass * g + residual, thrusters=tuple(thrusters), M=M,
        M_inv=np.linalg.inv(M))
    return drawn, Draw(int(seed), float(scale), values, nominal)
