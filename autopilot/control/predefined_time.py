"""Seed 002's predefined-time trajectory tracking law for an underactuated torpedo (surge force, pitch
and yaw moments), and the fixed-time law it is compared with (seed 002 section 5.2).

The position error of a virtual point M = [rho1, rho2, rho3] ahead of the centre of gravity is seen
from the body, z1 = J1^T eta_e + M (eqs. 34-38, read below); the lever M links the three actuated velocities
upsilon = [u, q, r] to all three components of z1 through the connection matrix Lambda (eq. 39).
The virtual law alpha (eq. 43) asks upsilon for what makes z1 converge in the predefined time T_c;
the actual law tau_a (eq. 55) makes upsilon follow alpha, with an adaptive bound sigma on the
unmodelled part (eqs. 46-48) and an RBF network's estimate f_NN of the external disturbance
(Theorem 6, eqs. 52-54). No model parameter enters the law itself except the scalar m > ||M_a||.

Where the extracted text lost signs or exponents, the reading here is derived again (each is named
where it is used; docs/EXPERIMENTS.md lists them):
- z1 = J1^T eta_e + M, the body-frame error of the virtual point M ahead of the centre of gravity.
  As printed, z1 = J1^T eta_e (eq. 38) and J1^T eta_g' holds omega M, which cancels the rotation terms
  of Lambda upsilon: q and r would not enter z1' and the law would have no hold on the lateral errors.
  With omega = [[0, -r, q], [r, 0, 0], [-q, 0, 0]] (J1' = J1 omega, Assumption 2) the reading gives
  z1' = -omega z1 + Lambda upsilon + v1_bar - J1^T eta_1d' + M', Lambda = [[1, rho3, -rho2],
  [0, 0, rho1], [0, -rho1, 0]] (eq. 39); at z1 = 0 the vehicle is |M| (~rho1) from the trajectory.
- C1..C4 make V' <= -(pi / (beta T_c)) (V^(1 + beta/2) + V^(1 - beta/2)) (Theorem 1) with
  Theorem 2's sums over three components: C_fast = pi 3^(beta/2) / (beta T_c k_min 2^(1 + beta/2)),
  C_slow = pi / (beta T_c k_min 2^(1 - beta/2)).
- The disturbance enters as M_a upsilon' + ... + f_a = tau_a (section 2), so tau_a adds +f_NN.
- The network's loss: eq. 51 as extracted is a residual of the cost (eqs. 49-50), which does not
  define a disturbance estimate; the gradient step of eq. 52 and the projection of eq. 54 are kept,
  on the disturbance the vehicle's own nominal model observes (``DisturbanceObserver``).

Pure: time, state and reference come in with each call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import ParamDef

NONE, SEED002, FIXED_TIME, SEED002_NO_RBF = 0, 1, 2, 3
LAW_NAMES = {NONE: "project loops", SEED002: "seed 002", FIXED_TIME: "fixed-time", SEED002_NO_RBF: "seed 002 no RBF"}
NODES = 12                      # seed 002 section 5.1: 12 Gaussian neurons
CENTRE_RANGE = (0.0, 10.0)      # their centres, drawn uniformly per dimension (section 5.1)
CENTRE_SEED = 2                 # the draw is fixed so every run has the same network

PARAMS = [
    ParamDef("TRJ_LAW", 0, 0, 3, "",
             "GUIDED trajectory law on a surge/pitch/yaw frame: 0 the project's loops, 1 seed 002's predefined-time "
             "law, 2 the fixed-time comparison (seed 002 5.2), 3 seed 002 without the RBF term", is_int=True),
    # seed 002 Table 2
    ParamDef("TRJ_BETA", 0.4, 0.05, 0.95, "", "predefined-time exponent beta in (0, 1) (seed 002 Table 2)"),
    ParamDef("TRJ_TC", 20.0, 1.0, 200.0, "s", "predefined time T_c (seed 002 Table 2)"),
    ParamDef("TRJ_K1", 5.0, 0.01, 100.0, "", "virtual law gain K1 = diag(k, k, k) (seed 002 Table 2)"),
    ParamDef("TRJ_K2", 5.0, 0.01, 100.0, "", "virtual law gain K2 = diag(k, k, k) (seed 002 Table 2)"),
    ParamDef("TRJ_K3", 0.5, 0.01, 100.0, "", "actual law gain K3 = diag(k, k, k) (seed 002 Table 2)"),
    ParamDef("TRJ_K4_U", 0.4, 0.01, 100.0, "", "actual law gain K4, surge (seed 002 Table 2)"),
    ParamDef("TRJ_K4_Q", 0.3, 0.01, 100.0, "", "actual law gain K4, pitch (seed 002 Table 2)"),
    ParamDef("TRJ_K4_R", 0.8, 0.01, 100.0, "", "actual law gain K4, yaw (seed 002 Table 2)"),
    ParamDef("TRJ_RHO1_A", 1.0, 0.0, 10.0, "m", "virtual point ahead: rho1 = A exp(-L t) + B, A (seed 002 Table 2)"),
    ParamDef("TRJ_RHO1_L", 5.0, 0.0, 100.0, "1/s", "virtual point ahead: rho1's decay rate L (seed 002 Table 2)"),
    ParamDef("TRJ_RHO1_B", 0.1, 0.01, 10.0, "m", "virtual point ahead: rho1's final value B (seed 002 Table 2)"),
    ParamDef("TRJ_RHO2", 0.01, 0.0, 10.0, "m", "virtual point offset rho2 (seed 002 Table 2)"),
    ParamDef("TRJ_RHO3", 0.01, 0.0, 10.0, "m", "virtual point offset rho3 (seed 002 Table 2)"),
    ParamDef("TRJ_GAMMA0", 0.01, 0.0, 10.0, "", "adaptive gain gamma0 of l0 (seed 002 Table 2)"),
    ParamDef("TRJ_GAMMA1", 0.1, 0.0, 10.0, "", "adaptive gain gamma1 of l1 (seed 002 Table 2)"),
    ParamDef("TRJ_GAMMA2", 0.01, 0.0, 10.0, "", "adaptive gain gamma2 of l2 (seed 002 Table 2)"),
    ParamDef("TRJ_NN_WMAX", 5.0, 0.1, 1000.0, "", "RBF weight bound W_bar of the projection (seed 002 Table 2)"),
    ParamDef("TRJ_NN_B", 0.1, 0.01, 100.0, "", "RBF Gaussian width b (seed 002 Table 2)"),
    # ours
    ParamDef("TRJ_M", 0.0, 0.0, 1e5, "kg",
             "the law's scalar m > ||M_a|| (seed 002 eq. 44); 0: 1.1 times the largest of the frame's m - X_udot, "
             "I_yy - M_qdot, I_zz - N_rdot"),
    ParamDef("TRJ_NN_RATE", 1.0, 0.01, 100.0, "1/s",
             "RBF learning rate of the gradient step on the observed disturbance (ours: eq. 52's delta acts on a "
             "cost residual the extracted text does not define)"),
    ParamDef("TRJ_PITCH_MAX", 20.0, 0.0, 89.0, "deg",
             "pitch envelope of the virtual law (ours; 0 = none, as the paper): the pitch rate asked is turned back "
             "inside it"),
    ParamDef("TRJ_PITCH_K", 2.0, 0.05, 20.0, "1/s", "pitch envelope: pitch rate allowed per radian of room left"),
    ParamDef("TRJ_YAWR_MAX", 0.0, 0.0, 360.0, "deg/s",
             "yaw rate the virtual law may ask (ours; 0 = no limit, as the paper)"),
    ParamDef("TRJ_OBS_TC", 0.5, 0.02, 10.0, "s",
             "low-pass time constant of the disturbance the nominal model observes"),
]

Vec3 = np.ndarray


def sig(x: Vec3, a: float) -> Vec3:
    """|x|^a sgn(x), element by element."""
    return np.sign(x) * np.abs(x) ** a


def rotation_j1(pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """J1 at zero roll (seed 002 section 2.3): body to earth, J1 = Rz(psi) Ry(theta)."""
    ct, st, cp, sp = math.cos(pitch_rad), math.sin(pitch_rad), math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[cp * ct, -sp, cp * st], [sp * ct, cp, sp * st], [-st, 0.0, ct]])


def omega_matrix(q: float, r: float) -> np.ndarray:
    """omega of Assumption 2 (J1' = J1 omega), skew-symmetric: the -omega z1 of eq. 40, which V1' does not see
    (z1^T omega z1 = 0), so the law leaves it out."""
    return np.array([[0.0, -r, q], [r, 0.0, 0.0], [-q, 0.0, 0.0]])


def connection_matrix(rho: Vec3) -> np.ndarray:
    """Lambda of seed 002 eq. 39: v1 + omega M = Lambda [u, q, r] + [0, v, w]."""
    rho1, rho2, rho3 = rho
    return np.array([[1.0, rho3, -rho2], [0.0, 0.0, rho1], [0.0, -rho1, 0.0]])


def predefined_constants(beta: float, tc_s: float, k_min_fast: float, k_min_slow: float) -> tuple[float, float]:
    """(C_fast, C_slow): the gains of the |z|^(1+beta) and |z|^(1-beta) terms for which V = z^T z / 2 of three
    components obeys Theorem 1 with D = 0 (seed 002 eqs. 43, 47, 56-58), so z reaches 0 within T_c."""
    c = math.pi / (beta * tc_s)
    return (c * 3.0 ** (beta / 2.0) / (k_min_fast * 2.0 ** (1.0 + beta / 2.0)),
            c / (k_min_slow * 2.0 ** (1.0 - beta / 2.0)))


@dataclass(frozen=True)
class Gains:
    """Seed 002 Table 2 (defaults) and the law's m."""

    beta: float = 0.4
    tc_s: float = 20.0
    k1: tuple = (5.0, 5.0, 5.0)
    k2: tuple = (5.0, 5.0, 5.0)
    k3: tuple = (0.5, 0.5, 0.5)
    k4: tuple = (0.4, 0.3, 0.8)
    rho1: tuple = (1.0, 5.0, 0.1)          # rho1(t) = A exp(-L t) + B
    rho2: float = 0.01
    rho3: float = 0.01
    gamma: tuple = (0.01, 0.1, 0.01)
    m: float = 220.0
    nn_w_max: float = 5.0
    nn_b: float = 0.1
    nn_rate: float = 1.0
    pitch_max: float = 0.0                 # pitch envelope (rad): alpha_q turned back inside it; 0: none (the paper)
    pitch_gain: float = 1.0                # 1/s: the pitch rate allowed per radian left to the envelope
    yaw_rate_max: float = 0.0              # |alpha_r| limit (rad/s); 0: none (the paper)

    @classmethod
    def from_params(cls, params, m: float) -> Gains:
        p = params
        return cls(beta=p["TRJ_BETA"], tc_s=p["TRJ_TC"], k1=(p["TRJ_K1"],) * 3, k2=(p["TRJ_K2"],) * 3,
                   k3=(p["TRJ_K3"],) * 3, k4=(p["TRJ_K4_U"], p["TRJ_K4_Q"], p["TRJ_K4_R"]),
                   rho1=(p["TRJ_RHO1_A"], p["TRJ_RHO1_L"], p["TRJ_RHO1_B"]), rho2=p["TRJ_RHO2"], rho3=p["TRJ_RHO3"],
                   gamma=(p["TRJ_GAMMA0"], p["TRJ_GAMMA1"], p["TRJ_GAMMA2"]),
                   m=p["TRJ_M"] if p["TRJ_M"] > 0.0 else m,
                   nn_w_max=p["TRJ_NN_WMAX"], nn_b=p["TRJ_NN_B"], nn_rate=p["TRJ_NN_RATE"],
                   pitch_max=math.radians(p["TRJ_PITCH_MAX"]), pitch_gain=p["TRJ_PITCH_K"],
                   yaw_rate_max=math.radians(p["TRJ_YAWR_MAX"]))

    def rho(self, t_s: float) -> tuple[Vec3, Vec3]:
        """M = [rho1, rho2, rho3] and M' at ``t_s`` after the start (Table 2's rho1 = exp(-5 t) + 0.1)."""
        a, lam, b = self.rho1
        e = a * math.exp(-lam * t_s)
        return np.array([e + b, self.rho2, self.rho3]), np.array([-lam * e, 0.0, 0.0])


@dataclass(frozen=True)
class TrackingState:
    """What the law sees of the vehicle (NED earth frame, FRD body)."""

    position_ned_m: tuple
    pitch_rad: float
    yaw_rad: float
    velocity_body_m_s: tuple        # u, v, w
    pitch_rate_rad_s: float         # q
    yaw_rate_rad_s: float           # r


@dataclass(frozen=True)
class TrackingReference:
    position_ned_m: tuple           # eta_1d
    velocity_ned_m_s: tuple         # eta_1d'


@dataclass
class TrackingOutput:
    tau: Vec3                       # [tau_u (N), tau_q (N m), tau_r (N m)] before the actuator limits
    z1: Vec3
    z2: Vec3
    alpha: Vec3
    f_nn: Vec3 = field(default_factory=lambda: np.zeros(3))


def virtual_control(gains: Gains, t_s: float, state: TrackingState, ref: TrackingReference,
                    fixed_time: bool = False) -> tuple[Vec3, Vec3, np.ndarray]:
    """(alpha, z1, Lambda): seed 002 eqs. 34-43 (``fixed_time``: section 5.2's alpha_c)."""
    j1 = rotation_j1(state.pitch_rad, state.yaw_rad)
    eta_e = np.asarray(state.position_ned_m, float) - np.asarray(ref.position_ned_m, float)
    rho, rho_dot = gains.rho(t_s)
    # The body-frame error of the point M ahead of the centre of gravity (eqs. 34-38, read so that z1' has
    # Lambda upsilon in it: module docstring). z1 = 0 leaves the centre of gravity |M| from the trajectory.
    z1 = j1.T @ eta_e + rho
    lam = connection_matrix(rho)                                           # eq. 39
    _, v, wv = state.velocity_body_m_s
    v1_bar = np.array([0.0, v, wv])
    # z1' = -omega z1 + Lambda upsilon + v1_bar - J1^T eta_1d' + M' (eq. 40)
    feed = -v1_bar + j1.T @ np.asarray(ref.velocity_ned_m_s, float) - rho_dot
    b = gains.beta
    c1, c2 = predefined_constants(b, gains.tc_s, min(gains.k1), min(gains.k2))
    if fixed_time:
        # seed 002 section 5.2: alpha_c = Lambda^-1 (-K1 tanh z1 - K2 sig^p(z1) - v1_bar + J1^T eta_g' - M'). The
        # printed exponent reads 2 beta - 1 (-0.2 with Table 2's beta: singular at z1 = 0); the super-linear
        # exponent a fixed-time law needs, 1 + beta, is used. Its gains are the proposed law's (C K), so only the
        # shape differs: Table 2's K alone ask 50 rad/s of the 0.1 m lever and saturate at the autopilot's rate.
        shaped = -c2 * np.asarray(gains.k2) * np.tanh(z1) - c1 * np.asarray(gains.k1) * sig(z1, 1.0 + b)
    else:
        shaped = -c1 * np.asarray(gains.k1) * sig(z1, 1.0 + b) - c2 * np.asarray(gains.k2) * sig(z1, 1.0 - b)  # eq. 43
    alpha = np.linalg.solve(lam, shaped + feed)
    if gains.pitch_max > 0.0:
        # Envelope protection (ours): the paper's gains pitch the torpedo past 80 deg from its start; past ~30 deg
        # the DVL's beams graze the bottom (60 deg incidence) and the navigation dead-reckons. The pitch rate
        # asked is bounded by the room left.
        k, th = gains.pitch_gain, state.pitch_rad
        alpha[1] = min(max(alpha[1], k * (-gains.pitch_max - th)), k * (gains.pitch_max - th))
    if gains.yaw_rate_max > 0.0:
        alpha[2] = min(max(alpha[2], -gains.yaw_rate_max), gains.yaw_rate_max)
    return alpha, z1, lam


class AdaptiveBound:
    """sigma = l0 + l1 ||upsilon|| + l2 ||upsilon||^2, the bound on the unmodelled part Theta (seed 002 eq. 46),
    and the predefined-time adaptive law of l0..l2 (eq. 48):
        l_i' = gamma_i ||z2|| ||upsilon||^i - gamma_i C_min (l_i^(1 - beta) + l_i^(1 + beta)),
    C_min = min(C5, C6), C5 = pi / (beta T_c) 2^-(1 - beta/2), C6 = pi / (beta T_c) 2^-(1 + beta/2) (the
    extracted constants lost their exponents; these give Theorem 9's V4 terms). l_i >= 0 (a bound)."""

    def __init__(self, gains: Gains):
        self.gains = gains
        self.l_hat = np.zeros(3)

    def reset(self) -> None:
        self.l_hat = np.zeros(3)

    def sigma(self, upsilon: Vec3) -> float:
        n = float(np.linalg.norm(upsilon))
        return float(self.l_hat @ np.array([1.0, n, n * n]))

    def c_min(self) -> float:
        b, c = self.gains.beta, math.pi / (self.gains.beta * self.gains.tc_s)
        return min(c * 2.0 ** -(1.0 - b / 2.0), c * 2.0 ** -(1.0 + b / 2.0))

    def rate(self, z2: Vec3, upsilon: Vec3) -> Vec3:
        b, gamma = self.gains.beta, np.asarray(self.gains.gamma)
        n, e = float(np.linalg.norm(upsilon)), float(np.linalg.norm(z2))
        lh = self.l_hat
        return gamma * e * np.array([1.0, n, n * n]) - gamma * self.c_min() * (lh ** (1.0 - b) + lh ** (1.0 + b))

    def update(self, z2: Vec3, upsilon: Vec3, dt_s: float) -> None:
        self.l_hat = np.maximum(self.l_hat + dt_s * self.rate(z2, upsilon), 0.0)


def project(w: np.ndarray, w_dot: np.ndarray, w_max: float) -> np.ndarray:
    """Seed 002 eq. 54 per weight: inside the bound, or on it and moving inwards, the gradient step as it is;
    on the bound and moving out, the outward part removed (the weight stays on the bound)."""
    out = w_dot.copy()
    at_bound = np.abs(w) >= w_max
    outward = at_bound & (w * w_dot > 0.0)
    out[outward] = 0.0
    return out


class RbfNetwork:
    """f_NN = W^T h(x) + B (seed 002 Theorem 6): 12 Gaussian nodes h_j = exp(-||x - mu_j||^2 / (2 b^2)) on a
    three-dimensional input, one output per actuated axis, an output bias B; the weights follow a gradient
    step (eq. 52) projected onto |W| <= W_bar (eq. 54)."""

    def __init__(self, gains: Gains, seed: int = CENTRE_SEED):
        self.gains = gains
        self.centres = np.random.default_rng(seed).uniform(*CENTRE_RANGE, size=(NODES, 3))
        self.weights = np.zeros((NODES + 1, 3))           # the last row is the bias B

    def reset(self) -> None:
        self.weights[:] = 0.0

    def features(self, x: Vec3) -> np.ndarray:
        d2 = np.sum((self.centres - np.asarray(x, float)) ** 2, axis=1)
        return np.append(np.exp(-d2 / (2.0 * self.gains.nn_b ** 2)), 1.0)

    def output(self, x: Vec3) -> Vec3:
        return self.features(x) @ self.weights

    def update(self, x: Vec3, target: Vec3, dt_s: float) -> None:
        """One gradient step of E = ||target - f_NN(x)||^2 / 2 (eq. 52), normalised by the regressor, projected."""
        h = self.features(x)
        loss = np.asarray(target, float) - h @ self.weights          # theta of eq. 51, on the observed disturbance
        w_dot = self.gains.nn_rate * np.outer(h, loss) / (h @ h)
        w_dot = project(self.weights, w_dot, self.gains.nn_w_max)
        self.weights = np.clip(self.weights + dt_s * w_dot, -self.gains.nn_w_max, self.gains.nn_w_max)


@dataclass(frozen=True)
class ActuatedModel:
    """The actuated subsystem's nominal model (seed 002 section 2, M_a, C_a, D_a, G_a), from the frame file."""

    inertia: tuple                  # m - X_udot, I_yy - M_qdot, I_zz - N_rdot
    linear: tuple                   # X_u, M_q, N_r (negative)
    quadratic: tuple                # X_uu, M_qq, N_rr (negative)
    m_minus_y_vdot: float
    m_minus_z_wdot: float
    m_minus_x_udot: float
    weight_bg_n_m: float            # W (z_G - z_B): the pitch restoring moment per sin(theta)

    def residual(self, upsilon_dot: Vec3, upsilon: Vec3, v_m_s: float, w_m_s: float, pitch_rad: float) -> Vec3:
        """M_a upsilon' + C_a upsilon + D_a upsilon + G_a: what tau_a would be without a disturbance."""
        u, q, r = upsilon
        c = np.array([self.m_minus_z_wdot * w_m_s * q - self.m_minus_y_vdot * v_m_s * r,
                      (self.m_minus_x_udot - self.m_minus_z_wdot) * u * w_m_s,      # Munk moments (Fossen's C_A)
                      (self.m_minus_y_vdot - self.m_minus_x_udot) * u * v_m_s])
        d = -(np.asarray(self.linear) + np.asarray(self.quadratic) * np.abs(upsilon)) * upsilon
        g = np.array([0.0, self.weight_bg_n_m * math.sin(pitch_rad), 0.0])
        return np.asarray(self.inertia) * upsilon_dot + c + d + g


class DisturbanceObserver:
    """f_a as the nominal model sees it: tau_a applied minus the model's need for the measured motion,
    low-passed (the acceleration is a difference of measured velocities)."""

    def __init__(self, model: ActuatedModel, time_constant_s: float):
        self.model, self.tc = model, time_constant_s
        self.estimate = np.zeros(3)
        self._last: Vec3 | None = None

    def reset(self) -> None:
        self.estimate = np.zeros(3)
        self._last = None

    def update(self, tau_applied: Vec3, upsilon: Vec3, state: TrackingState, dt_s: float) -> Vec3:
        if self._last is not None and dt_s > 0.0:
            acc = (upsilon - self._last) / dt_s
            _, v, w = state.velocity_body_m_s
            raw = np.asarray(tau_applied, float) - self.model.residual(acc, upsilon, v, w, state.pitch_rad)
            self.estimate = self.estimate + min(dt_s / self.tc, 1.0) * (raw - self.estimate)
        self._last = upsilon.copy()
        return self.estimate


class TrajectoryTracker:
    """One of seed 002's laws (SEED002, SEED002_NO_RBF) or the fixed-time comparison (FIXED_TIME), stepped at the
    autopilot's rate: ``update`` gives tau_a for this cycle from the state, the reference and the time since
    the trajectory started; ``applied`` tells it what the actuators really gave (after their limits)."""

    def __init__(self, law: int, gains: Gains, observer: DisturbanceObserver | None = None):
        if law not in (SEED002, FIXED_TIME, SEED002_NO_RBF):
            raise ValueError(f"law {law} is not a trajectory law")
        self.law, self.gains = law, gains
        self.adaptive = AdaptiveBound(gains)
        self.network = RbfNetwork(gains) if law == SEED002 else None
        self.observer = observer if law == SEED002 else None
        self._tau_applied = np.zeros(3)

    def reset(self) -> None:
        self.adaptive.reset()
        if self.network is not None:
            self.network.reset()
            self.observer.reset()
        self._tau_applied = np.zeros(3)

    def applied(self, tau: Vec3) -> None:
        self._tau_applied = np.asarray(tau, float)

    def f_nn(self, z1: Vec3) -> Vec3:
        return self.network.output(z1) if self.network is not None else np.zeros(3)

    def update(self, t_s: float, state: TrackingState, ref: TrackingReference, dt_s: float) -> TrackingOutput:
        g = self.gains
        fixed = self.law == FIXED_TIME
        alpha, z1, lam = virtual_control(g, t_s, state, ref, fixed_time=fixed)
        upsilon = np.array([state.velocity_body_m_s[0], state.pitch_rate_rad_s, state.yaw_rate_rad_s])
        z2 = upsilon - alpha
        b = g.beta
        sigma = self.adaptive.sigma(upsilon)
        k3, k4 = np.asarray(g.k3), np.asarray(g.k4)
        c4, c3 = predefined_constants(b, g.tc_s, min(g.k4), min(g.k3))
        if fixed:
            # seed 002 section 5.2: tau_c = m (-Lambda^T z1 - sigma tanh z2 - K3 tanh z2 - K4 sig^p(z2)), p and the
            # gains as alpha_c's
            inner = -lam.T @ z1 - sigma * np.tanh(z2) - c3 * k3 * np.tanh(z2) - c4 * k4 * sig(z2, 1.0 + b)
        else:
            inner = -lam.T @ z1 - sigma * np.tanh(z2) - c3 * k3 * sig(z2, 1.0 - b) - c4 * k4 * sig(z2, 1.0 + b)
        f_nn = self.f_nn(z1)
        tau = g.m * inner + f_nn                                              # eq. 55
        self.adaptive.update(z2, upsilon, dt_s)                               # eq. 48
        if self.network is not None:                                          # eqs. 52-54
            target = self.observer.update(self._tau_applied, upsilon, state, dt_s)
            self.network.update(z1, target, dt_s)
        return TrackingOutput(tau, z1, z2, alpha, f_nn)
