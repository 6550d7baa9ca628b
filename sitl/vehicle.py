"""Vehicles are data: a YAML file under params/vehicles/ becomes a VehicleModel.

The model holds the matrices of Fossen's equation in the form the plant needs
(M and its inverse, diagonal added mass and damping, restoring geometry, the
degrees of freedom that move) and the actuators. A missing or malformed
entry raises VehicleError naming the file and the entry. docs/PLANT.md
describes the schema; autopilot/control/allocation.py reads only the
``thrusters`` list's name, position_m, direction, max_forward_n and
max_reverse_n.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .environment import Environment
from .files import VEHICLE_DIR

_AXES_ADDED = ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")
_AXES_LINEAR = ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r")
_AXES_QUAD = ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr")
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
ACTUATOR_KINDS = ("force", "moment", "fin")
THRUST_CURVES = ("linear", "quadratic", "table")


class VehicleError(ValueError):
    """A vehicle file that cannot be used."""


@dataclass(frozen=True)
class Hysteresis:
    """Backlash-like hysteresis (seed 003 eq. 3): dw/dt = Lambda |dv/dt| (c v - w) + B1 dv/dt,
    v the command in, w the command out (normalised units); needs c > B1 > 0 for a loop."""

    c: float = 1.0
    lam: float = 1.0
    b1: float = 0.346


@dataclass(frozen=True)
class Thruster:
    """One actuator. ``kind: force`` pushes along ``direction`` at ``position_m``;
    ``kind: moment`` is a pure moment about ``direction`` (limits then in N m); ``kind: fin`` lifts
    along ``direction`` at ``position_m`` in proportion to its deflection and the flow speed squared."""

    name: str
    position_m: np.ndarray       # body FRD, from the centre of gravity
    direction: np.ndarray        # unit vector of positive thrust (or moment axis)
    max_forward_n: float         # thrust (N) or moment (N m) at command +1
    max_reverse_n: float         # magnitude at command -1
    time_constant_s: float       # first-order rotor lag; 0 = none
    kind: str = "force"
    curve: str = "linear"        # thrust vs normalised rotor speed n: linear T ~ n, quadratic T ~ n|n|
    table: tuple = ()            # ((command, thrust), ...) increasing commands, for curve: table
    dead_zone: float = 0.0       # |command| below this gives no thrust (normalised)
    delay_s: float = 0.0         # transport delay of the command
    hysteresis: Hysteresis | None = None
    efficiency: float = 1.0      # 1 = healthy, 0 = lost (faults scale it at run time)
    # kind: fin - a control surface: lift k delta u_r |u_r| along ``direction`` at ``position_m``,
    # k = rho A C_L_delta / 2, and the induced drag k delta^2 u_r^2 against the flow (Fossen 2021 section
    # 9.5, as PythonVehicleSimulator's REMUS 100); command +1 is +max_deflection_rad.
    lift_n_s2_m2_rad: float = 0.0
    max_deflection_rad: float = 0.0
    max_rate_rad_s: float = math.inf

    def wrench_column(self) -> np.ndarray:
        """Body wrench [X Y Z K M N] of unit thrust."""
        if self.kind == "moment":
            return np.concatenate([np.zeros(3), self.direction])
        return np.concatenate([self.direction, np.cross(self.position_m, self.direction)])


@dataclass(frozen=True)
class VehicleModel:
    name: str
    mass_kg: float
    inertia_kg_m2: np.ndarray          # (3,) principal, about the CG
    added_mass: np.ndarray             # (6,) positive diagonal of M_A = -diag(X_udot ...)
    linear_damping: np.ndarray         # (6,) positive, D_L = diag(...)
    quadratic_damping: np.ndarray      # (6,) positive, D_Q = diag(...)
    buoyancy_n: float                  # fully submerged
    height_m: float                    # hull height, for the free surface
    r_b_m: np.ndarray                  # (3,) centre of buoyancy, body FRD
    thrusters: tuple[Thruster, ...]
    sensors: dict
    M: np.ndarray                      # (6, 6) M_RB + M_A
    M_inv: np.ndarray
    dof_mask: tuple = (True,) * 6      # False = that DOF is held (its velocity stays 0)
    _g: float = 9.80665
    extra: dict = field(default_factory=dict)   # documentation-only sections (control_quantity, ...)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self._g

    def thrust_matrix(self) -> np.ndarray:
        """(6, n) map from actuator outputs (N or N m) to the body wrench [X Y Z K M N]."""
        return np.array([t.wrench_column() for t in self.thrusters]).T


def _vector(d: dict, keys: tuple[str, ...], where: str) -> np.ndarray:
    try:
        return np.array([float(d[k]) for k in keys])
    except KeyError as exc:
        raise VehicleError(f"{where}: missing {exc.args[0]}") from None
    except (TypeError, ValueError):
        raise VehicleError(f"{where}: every entry must be a number") from None


def resolve_vehicle_path(name_or_path: str | Path) -> Path:
    """A vehicle name (``arctic``) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    return VEHICLE_DIR / f"{name_or_path}.yaml"


