"""The autopilot's own vehicle description (params/frames/NAME.yaml), parsed once into a typed model.

What the autopilot may know of its vehicle (docs/NOMINAL_MODEL.md): the thrusters' geometry and
limits (the frame, as ArduSub's motor matrix) and a nominal model (rigid body, hydrodynamic
coefficients in Fossen's notation and signs). Allocation, the fault monitor's thruster check and
guidance's manoeuvring predictor all read this one model, so a thruster means the same to each:
``kind: force`` pushes along ``direction`` at ``position_m`` (wrench column [d, r x d]), ``kind:
moment`` is a pure moment about ``direction`` (column [0, d]; seed 002's tau_q, tau_r), its limits
in N m. ``kind: fin`` (a rudder or stern plane) is flown as the moment its lift makes about the
centre of gravity, r x d: lift k delta u^2 with k = rho A C_L_delta / 2, so its limits are those at
``reference_speed_m_s`` and allocation rescales them with the speed (control/allocation.py); the
lift's side force is left to the loops, as a torpedo's autopilot does. Data only: the autopilot
never reads the simulator's plant files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml


@dataclass(frozen=True)
class Thruster:
    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]     # unit vector (normalised on load)
    max_forward_n: float                      # N, or N m for a moment
    max_reverse_n: float
    kind: str = "force"                       # "force", "moment" or "fin" (a moment whose limits scale with u^2)
    time_constant_s: float = 0.0              # rotor lag
    delay_s: float = 0.0                      # transport delay of the thrust (seed 001's 3 s on the heading)
    reference_speed_m_s: float = 0.0          # a fin: the speed its limits are given at
    min_speed_m_s: float = 0.0                # a fin: allocation takes the speed as at least this

    @property
    def is_moment(self) -> bool:
        return self.kind in ("moment", "fin")

    @property
    def column(self) -> tuple[float, ...]:
        """The body wrench (X Y Z K M N) of one newton (or newton-metre) of this thruster."""
        d = self.direction
        if self.is_moment:
            return (0.0, 0.0, 0.0, *d)
        r = self.position_m
        return (*d, r[1] * d[2] - r[2] * d[1], r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0])


@dataclass(frozen=True)
class AxisModel:
    """One axis of (m - X_udot) v' = tau + linear v + quadratic |v| v + restoring (Fossen's signs)."""

    name: str
    index: int             # position in the wrench (X Y Z K M N) and in nu (u v w p q r)
    inertia: float         # rigid + added, kg or kg m^2
    linear: float          # X_u, Z_w, N_r (negative)
    quadratic: float       # X_uu, Z_ww, N_rr (negative)
    restoring: float       # constant force in body axes when level (heave: W - B, FRD), N
    capability: float      # force the frame can give on this axis alone (min of forward/reverse), N or N m


@dataclass(frozen=True)
class NominalModel:
    mass_kg: float
    added: tuple           # (-X_udot, -Y_vdot, -Z_wdot, -K_pdot, -M_qdot, -N_rdot), positive
    inertia_kg_m2: tuple   # (I_x, I_y, I_z)
    thruster_tau_s: float  # mean rotor lag
    axes: tuple            # AxisModel for surge, heave, yaw (the thruster check's axes)
    delays_s: tuple = (0.0, 0.0, 0.0)   # transport delay of the thrust on each of those axes
    sway: AxisModel | None = None       # not checked (seed 001 does not identify it); the manoeuvring predictor's
    sway_delay_s: float = 0.0
    added_mass_coriolis: bool = True    # False: the predictor leaves C_A out (hydrodynamics.added_mass_coriolis)
    pitch: AxisModel | None = None      # M_q, M_qq (seed 002's trajectory law observes its disturbance with it)
    bg_m: float = 0.0                   # z_G - z_B: the pitch restoring moment is W bg sin(theta)


@dataclass(frozen=True)
class VehicleDescription:
    name: str
    thrusters: tuple[Thruster, ...]
    model: NominalModel | None          # None when the file has no (complete) nominal model
    model_error: str = ""               # why there is none


def _fin(t: dict, pos: tuple, d: tuple) -> Thruster:
    """A fin as the moment of its lift: about r x d, limit k delta_max U_ref^2 |r x d| N m."""
    k, deflection = float(t["lift_n_s2_m2_rad"]), math.radians(float(t["max_deflection_deg"]))
    speed, floor = float(t["reference_speed_m_s"]), float(t.get("min_speed_m_s", 0.3))
    if not (k > 0 and 0 < deflection <= math.pi / 2 and speed > 0 and 0 < floor <= speed):
        raise ValueError("a fin needs lift_n_s2_m2_rad > 0, 0 < max_deflection_deg <= 90 and "
                         "0 < min_speed_m_s <= reference_speed_m_s")
    arm = (pos[1] * d[2] - pos[2] * d[1], pos[2] * d[0] - pos[0] * d[2], pos[0] * d[1] - pos[1] * d[0])
    lever = math.sqrt(sum(x * x for x in arm))
    if not lever > 0:
        raise ValueError("a fin at the centre of gravity, or lifting through it, makes no moment")
    limit = k * deflection * speed * speed * lever
    return Thruster(str(t["name"]), pos, tuple(x / lever for x in arm), limit, limit, "fin",
                    float(t.get("time_constant_s", 0.0)), 0.0, speed, floor)


def _thruster(t: dict) -> Thruster:
    kind = str(t.get("kind", "force"))
    if kind not in ("force", "moment", "fin"):
        raise ValueError(f"kind {kind!r} is not force, moment or fin")
    d = tuple(map(float, t["direction"]))
    n = math.sqrt(sum(x * x for x in d))
    if len(d) != 3 or not n > 0:
        raise ValueError(f"direction {t['direction']!r} is not a non-zero 3-vector")
    pos = tuple(map(float, t.get("position_m", (0.0, 0.0, 0.0))))
    if len(pos) != 3:
        raise ValueError(f"position_m {t['position_m']!r} is not a 3-vector")
    if kind == "fin":
        return _fin(t, pos, tuple(x / n for x in d))
    fwd, rev = float(t["max_forward_n"]), float(t["max_reverse_n"])
    lag, delay = float(t.get("time_constant_s", 0.0)), float(t.get("delay_s", 0.0))
    if not (fwd > 0 and rev > 0 and lag >= 0 and delay >= 0):
        raise ValueError("limits must be > 0, time_constant_s and delay_s >= 0")
    return Thruster(str(t["name"]), pos, tuple(x / n for x in d), fwd, rev, kind, lag, delay)


def _nominal_model(doc: dict, thrusters: tuple[Thruster, ...]) -> NominalModel:
    rb, hy = doc["rigid_body"], doc["hydrodynamics"]
    m = float(rb["mass_kg"])
    inertia = tuple(float(x) for x in rb["inertia_kg_m2"])
    am = hy["added_mass"]
    added = tuple(-float(am[k]) for k in ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"))
    lin, quad = hy["linear_damping"], hy["quadratic_damping"]
    buoy = float(rb.get("residual_buoyancy_n", 0.0))
    tau = sum(t.time_constant_s for t in thrusters) / len(thrusters)
    cap = axis_capability(thrusters)
    delay = [0.0] * 6
    for t in thrusters:
        # An axis's thrust arrives as late as its slowest contributor (seed 001's 3 s heading dead time).
        delay = [max(dl, t.delay_s) if abs(b) > 1e-9 else dl for dl, b in zip(delay, t.column, strict=False)]
    axes = (
        AxisModel("surge", 0, m + added[0], float(lin["X_u"]), float(quad["X_uu"]), 0.0, cap[0]),
        AxisModel("heave", 2, m + added[2], float(lin["Z_w"]), float(quad["Z_ww"]), -buoy, cap[2]),
        AxisModel("yaw", 5, inertia[2] + added[5], float(lin["N_r"]), float(quad["N_rr"]), 0.0, cap[5]),
    )
    sway = AxisModel("sway", 1, m + added[1], float(lin["Y_v"]), float(quad["Y_vv"]), 0.0, cap[1])
    coriolis = hy.get("added_mass_coriolis", True)
    if not isinstance(coriolis, bool):
        raise ValueError(f"hydrodynamics.added_mass_coriolis must be true or false, not {coriolis!r}")
    pitch = AxisModel("pitch", 4, inertia[1] + added[4], float(lin.get("M_q", 0.0)), float(quad.get("M_qq", 0.0)),
                      0.0, cap[4])
    bg = -float((rb.get("r_b_m") or (0.0, 0.0, 0.0))[2])     # origin at the CG: z_G - z_B = -z_B
    return NominalModel(m, added, inertia, tau, axes, (delay[0], delay[2], delay[5]), sway, delay[1], coriolis,
                        pitch, bg)


def load_vehicle(path: str | Path) -> VehicleDescription:
    """Parse a vehicle description. A bad or missing thruster raises ValueError naming the file and
    the thruster; a missing nominal model leaves ``model`` None with the reason in ``model_error``."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: not a vehicle description")
    thrusters = []
    for i, t in enumerate(doc.get("thrusters") or []):
        try:
            thrusters.append(_thruster(t))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"{path}: thruster {i}: {exc}") from None
    if not thrusters:
        raise ValueError(f"{path}: no thrusters")
    thrusters = tuple(thrusters)
    try:
        model, error = _nominal_model(doc, thrusters), ""
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        model, error = None, f"{path}: vehicle description lacks the nominal model: {exc!r}"
    return VehicleDescription(str(doc.get("name", Path(path).stem)), thrusters, model, error)


