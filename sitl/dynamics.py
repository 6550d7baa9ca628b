"""6-DOF rigid body in water, Fossen's equation of motion (seed 001 eq. 1-5, 10).

    eta_dot = J(eta) nu
    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

State vector x (13,): position NED (m), attitude quaternion (w, x, y, z) body
to NED, body velocity nu = [u v w p q r] (m/s, rad/s). The body origin is the
centre of gravity. nu_r = nu - [R^T v_c; 0] is the velocity relative to the
water, v_c the earth-frame current (irrotational; Fossen 2021 section 10.3).
The current is held constant over one physics step, so
nu_c_dot = [-w x R^T v_c; 0] and M nu_dot = tau - g - C_RB(nu) nu
- C_A(nu_r) nu_r - D(nu_r) nu_r + M_A nu_c_dot (Fossen 2021 eq. 10.138 with
nu_r_dot = nu_dot - nu_c_dot). Degrees of freedom the vehicle file holds
(``dof_mask``) get zero acceleration: a 3-DOF vessel is this model with
heave, roll and pitch held.

Two implementations of the same f: ``reference_derivative`` is the
straightforward numpy form; the fast path is plain-float Python generated
once per plant from one template (``_BODY``) with the vehicle's constants
inlined: ``Plant.derivative`` and a fused RK4 ``Plant.step`` that evaluates
the four stages without building a list or calling a function per stage
(docs/REFERENCES.md: numpy's per-call overhead dominates
at this size). Tests hold the three equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .environment import Environment
from .vehicle import VehicleModel


def submerged_fraction(depth_m: float, height_m: float) -> float:
    """Share of the hull below the free surface, the hull spanning depth +/- height/2.
    At the surface buoyancy falls off with it, so a vehicle floats instead of flying."""
    s = (depth_m + 0.5 * height_m) / height_m
    return 0.0 if s <= 0.0 else 1.0 if s >= 1.0 else s


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix R (body -> NED) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(w, x, y, z) of the zyx Euler angles (Fossen 2021 eq. 2.83)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def quat_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """zyx Euler angles (roll, pitch, yaw) in radians of (w, x, y, z)."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - x * z), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return float(roll), float(pitch), float(yaw)


@dataclass(frozen=True)
class PlantOptions:
    """Switches used by validation tests (energy conservation needs both off)."""

    damping: bool = True
    restoring: bool = True


# One evaluation of f(x, tau) in plain floats. Inputs: n e d qw qx qy qz u v w p q r,
# X Y Z K M N (tau), cn ce cd (current, NED); outputs _n ... _r. Upper-case
# names in braces are the vehicle's constants, inlined as literals.
_BODY = """
r00 = 1.0 - 2.0 * (qy * qy + qz * qz); r01 = 2.0 * (qx * qy - qw * qz); r02 = 2.0 * (qx * qz + qw * qy)
r10 = 2.0 * (qx * qy + qw * qz); r11 = 1.0 - 2.0 * (qx * qx + qz * qz); r12 = 2.0 * (qy * qz - qw * qx)
r20 = 2.0 * (qx * qz - qw * qy); r21 = 2.0 * (qy * qz + qw * qx); r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
ucb = r00 * cn + r10 * ce + r20 * cd
vcb = r01 * cn + r11 * ce + r21 * cd
wcb = r02 * cn + r12 * ce + r22 * cd
ur = u - ucb; vr = v - vcb; wr = w - wcb
al1 = {A1} * ur; al2 = {A2} * vr; al3 = {A3} * wr
mv1 = {m} * u + al1; mv2 = {m} * v + al2; mv3 = {m} * w + al3
h1 = {IA4} * p; h2 = {IA5} * q; h3 = {IA6} * r
aur = abs(ur); avr = abs(vr); awr = abs(wr)
f1 = X + {net} * r20 - (q * mv3 - r * mv2) - ({L1} + {Q1} * aur) * ur + {A1} * (r * vcb - q * wcb)
f2 = Y + {net} * r21 - (r * mv1 - p * mv3) - ({L2} + {Q2} * avr) * vr + {A2} * (p * wcb - r * ucb)
f3 = Z + {net} * r22 - (p * mv2 - q * mv1) - ({L3} + {Q3} * awr) * wr + {A3} * (q * ucb - p * vcb)
f4 = K - (q * h3 - r * h2 + vr * al3 - wr * al2) - ({L4} + {Q4} * abs(p)) * p
f5 = M - (r * h1 - p * h3 + wr * al1 - ur * al3) - ({L5} + {Q5} * abs(q)) * q
f6 = N - (p * h2 - q * h1 + ur * al2 - vr * al1) - ({L6} + {Q6} * abs(r)) * r
sub = (d + {half_h}) * {inv_h}
if sub < 1.0:
    # Near the surface buoyancy shrinks with the submerged share: correct the
    # full-buoyancy terms above by the lost part (B0 (1 - sub)) along down_b.
    lost = {B0} * (1.0 - (sub if sub > 0.0 else 0.0))
    f1 += lost * r20; f2 += lost * r21; f3 += lost * r22
    fb1 = lost * r20; fb2 = lost * r21; fb3 = lost * r22
    f4 += {by} * fb3 - {bz} * fb2; f5 += {bz} * fb1 - {bx} * fb3; f6 += {bx} * fb2 - {by} * fb1
f4 += {Bby} * r22 - {Bbz} * r21
f5 += {Bbz} * r20 - {Bbx} * r22
f6 += {Bbx} * r21 - {Bby} * r20
_n = r00 * u + r01 * v + r02 * w
_e = r10 * u + r11 * v + r12 * w
_d = r20 * u + r21 * v + r22 * w
_qw = -0.5 * (qx * p + qy * q + qz * r)
_qx = 0.5 * (qw * p + qy * r - qz * q)
_qy = 0.5 * (qw * q + qz * p - qx * r)
_qz = 0.5 * (qw * r + qx * q - qy * p)
_u = {i1} * f1; _v = {i2} * f2; _w = {i3} * f3; _p = {i4} * f4; _q = {i5} * f5; _r = {i6} * f6
"""