def _fin(t: dict, where: str, density_kg_m3: float) -> dict:
    """A fin's own entries: area_m2, lift_slope_per_rad (C_L_delta), max_deflection_deg, max_rate_deg_s."""
    area, slope = float(t["area_m2"]), float(t["lift_slope_per_rad"])
    deflection, rate = float(t["max_deflection_deg"]), float(t.get("max_rate_deg_s", math.inf))
    if not (area > 0 and slope > 0 and 0 < deflection <= 90 and rate > 0):
        raise VehicleError(f"{where}: a fin needs area_m2 > 0, lift_slope_per_rad > 0, "
                           "0 < max_deflection_deg <= 90 and max_rate_deg_s > 0")
    return {"lift_n_s2_m2_rad": 0.5 * density_kg_m3 * area * slope,
            "max_deflection_rad": math.radians(deflection), "max_rate_rad_s": math.radians(rate),
            "max_forward_n": 0.0, "max_reverse_n": 0.0}


def _thruster(t: dict, where: str, density_kg_m3: float = 1025.0) -> Thruster:
    direction = np.array([float(x) for x in t["direction"]])
    norm = float(np.linalg.norm(direction))
    if direction.shape != (3,) or not norm > 0:
        raise VehicleError(f"{where}: direction must be three numbers, not all zero")
    kind = str(t.get("kind", "force"))
    curve = str(t.get("curve", "linear"))
    if kind not in ACTUATOR_KINDS:
        raise VehicleError(f"{where}: kind {kind!r} is not one of {ACTUATOR_KINDS}")
    if curve not in THRUST_CURVES:
        raise VehicleError(f"{where}: curve {curve!r} is not one of {THRUST_CURVES}")
    table = tuple((float(a), float(b)) for a, b in t.get("table", ()))
    if curve == "table":
        if len(table) < 2 or any(b[0] <= a[0] for a, b in zip(table, table[1:])):
            raise VehicleError(f"{where}: table needs >= 2 [command, thrust] rows with increasing commands")
    hyst = None
    if t.get("hysteresis"):
        h = t["hysteresis"]
        hyst = Hysteresis(float(h.get("c", 1.0)), float(h.get("lambda", 1.0)), float(h.get("b1", 0.346)))
        if not (hyst.c > 0 and hyst.lam > 0 and hyst.c > hyst.b1):
            raise VehicleError(f"{where}: hysteresis needs c > 0, lambda > 0 and c > b1 (seed 003 eq. 3)")
    if kind == "fin":
        limits = _fin(t, where, density_kg_m3)
    else:
        limits = {"max_forward_n": float(t["max_forward_n"]), "max_reverse_n": float(t["max_reverse_n"])}
    th = Thruster(
        name=str(t["name"]),
        position_m=np.array([float(x) for x in t["position_m"]]),
        direction=direction / norm,
        **limits,
        time_constant_s=float(t.get("time_constant_s", 0.0)),
        kind=kind, curve=curve, table=table,
        dead_zone=float(t.get("dead_zone", 0.0)),
        delay_s=float(t.get("delay_s", 0.0)),
        hysteresis=hyst,
        efficiency=float(t.get("efficiency", 1.0)),
    )
    if th.position_m.shape != (3,):
        raise VehicleError(f"{where}: position_m needs three numbers")
    if th.max_forward_n < 0 or th.max_reverse_n < 0 or th.time_constant_s < 0 or th.delay_s < 0:
        raise VehicleError(f"{where}: limits, time_constant_s and delay_s must be >= 0")
    if not 0.0 <= th.dead_zone < 1.0 or not 0.0 <= th.efficiency <= 1.0:
        raise VehicleError(f"{where}: dead_zone must be in [0, 1) and efficiency in [0, 1]")
    return th


