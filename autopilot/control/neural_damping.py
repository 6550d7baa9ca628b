"""Seed 003 section 4: the dynamic-surface neural-damping path-following law.

The real ship (x, y, psi, u, v, r) chases the virtual ship (x_d, y_d, psi_d)
of autopilot/guidance/virtual_ship.py. Step 1, kinematics (eqs. 18-22):

    x~ = x_d - x, y~ = y_d - y, z~ = |(x~, y~)|, psi_R = atan2(y~, x~),
    psi~ = psi_R - psi, mapped into (-pi/2, pi/2) by eq. 25,
    alpha_u = (x_d' cos psi_R + y_d' sin psi_R - v sin psi~ + k_z (z~ - zeta_xy)) / cos psi~,
    alpha_r = k_psi psi~ + psi_R',     zeta_xy = exp(-0.054 z~) (section 4.1),

then first-order dynamic-surface filters t_i beta_i' + beta_i = alpha_i
(eq. 23) so that alpha is never differentiated. Step 2, kinetics (eqs.
26-32), u~ = beta_u - u, r~ = beta_r - r:

    tau_i = lambda^_i Phi_i i~^3 + k_i i~ + m_i beta_i',      Phi_i = c / (2 m_i) R_i^T R_i,
    lambda^_i' = Gamma_i (Phi_i i~^6 - zeta_i (lambda^_i - lambda^_i0)),

where R_i is the Gaussian RBF vector of the network for f_i (25 nodes,
centres uniform in [-5, 5] m/s for f_u and [-1, 1] rad/s for f_r, width 5;
seed 003 section 5) on the body velocity (u, v, r), and lambda^_i the single
adaptive estimate of the squared norm of its weights: neural damping, so no
weight vector is learned. The cubic damping term, through c (the
hysteresis's slope, eq. 4), also dominates the hysteresis's bounded offset
d(tau): that is the law's hysteresis compensation; with ``adapt=False``
lambda^ stays at lambda^_0 (the "compensation off" variant of the
experiments).

Readings of the extracted text (docs/EXPERIMENTS.md): the feed-forward of
eq. 31 is written "+ beta_i'" (and eq. 38 bounds the residual (1 - c / m_i)
beta_i' that this leaves); we use m_i beta_i' / c, which cancels it
(``mass_feed_forward=False``: as printed). Eq. 22's second "cos psi_R" is
sin psi_R (from eq. 21). The paper's gains (section 5.2) are the defaults;
outputs are clipped to the actuator limits given by the vehicle description
(the paper has none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mathutil import wrap_pi


@dataclass(frozen=True)
class NeuralDampingGains:
    k_z: float = 1.2              # seed 003 section 5.2
    k_psi: float = 5.0
    k_u: float = 0.86e6
    k_r: float = 1.52e9
    gamma_u: float = 0.15
    gamma_r: float = 2.0
    zeta_u: float = 0.25
    zeta_r: float = 1.0
    lambda_u0: float = 5.0
    lambda_r0: float = 5.0
    standoff_m: float = 0.0       # least zeta_xy (ours; 0 = the paper's): a distance kept to the virtual ship
    t_u_s: float = 0.1            # DSC filter time constants (not given in the paper)
    t_r_s: float = 0.1
    c: float = 1.0                # hysteresis slope c of eq. 4 (the vehicle description's)
    mass_feed_forward: bool = True   # eq. 31's feed-forward as m_i beta_i' / c; False: "+ beta_i'" as printed
    nodes: int = 25
    width: float = 5.0
    centre_u_m_s: float = 5.0     # centres uniform in [-5, 5] m/s for f_u
    centre_r_rad_s: float = 1.0   # ... in [-1, 1] rad/s for f_r


@dataclass(frozen=True)
class ShipState:
    x_m: float
    y_m: float
    psi_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float


@dataclass(frozen=True)
class ShipTarget:
    """The virtual ship: position, heading and velocity in the earth frame."""

    x_m: float
    y_m: float
    psi_rad: float
    speed_m_s: float

    @property
    def velocity(self) -> tuple[float, float]:
        return self.speed_m_s * math.cos(self.psi_rad), self.speed_m_s * math.sin(self.psi_rad)


@dataclass(frozen=True)
class ShipCommand:
    tau_u_n: float
    tau_r_nm: float
    alpha_u_m_s: float            # the virtual controls
    alpha_r_rad_s: float
    z_m: float                    # distance to the virtual ship
    psi_err_rad: float            # psi~


def rbf(chi: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Gaussian RBF vector R(chi) (seed 003 eq. 14): exp(-|chi - mu_j|^2 / (2 width^2))."""
    d2 = ((chi[None, :] - centres) ** 2).sum(axis=1)
    return np.exp(-d2 / (2.0 * width * width))