_STATE = ("n", "e", "d", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r")


def _indent(text: str, spaces: int = 4) -> str:
    pad = " " * spaces
    return "".join(pad + line + "\n" if line.strip() else "\n" for line in text.strip("\n").split("\n"))


def _generate(constants: dict) -> tuple:
    """Source of the fast derivative and the fused RK4 step with ``constants`` inlined."""
    body = _indent(_BODY.format(**{k: repr(float(v)) for k, v in constants.items()}))
    S = _STATE
    lines = ["def derivative(x, tau, current):",
             "    " + ", ".join(S) + " = x",
             "    X, Y, Z, K, M, N = tau",
             "    cn, ce, cd = current",
             body,
             "    return [" + ", ".join("_" + s for s in S) + "]",
             "",
             "def step(x, tau, current, dt):",
             "    X, Y, Z, K, M, N = tau",
             "    cn, ce, cd = current",
             "    h = 0.5 * dt",
             "    " + ", ".join(s + "0" for s in S) + " = x",
             "    " + ", ".join(S) + " = x"]
    for stage, (acc, nxt) in enumerate((("=", "h"), ("+= 2.0 *", "h"), ("+= 2.0 *", "dt"), ("+=", None))):
        lines.append(f"    # RK4 stage {stage + 1}")
        lines.append(body)
        lines.append("    " + "; ".join(f"a_{s} {acc} _{s}" for s in S))
        if nxt:
            lines.append("    " + "; ".join(f"{s} = {s}0 + {nxt} * _{s}" for s in S))
    lines.append("    s6 = dt / 6.0")
    lines.append("    " + "; ".join(f"{s} = {s}0 + s6 * a_{s}" for s in S))
    lines.append("    k = (qw * qw + qx * qx + qy * qy + qz * qz) ** -0.5")
    lines.append("    return [n, e, d, qw * k, qx * k, qy * k, qz * k, u, v, w, p, q, r]")
    return "\n".join(lines) + "\n"


class Plant:
    """The right-hand side f(x, tau) of one vehicle in one environment, and its RK4 step.

    ``current_ned_m_s`` is the water current held over the next step; the
    server sets it from the sea model before each step (``set_current``)."""

    def __init__(self, vehicle: VehicleModel, env: Environment, options: PlantOptions = PlantOptions()):
        self.vehicle = vehicle
        self.env = env
        self.options = options
        if np.count_nonzero(vehicle.M - np.diag(np.diag(vehicle.M))):
            raise ValueError("the plant needs a diagonal M (body origin at the CG, diagonal added mass)")
        self._m = vehicle.mass_kg
        self._inertia = vehicle.inertia_kg_m2
        self._added_lin = vehicle.added_mass[:3]
        self._added_rot = vehicle.added_mass[3:]
        zeros = np.zeros(6)
        self._d_lin = vehicle.linear_damping if options.damping else zeros
        self._d_quad = vehicle.quadratic_damping if options.damping else zeros
        self._mask = np.array([1.0 if m else 0.0 for m in vehicle.dof_mask])
        self._M_inv = vehicle.M_inv * self._mask[:, None]          # held DOFs: no acceleration
        self._W = vehicle.weight_n if options.restoring else 0.0
        self._B = vehicle.buoyancy_n if options.restoring else 0.0
        self._r_b = vehicle.r_b_m
        self._height = vehicle.height_m
        self.current_ned_m_s = tuple(float(c) for c in env.current_ned_m_s)
        A = vehicle.added_mass
        I = vehicle.inertia_kg_m2
        bx, by, bz = (float(c) for c in self._r_b)
        c = {"m": self._m, "net": self._W - self._B, "B0": self._B,
             "half_h": 0.5 * self._height, "inv_h": 1.0 / self._height,
             "bx": bx, "by": by, "bz": bz,
             # -B down_b acts at r_b: moment r_b x (-B down_b), down_b = (r20, r21, r22)
             "Bbx": -self._B * bx, "Bby": -self._B * by, "Bbz": -self._B * bz}
        for i in range(6):
            c[f"A{i + 1}"] = A[i]
            c[f"L{i + 1}"] = self._d_lin[i]
            c[f"Q{i + 1}"] = self._d_quad[i]
            c[f"i{i + 1}"] = float(np.diag(self._M_inv)[i])
        for i in range(3):
            c[f"IA{i + 4}"] = I[i] + A[i + 3]
        self.source = _generate(c)
        namespace: dict = {}
        exec(compile(self.source, f"<plant {vehicle.name}>", "exec"), namespace)
        self._derivative = namespace["derivative"]
        self._step = namespace["step"]

    def set_current(self, current_ned_m_s) -> None:
        self.current_ned_m_s = (float(current_ned_m_s[0]), float(current_ned_m_s[1]), float(current_ned_m_s[2]))

    def constrain(self, x) -> list[float]:
        """x with the velocities of held DOFs set to 0 (a held DOF stays where it starts)."""
        x = [float(v) for v in x]
        for i, free in enumerate(self.vehicle.dof_mask):
            if not free:
                x[7 + i] = 0.0
        return x

    def flow(self, x) -> tuple[float, float, float, float, float, float]:
        """(u_r, v_r, w_r, p, q, r): the body's velocity through the water (the current taken off, in
        body axes) and its rates, what a fin's lift sees."""
        qw, qx, qy, qz = x[3], x[4], x[5], x[6]
        cn, ce, cd = self.current_ned_m_s
        # R^T c: the current in body axes (R's columns are the body axes in NED)
        cu = (1.0 - 2.0 * (qy * qy + qz * qz)) * cn + 2.0 * (qx * qy + qw * qz) * ce + 2.0 * (qx * qz - qw * qy) * cd
        cv = 2.0 * (qx * qy - qw * qz) * cn + (1.0 - 2.0 * (qx * qx + qz * qz)) * ce + 2.0 * (qy * qz + qw * qx) * cd
        cw = 2.0 * (qx * qz + qw * qy) * cn + 2.0 * (qy * qz - qw * qx) * ce + (1.0 - 2.0 * (qx * qx + qy * qy)) * cd
        return x[7] - cu, x[8] - cv, x[9] - cw, x[10], x[11], x[12]

    def derivative(self, x, tau) -> list[float]:
        """f(x, tau) in plain floats (generated; same equations as ``reference_derivative``)."""
        return self._derivative(x, tau, self.current_ned_m_s)

    def step(self, x, tau, dt: float) -> list[float]:
        """One fused RK4 step of dt with tau and the current held; quaternion renormalised."""
        return self._step(x, tau, self.current_ned_m_s, dt)

    def restoring_wrench(self, R: np.ndarray, depth_m: float) -> np.ndarray:
        """-g(eta): weight at the CG plus buoyancy at r_b, in body axes (Fossen 2021 eq. 4.6)."""
        down_b = R[2]                      # NED down axis seen in body axes (R^T e3)
        f_w = self._W * down_b
        f_b = -self._B * submerged_fraction(depth_m, self._height) * down_b
        return np.concatenate([f_w + f_b, np.cross(self._r_b, f_b)])

    def reference_derivative(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The same f(x, tau) written the straightforward numpy way (the baseline)."""
        x = np.asarray(x, dtype=float)
        q = x[3:7]
        nu = x[7:13]
        R = quat_to_rotation(q)
        v, w = nu[:3], nu[3:]
        current_b = R.T @ np.asarray(self.current_ned_m_s)
        v_r = v - current_b
        nu_r = np.concatenate([v_r, w])
        # Coriolis and centripetal terms, evaluated as vectors (seed 001 eq. 2):
        # C_RB(nu) nu = [w x (m v); w x (I w)],
        # C_A(nu_r) nu_r = [w x (A_l v_r); v_r x (A_l v_r) + w x (A_r w)].
        a_l = self._added_lin * v_r
        a_r = self._added_rot * w
        coriolis = np.concatenate([
            np.cross(w, self._m * v) + np.cross(w, a_l),
            np.cross(w, self._inertia * w) + np.cross(v_r, a_l) + np.cross(w, a_r),
        ])
        damping = (self._d_lin + self._d_quad * np.abs(nu_r)) * nu_r      # seed 001 eq. 3-5
        nu_c_dot = np.concatenate([-np.cross(w, current_b), np.zeros(3)])  # d/dt R^T v_c, v_c constant
        added_current = np.concatenate([self._added_lin, self._added_rot]) * nu_c_dot
        nu_dot = self._M_inv @ (np.asarray(tau, dtype=float) + self.restoring_wrench(R, x[2])
                                - coriolis - damping + added_current)
        qw, qx, qy, qz = q
        p, qq, r = w
        q_dot = 0.5 * np.array([                                           # q_dot = 1/2 q (x) (0, w)
            -qx * p - qy * qq - qz * r,
            qw * p + qy * r - qz * qq,
            qw * qq + qz * p - qx * r,
            qw * r + qx * qq - qy * p,
        ])
        return np.concatenate([R @ v, q_dot, nu_dot])

    def kinetic_energy(self, x) -> float:
        """1/2 nu^T M nu, conserved when damping and restoring forces are off (no current)."""
        nu = np.asarray(x[7:13], dtype=float)
        return 0.5 * float(nu @ self.vehicle.M @ nu)


def rk4(f, x, u, dt: float) -> list[float]:
    """One classical Runge-Kutta step of x_dot = f(x, u), u held over the step.
    x is any sequence of floats; the result is a new list."""
    h = 0.5 * dt
    k1 = f(x, u)
    k2 = f([a + h * b for a, b in zip(x, k1)], u)
    k3 = f([a + h * b for a, b in zip(x, k2)], u)
    k4 = f([a + dt * b for a, b in zip(x, k3)], u)
    s = dt / 6.0
    return [a + s * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


def rk4_numpy(f, x: np.ndarray, u, dt: float) -> np.ndarray:
    """The textbook numpy RK4 (the benchmark's baseline), quaternion renormalised."""
    k1 = f(x, u); k2 = f(x + 0.5 * dt * k1, u); k3 = f(x + 0.5 * dt * k2, u); k4 = f(x + dt * k3, u)
    x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    x[3:7] /= np.linalg.norm(x[3:7])
    return x


def step(plant: Plant, x, tau, dt: float) -> list[float]:
    """Integrate one physics step of the fast plant (fused RK4, quaternion renormalised)."""
    return plant.step(x, tau, dt)


def settle(plant: Plant, x0, seconds: float = 60.0, dt: float = 0.01) -> list[float]:
    """The state of a vehicle that has been in the water a while before the run: adrift with the
    current and, if it starts at the surface, floating at its draft with the roll and pitch the sea
    gives it. North, east and heading are put back to x0's, so the run starts where it was asked to.

    A vehicle put in at rest instead sinks to its draft and is dragged up to the current's speed in
    the first seconds, and an autopilot aligning its attitude then sees an accelerating hull.
    """
    x = [float(v) for v in x0]
    r0 = quat_to_rotation(np.asarray(x[3:7]))
    x[7:10] = [float(c) for c in r0.T @ np.asarray(plant.current_ned_m_s)]
    if x[2] < plant.vehicle.height_m and seconds > 0.0:       # at or near the surface: let it float up
        tau = [0.0] * 6
        for _ in range(int(round(seconds / dt))):
            x = plant.step(x, tau, dt)
        roll, pitch, _ = quat_to_euler(np.asarray(x[3:7]))
        _, _, yaw0 = quat_to_euler(np.asarray(x0[3:7]))
        v_ned = quat_to_rotation(np.asarray(x[3:7])) @ np.asarray(x[7:10])
        q = quat_from_euler(roll, pitch, yaw0)
        x[0], x[1] = float(x0[0]), float(x0[1])
        x[3:7] = [float(c) for c in q]
        x[7:10] = [float(c) for c in quat_to_rotation(q).T @ v_ned]
    return plant.constrain(x)


def initial_state(position_ned_m=(0.0, 0.0, 0.0), rpy_rad=(0.0, 0.0, 0.0), nu=None) -> np.ndarray:
    x = np.zeros(13)
    x[0:3] = position_ned_m
    x[3:7] = quat_from_euler(*rpy_rad)
    if nu is not None:
        x[7:13] = nu
    return x
