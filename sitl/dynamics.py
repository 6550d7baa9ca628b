"""6-DOF rigid body in water, Fossen's equation of motion (seed 001 eq. 1-5, 10).

    eta_dot = J(eta) nu
    M nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

State vector x (13,): position NED (m), attitude quaternion (w, x, y, z) body
to NED, body velocity nu = [u v w p q r] (m/s, rad/s). The body origin is the
centre of gravity. nu_r = nu - [R^T v_current; 0] is the velocity relative
to the water (an irrotational current, Fossen 2021 section 10.3).

Pure functions, nothing mutated: ``derivative`` is f(x, tau) and ``rk4``
integrates any such f. ``Plant`` bundles a vehicle and an environment into
the f the integrator wants.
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


class Plant:
    """The right-hand side f(x, tau) of one vehicle in one environment."""

    def __init__(self, vehicle: VehicleModel, env: Environment, options: PlantOptions = PlantOptions()):
        self.vehicle = vehicle
        self.env = env
        self.options = options
        self._m = vehicle.mass_kg
        self._inertia = vehicle.inertia_kg_m2
        self._added_lin = vehicle.added_mass[:3]
        self._added_rot = vehicle.added_mass[3:]
        self._d_lin = tuple(float(c) for c in (vehicle.linear_damping if options.damping else np.zeros(6)))
        self._d_quad = tuple(float(c) for c in (vehicle.quadratic_damping if options.damping else np.zeros(6)))
        self._M_inv = vehicle.M_inv
        self._W = vehicle.weight_n
        self._B = vehicle.buoyancy_n
        self._r_b = vehicle.r_b_m
        self._height = vehicle.height_m
        if np.count_nonzero(vehicle.M - np.diag(np.diag(vehicle.M))):
            raise ValueError("the fast plant needs a diagonal M (body origin at the CG, diagonal added mass)")
        self._restoring = options.restoring
        self._I = tuple(float(i) for i in self._inertia)
        self._A = tuple(float(a) for a in vehicle.added_mass)
        self._M_inv_diag = tuple(float(1.0 / mm) for mm in np.diag(vehicle.M))
        self._current = tuple(float(c) for c in env.current_ned_m_s)

    def restoring_wrench(self, R: np.ndarray, depth_m: float) -> np.ndarray:
        """-g(eta): weight at the CG plus buoyancy at r_b, in body axes (Fossen 2021 eq. 4.6)."""
        if not self.options.restoring:
            return np.zeros(6)
        down_b = R[2]                      # NED down axis seen in body axes (R^T e3)
        f_w = self._W * down_b
        f_b = -self._B * submerged_fraction(depth_m, self._height) * down_b
        return np.concatenate([f_w + f_b, np.cross(self._r_b, f_b)])

    def derivative(self, x, tau) -> list[float]:
        """f(x, tau) in plain Python floats: numpy's per-call overhead costs more
        than the arithmetic at this size (shared/notes/lockstep-performance.md).
        Same equations as ``reference_derivative``; a test holds them equal."""
        n, e, d, qw, qx, qy, qz, u, v, w, p, q, r = x
        X, Y, Z, K, M, N = tau
        # R (body -> NED) from the quaternion.
        r00 = 1 - 2 * (qy * qy + qz * qz); r01 = 2 * (qx * qy - qw * qz); r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz); r11 = 1 - 2 * (qx * qx + qz * qz); r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy); r21 = 2 * (qy * qz + qw * qx); r22 = 1 - 2 * (qx * qx + qy * qy)
        cn, ce, cd = self._current
        ur = u - (r00 * cn + r10 * ce + r20 * cd)
        vr = v - (r01 * cn + r11 * ce + r21 * cd)
        wr = w - (r02 * cn + r12 * ce + r22 * cd)
        m = self._m
        Ix, Iy, Iz = self._I
        A1, A2, A3, A4, A5, A6 = self._A
        # a_l = A_l v_r, a_r = A_r w
        al1, al2, al3 = A1 * ur, A2 * vr, A3 * wr
        ar1, ar2, ar3 = A4 * p, A5 * q, A6 * r
        # Coriolis: [w x (m v + a_l); w x (I w + a_r) + v_r x a_l]
        mv1, mv2, mv3 = m * u + al1, m * v + al2, m * w + al3
        h1, h2, h3 = Ix * p + ar1, Iy * q + ar2, Iz * r + ar3
        c1 = q * mv3 - r * mv2
        c2 = r * mv1 - p * mv3
        c3 = p * mv2 - q * mv1
        c4 = q * h3 - r * h2 + vr * al3 - wr * al2
        c5 = r * h1 - p * h3 + wr * al1 - ur * al3
        c6 = p * h2 - q * h1 + ur * al2 - vr * al1
        # Damping, seed 001 eq. 3-5.
        L1, L2, L3, L4, L5, L6 = self._d_lin
        Q1, Q2, Q3, Q4, Q5, Q6 = self._d_quad
        d1 = (L1 + Q1 * abs(ur)) * ur
        d2 = (L2 + Q2 * abs(vr)) * vr
        d3 = (L3 + Q3 * abs(wr)) * wr
        d4 = (L4 + Q4 * abs(p)) * p
        d5 = (L5 + Q5 * abs(q)) * q
        d6 = (L6 + Q6 * abs(r)) * r
        # Restoring: (W - B) along NED down seen in body axes, moment r_b x (-B down_b).
        if self._restoring:
            B = self._B
            sub = (d + 0.5 * self._height) / self._height
            if sub < 1.0:
                B *= sub if sub > 0.0 else 0.0
            net = self._W - B
            g1, g2, g3 = net * r20, net * r21, net * r22
            bx, by, bz = self._r_b
            fb1, fb2, fb3 = -B * r20, -B * r21, -B * r22
            g4 = by * fb3 - bz * fb2
            g5 = bz * fb1 - bx * fb3
            g6 = bx * fb2 - by * fb1
        else:
            g1 = g2 = g3 = g4 = g5 = g6 = 0.0
        f1 = X + g1 - c1 - d1
        f2 = Y + g2 - c2 - d2
        f3 = Z + g3 - c3 - d3
        f4 = K + g4 - c4 - d4
        f5 = M + g5 - c5 - d5
        f6 = N + g6 - c6 - d6
        (i11, i22, i33, i44, i55, i66) = self._M_inv_diag
        return [
            r00 * u + r01 * v + r02 * w,
            r10 * u + r11 * v + r12 * w,
            r20 * u + r21 * v + r22 * w,
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q + qz * p - qx * r),
            0.5 * (qw * r + qx * q - qy * p),
            i11 * f1, i22 * f2, i33 * f3, i44 * f4, i55 * f5, i66 * f6,
        ]

    def reference_derivative(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The same f(x, tau) written the straightforward numpy way (the baseline)."""
        q = x[3:7]
        nu = x[7:13]
        R = quat_to_rotation(q)
        v, w = nu[:3], nu[3:]
        current_b = R.T @ self.env.current_ned_m_s
        d_lin, d_quad = np.array(self._d_lin), np.array(self._d_quad)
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
        damping = (d_lin + d_quad * np.abs(nu_r)) * nu_r      # seed 001 eq. 3-5
        nu_dot = self._M_inv @ (tau + self.restoring_wrench(R, x[2]) - coriolis - damping)

        qw, qx, qy, qz = q
        p, qq, r = w
        q_dot = 0.5 * np.array([                                           # q_dot = 1/2 q (x) (0, w)
            -qx * p - qy * qq - qz * r,
            qw * p + qy * r - qz * qq,
            qw * qq + qz * p - qx * r,
            qw * r + qx * qq - qy * p,
        ])
        return np.concatenate([R @ v, q_dot, nu_dot])

    def kinetic_energy(self, x: np.ndarray) -> float:
        """1/2 nu^T M nu, conserved when damping and restoring forces are off."""
        nu = x[7:13]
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


def step(plant: Plant, x, tau, dt: float) -> list[float]:
    """Integrate one physics step of the fast plant and renormalise the quaternion."""
    x = rk4(plant.derivative, x, tau, dt)
    n = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6]) ** -0.5
    x[3] *= n; x[4] *= n; x[5] *= n; x[6] *= n
    return x


def initial_state(position_ned_m=(0.0, 0.0, 0.0), rpy_rad=(0.0, 0.0, 0.0), nu=None) -> np.ndarray:
    x = np.zeros(13)
    x[0:3] = position_ned_m
    x[3:7] = quat_from_euler(*rpy_rad)
    if nu is not None:
        x[7:13] = nu
    return x