def map_half_pi(theta: float) -> float:
    """Seed 003 eq. 25: an angle into (-pi/2, pi/2) by adding or removing pi."""
    theta = wrap_pi(theta)
    if theta >= math.pi / 2:
        return theta - math.pi
    if theta <= -math.pi / 2:
        return theta + math.pi
    return theta


def line_of_sight(ship: ShipState, target: ShipTarget) -> tuple[float, float, float, float, float]:
    """Step 1's geometry: (z~, psi_R, psi_R', the raw heading error psi_R - psi, z~')."""
    xd_dot, yd_dot = target.velocity
    c, s = math.cos(ship.psi_rad), math.sin(ship.psi_rad)
    x_dot = ship.u_m_s * c - ship.v_m_s * s
    y_dot = ship.u_m_s * s + ship.v_m_s * c
    ex, ey = target.x_m - ship.x_m, target.y_m - ship.y_m
    z = math.hypot(ex, ey)
    psi_r = math.atan2(ey, ex)                                        # seed 003 eq. 19
    ex_dot, ey_dot = xd_dot - x_dot, yd_dot - y_dot
    z2 = max(z * z, 1e-6)
    psi_r_dot = (ex * ey_dot - ey * ex_dot) / z2
    z_dot = (ex * ex_dot + ey * ey_dot) / max(z, 1e-3)
    return z, psi_r, psi_r_dot, wrap_pi(psi_r - ship.psi_rad), z_dot


class KinematicStep:
    """Step 1 (eqs. 18-25) and the dynamic-surface filters (eqs. 23-24), shared by both ship laws:
    the virtual controls alpha_u, alpha_r filtered into beta_u, beta_r and their rates."""

    def __init__(self, gains: NeuralDampingGains, u_max_m_s: float = math.inf, astern: bool = False):
        self.g, self.u_max, self.astern = gains, u_max_m_s, astern
        self.reset()

    def reset(self) -> None:
        self.beta_u: float | None = None
        self.beta_r = 0.0

    def update(self, ship: ShipState, target: ShipTarget, dt_s: float):
        """-> (alpha_u, alpha_r, beta_u, beta_r, beta_u', beta_r', z~, psi~); the filters advance by dt_s."""
        g = self.g
        z, psi_r, psi_r_dot, theta, _ = line_of_sight(ship, target)
        # Eq. 25 maps psi~ into (-pi/2, pi/2), which with the target behind asks a ship to go astern
        # at speed; a ship turns instead: psi~ stays the full bearing error, alpha_u is kept >= 0.
        psi_err = map_half_pi(theta) if self.astern else theta
        xd_dot, yd_dot = target.velocity
        # section 4.1; with navigation noise a bearing to a point ~1 m away is noise: keep a standoff
        zeta_xy = max(math.exp(-0.054 * z), g.standoff_m)
        # eq. 22; cos(psi~) is kept away from 0 (the law is undefined at +-pi/2)
        cos_e = math.copysign(max(abs(math.cos(psi_err)), 0.1), math.cos(psi_err))
        alpha_u = (xd_dot * math.cos(psi_r) + yd_dot * math.sin(psi_r) - ship.v_m_s * math.sin(psi_err)
                   + g.k_z * (z - zeta_xy)) / cos_e
        if not self.astern:
            alpha_u = min(max(alpha_u, 0.0), self.u_max)
        alpha_r = g.k_psi * psi_err + psi_r_dot
        if self.beta_u is None:                                        # eq. 23: beta_i(0) = alpha_i(0)
            self.beta_u, self.beta_r = alpha_u, alpha_r
        beta_u, beta_r = self.beta_u, self.beta_r
        beta_u_dot = (alpha_u - beta_u) / g.t_u_s                      # eq. 24
        beta_r_dot = (alpha_r - beta_r) / g.t_r_s
        self.beta_u += dt_s * beta_u_dot
        self.beta_r += dt_s * beta_r_dot
        return alpha_u, alpha_r, beta_u, beta_r, beta_u_dot, beta_r_dot, z, psi_err


