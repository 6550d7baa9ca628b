"""Vehicles are data: a YAML file under params/vehicles/ becomes a VehicleModel.

The model holds the matrices of Fossen's equation in the form the plant needs
(M and its inverse, diagonal added mass and damping, restoring geometry) and
the thruster geometry. A missing or malformed entry raises VehicleError
naming the file and the entry.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .environment import Environment

VEHICLE_DIR = Path(__file__).resolve().parent.parent / "params" / "vehicles"

_AXES_ADDED = ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")
_AXES_LINEAR = ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r")
_AXES_QUAD = ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr")


class VehicleError(ValueError):
    """A vehicle file that cannot be used."""


@dataclass(frozen=True)
class Thruster:
    name: str
    position_m: np.ndarray       # body FRD, from the centre of gravity
    direction: np.ndarray        # unit vector of positive thrust
    max_forward_n: float
    max_reverse_n: float
    time_constant_s: float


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

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self._g

    _g: float = 9.80665

    def thrust_matrix(self) -> np.ndarray:
        """(6, n) map from thruster forces (N) to the body wrench [X Y Z K M N]."""
        cols = []
        for t in self.thrusters:
            cols.append(np.concatenate([t.direction, np.cross(t.position_m, t.direction)]))
        return np.array(cols).T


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


def load_vehicle(name_or_path: str | Path, env: Environment | None = None) -> VehicleModel:
    path = resolve_vehicle_path(name_or_path)
    env = env or Environment()
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise VehicleError(f"cannot read vehicle file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise VehicleError(f"{path}: {exc}") from None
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
        thrusters = tuple(
            Thruster(
                name=str(t["name"]),
                position_m=np.array([float(x) for x in t["position_m"]]),
                direction=np.array([float(x) for x in t["direction"]]) / np.linalg.norm(t["direction"]),
                max_forward_n=float(t["max_forward_n"]),
                max_reverse_n=float(t["max_reverse_n"]),
                time_constant_s=float(t["time_constant_s"]),
            )
            for t in doc["thrusters"]
        )
    except KeyError as exc:
        raise VehicleError(f"{path}: missing entry {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise VehicleError(f"{path}: {exc}") from None
    if inertia.shape != (3,) or r_b.shape != (3,):
        raise VehicleError(f"{path}: inertia_kg_m2 and r_b_m need three numbers each")
    if (added < 0).any() or (lin < 0).any() or (quad < 0).any():
        raise VehicleError(f"{path}: added mass and damping derivatives must be <= 0 (Fossen's sign)")
    M = np.diag(np.concatenate([[mass] * 3, inertia]) + added)
    return VehicleModel(
        name=str(doc.get("name", path.stem)),
        mass_kg=mass,
        inertia_kg_m2=inertia,
        added_mass=added,
        linear_damping=lin,
        quadratic_damping=quad,
        buoyancy_n=buoyancy,
        height_m=float(doc["rigid_body"].get("height_m", 0.5)),
        r_b_m=r_b,
        thrusters=thrusters,
        sensors=dict(doc.get("sensors", {})),
        M=M,
        M_inv=np.linalg.inv(M),
        _g=env.gravity_m_s2,
    )