def load_vehicle(name_or_path: str | Path, env: Environment | None = None) -> VehicleModel:
    path = resolve_vehicle_path(name_or_path)
    env = env or Environment()
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise VehicleError(f"cannot read vehicle file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise VehicleError(f"{path}: {exc}") from None
    if not isinstance(doc, dict):
        raise VehicleError(f"{path}: not a mapping")
    try:
        rb = doc["rigid_body"]
        hydro = doc["hydrodynamics"]
        mass = float(rb["mass_kg"])
        inertia = np.array([float(x) for x in rb["inertia_kg_m2"]])
        added = -_vector(hydro["added_mass"], _AXES_ADDED, f"{path}: hydrodynamics.added_mass")
        lin = -_vector(hydro["linear_damping"], _AXES_LINEAR, f"{path}: hydrodynamics.linear_damping")
        quad = -_vector(hydro["quadratic_damping"], _AXES_QUAD, f"{path}: hydrodynamics.quadratic_damping")
        buoyancy = mass * env.gravity_m_s2 + float(rb["residual_buoyancy_n"])
        r_b = np.array([float(x) for x in rb["r_b_m"]])
        thrusters = []
        for i, t in enumerate(doc["thrusters"]):
            where = f"{path}: thrusters[{i}]"
            try:
                thrusters.append(_thruster(t, where, env.water_density_kg_m3))
            except KeyError as exc:
                raise VehicleError(f"{where}: missing entry {exc.args[0]!r}") from None
            except (TypeError, ValueError) as exc:
                if isinstance(exc, VehicleError):
                    raise
                raise VehicleError(f"{where}: {exc}") from None
        mask = doc.get("dof_mask", [1] * 6)
        if len(mask) != 6 or any(m not in (0, 1, True, False) for m in mask):
            raise VehicleError(f"{path}: dof_mask needs six 0/1 entries ({', '.join(DOF_NAMES)})")
        dof_mask = tuple(bool(m) for m in mask)
    except KeyError as exc:
        raise VehicleError(f"{path}: missing entry {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        if isinstance(exc, VehicleError):
            raise
        raise VehicleError(f"{path}: {exc}") from None
    if inertia.shape != (3,) or r_b.shape != (3,):
        raise VehicleError(f"{path}: inertia_kg_m2 and r_b_m need three numbers each")
    if mass <= 0 or (inertia <= 0).any():
        raise VehicleError(f"{path}: mass and inertia must be > 0")
    if (added < 0).any() or (lin < 0).any() or (quad < 0).any():
        raise VehicleError(f"{path}: added mass and damping derivatives must be <= 0 (Fossen's sign)")
    if not thrusters:
        raise VehicleError(f"{path}: no thrusters")
    M = np.diag(np.concatenate([[mass] * 3, inertia]) + added)
    return VehicleModel(
        name=str(doc.get("name", path.stem)),
        mass_kg=mass,
        inertia_kg_m2=inertia,
        added_mass=added,
        linear_damping=lin,
        quadratic_damping=quad,
        buoyancy_n=buoyancy,
        height_m=float(rb.get("height_m", 0.5)),
        r_b_m=r_b,
        thrusters=tuple(thrusters),
        sensors=dict(doc.get("sensors", {}) or {}),
        M=M,
        M_inv=np.linalg.inv(M),
        dof_mask=dof_mask,
        _g=env.gravity_m_s2,
        extra={k: doc[k] for k in ("control_quantity", "heading_dead_time") if k in doc},
    )