class NeuralDampingController:
    """Seed 003 eqs. 18-32 (see the module docstring). ``update`` -> ShipCommand in N and N m."""

    name = "neural-damping DSC (seed 003)"

    def __init__(self, m_u_kg: float, m_r_kg_m2: float, tau_u_max_n: float, tau_r_max_nm: float,
                 gains: NeuralDampingGains = NeuralDampingGains(), adapt: bool = True,
                 tau_u_min_n: float | None = None, u_max_m_s: float = math.inf, astern: bool = False):
        self.g = gains
        self.m_u, self.m_r = float(m_u_kg), float(m_r_kg_m2)
        self.tau_u_max, self.tau_r_max = tau_u_max_n, tau_r_max_nm
        self.tau_u_min = -tau_u_max_n if tau_u_min_n is None else tau_u_min_n
        self.adapt = adapt
        self.step1 = KinematicStep(gains, u_max_m_s, astern)
        line = np.linspace(-1.0, 1.0, gains.nodes)[:, None] * np.ones((1, 3))
        self.centres_u = gains.centre_u_m_s * line
        self.centres_r = gains.centre_r_rad_s * line
        self.reset()

    def reset(self) -> None:
        self.lambda_u = self.g.lambda_u0
        self.lambda_r = self.g.lambda_r0
        self.step1.reset()

    def update(self, ship: ShipState, target: ShipTarget, dt_s: float) -> ShipCommand:
        g = self.g
        alpha_u, alpha_r, beta_u, beta_r, beta_u_dot, beta_r_dot, z, psi_err = self.step1.update(ship, target, dt_s)
        u_err = beta_u - ship.u_m_s                                    # step 2
        r_err = beta_r - ship.r_rad_s
        chi = np.array((ship.u_m_s, ship.v_m_s, ship.r_rad_s))
        ru = rbf(chi, self.centres_u, g.width)
        rr = rbf(chi, self.centres_r, g.width)
        phi_u = g.c / (2.0 * self.m_u) * float(ru @ ru)                # Phi_i = c / (2 m_i) R^T R
        phi_r = g.c / (2.0 * self.m_r) * float(rr @ rr)
        # eq. 31; as printed its feed-forward is beta_i' itself (eq. 38 bounds the rest, (1 - c / m_i) beta_i')
        ff_u, ff_r = (self.m_u / g.c, self.m_r / g.c) if g.mass_feed_forward else (1.0, 1.0)
        tau_u = self.lambda_u * phi_u * u_err ** 3 + g.k_u * u_err + ff_u * beta_u_dot
        tau_r = self.lambda_r * phi_r * r_err ** 3 + g.k_r * r_err + ff_r * beta_r_dot
        if self.adapt:                                                 # eq. 32, Euler
            self.lambda_u += dt_s * g.gamma_u * (phi_u * u_err ** 6 - g.zeta_u * (self.lambda_u - g.lambda_u0))
            self.lambda_r += dt_s * g.gamma_r * (phi_r * r_err ** 6 - g.zeta_r * (self.lambda_r - g.lambda_r0))
        tau_u = min(max(tau_u, self.tau_u_min), self.tau_u_max)
        tau_r = min(max(tau_r, -self.tau_r_max), self.tau_r_max)
        return ShipCommand(tau_u, tau_r, alpha_u, alpha_r, z, psi_err)