def load_frame(path: str | Path) -> list[Thruster]:
    """The thrusters of a vehicle description (what allocation needs)."""
    return list(load_vehicle(path).thrusters)


def axis_capability(thrusters) -> list[float]:
    """Force (N) or moment (N m) per body axis X Y Z K M N with every thruster pushing its best way
    on that axis alone (the lower of its forward and reverse limits)."""
    cap = [0.0] * 6
    for t in thrusters:
        f = min(t.max_forward_n, t.max_reverse_n)
        cap = [c + abs(b) * f for c, b in zip(cap, t.column, strict=False)]
    return cap


def load_nominal_model(path: str | Path) -> NominalModel:
    """The nominal model of a vehicle description; ValueError naming what is missing."""
    vehicle = load_vehicle(path)
    if vehicle.model is None:
        raise ValueError(vehicle.model_error)
    return vehicle.model


def steady_speed_m_s(surge_n: float, linear_n_s_m: float, quadratic_n_s2_m2: float) -> float:
    """The speed at which a surge force meets the drag X_u u + X_uu u^2 (positive coefficients)."""
    if quadratic_n_s2_m2 <= 0.0:
        return surge_n / linear_n_s_m if linear_n_s_m > 0.0 else math.inf
    a, b = quadratic_n_s2_m2, linear_n_s_m
    return (-b + math.sqrt(b * b + 4.0 * a * surge_n)) / (2.0 * a)
