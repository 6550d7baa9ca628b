"""Error-state (multiplicative) EKF for AUV inertial navigation aided by compass, DVL, depth and GPS.

Seed 000 (Vinh & Phuc 2019, Sec. 1-2) motivates one filter instead of an INS
followed by a separate Kalman stage: the EKF integrates the IMU (its
prediction *is* the strapdown INS) and corrects the drift with the other
measuring devices. Attitude uses the quaternion/direction cosine matrix of
seed 000 eq. (3) (Rodrigues-Hamilton parameters, body -> NED).

Nominal state (plain Python floats; numpy is kept to the covariance algebra,
where its per-call overhead pays off):
    p   position NED, m            v   velocity NED, m/s
    q   attitude body->NED, (w, x, y, z)
    bg  gyro bias, rad/s           ba  accelerometer bias, m/s^2
Error state (15): dx = [dp(3), dv(3), dtheta(3), dbg(3), dba(3)], with the
attitude error a small rotation in the body frame: q_true = q (x) [1, dtheta/2].

Continuous error dynamics (Sola 2017, "Quaternion kinematics for the
error-state Kalman filter", eq. 237 with local angular error):
    dp'  = dv
    dv'  = -R [f]x dtheta - R dba - R n_a          f = f_meas - ba
    dth' = -[w]x dtheta - dbg - n_g                w = w_meas - bg
    dbg' = n_bg,  dba' = n_ba                       (random walks)
discretised F = I + Fc*dt plus the 0.5*dt^2 position terms that match the
position step (dt = 20 ms, rates < 1 rad/s: the other second-order terms are
below 1e-2 of the first-order ones).

Measurement updates take their own residual, Jacobian H and noise R (one small
call per sensor, in filterpy's style). Each is gated by the chi-square test on
the normalised innovation squared NIS = y' S^-1 y, with S = H P H' + R computed
here from the current P (not filterpy's cached mahalanobis, which can be
stale). A rejected update leaves state and covariance untouched. The
covariance update is Joseph's form P = (I-KH) P (I-KH)' + K R K', which stays
symmetric positive definite under rounding and for any gain, unlike (I-KH) P.
After each update the attitude error is folded into q and the error reset to
zero; the reset Jacobian (I - [dtheta/2]x) is taken as I (dtheta < 1e-2 rad).
"""

from __future__ import annotations

import math

import numpy as np

from ..mathutil import wrap_pi

N_STATES = 15
IP, IV, ITH, IBG, IBA = 0, 3, 6, 9, 12
STATE_NAMES = (
    "pn", "pe", "pd", "vn", "ve", "vd", "thx", "thy", "thz",
    "bgx", "bgy", "bgz", "bax", "bay", "baz",
)
GRAVITY_M_S2 = 9.80665
# Flat indices (row * 15 + column) of the entries of F that change every step, in the order
# ``predict`` writes them: dv/dtheta, dv/dba, dp/dtheta, dp/dba (rows 3-5, then 0-2), dtheta/dtheta.
_F_CHANGING = np.array(
    [r * N_STATES + c for r in (3, 4, 5) for c in (6, 7, 8)]
    + [r * N_STATES + c for r in (3, 4, 5) for c in (12, 13, 14)]
    + [r * N_STATES + c for r in (0, 1, 2) for c in (6, 7, 8)]
    + [r * N_STATES + c for r in (0, 1, 2) for c in (12, 13, 14)]
    + [r * N_STATES + c for r, c in ((6, 7), (6, 8), (7, 6), (7, 8), (8, 6), (8, 7))])
# states a compass heading may correct: the yaw error (body z) and the z gyro
# bias only. Not roll/pitch, x/y gyro bias or accel bias (see compass_model);
# not position/velocity either: letting it correct them through their
# correlation with yaw made the survey drift four times as much (docs/EXPERIMENTS.md).
COMPASS_GAIN_MASK = np.array([0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0], dtype=float)


def quat_to_dcm(w: float, x: float, y: float, z: float) -> tuple:
    """Rotation body->NED of a unit quaternion, row-major 9-tuple (seed 000 eq. 3)."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
        2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
        2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy),
    )


def quat_from_euler(roll: float, pitch: float, yaw: float) -> tuple:
    """(w, x, y, z) of the ZYX (yaw, pitch, roll) Euler angles, body->NED."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_dcm(r: tuple) -> tuple:
    """(roll, pitch, yaw) in rad of a row-major body->NED DCM; yaw in (-pi, pi]."""
    roll = math.atan2(r[7], r[8])
    pitch = -math.asin(max(-1.0, min(1.0, r[6])))
    return roll, pitch, wrap_pi(math.atan2(r[3], r[0]))


def quat_mul_rotvec(q: tuple, rx: float, ry: float, rz: float) -> tuple:
    """q (x) exp(r/2) for a rotation vector r (rad) in the body frame, renormalised."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-9:
        c, s = 1.0, 0.5  # sin(a/2)/a -> 1/2
    else:
        c, s = math.cos(0.5 * a), math.sin(0.5 * a) / a
    dw, dx, dy, dz = c, s * rx, s * ry, s * rz
    w, x, y, z = q
    nw = w * dw - x * dx - y * dy - z * dz
    nx = w * dx + x * dw + y * dz - z * dy
    ny = w * dy - x * dz + y * dw + z * dx
    nz = w * dz + x * dy - y * dx + z * dw
    n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    return (nw * n, nx * n, ny * n, nz * n)


def tilt_compensated_heading(roll: float, pitch: float, mx: float, my: float, mz: float) -> tuple:
    """(magnetic heading rad, horizontal field) of a body-FRD field rotated level by roll/pitch.

    m_level = Ry(pitch) Rx(roll) m_body; heading = atan2(-m_level_y, m_level_x)
    (with the earth field (H cos D, H sin D, Z) this gives yaw - D).
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    my1 = cr * my - sr * mz
    mz1 = sr * my + cr * mz
    mxl = cp * mx + sp * mz1
    return math.atan2(-my1, mxl), math.hypot(mxl, my1)


class ErrorStateEKF:
    """The 15-state error-state EKF. Noise values are continuous densities (see NavConfig)."""

    def __init__(self, gyro_nd: float, accel_nd: float, gyro_bias_rw: float, accel_bias_rw: float,
                 pos_rw: float = 0.0):
        self.gyro_nd = gyro_nd            # rad/s/sqrt(Hz)
        self.accel_nd = accel_nd          # m/s^2/sqrt(Hz)
        self.gyro_bias_rw = gyro_bias_rw  # rad/s^2/sqrt(Hz)
        self.accel_bias_rw = accel_bias_rw  # m/s^3/sqrt(Hz)
        self.pos_rw = pos_rw              # m/sqrt(s), horizontal: unmodelled aiding errors
        self.g = GRAVITY_M_S2
        self.p = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.bg = [0.0, 0.0, 0.0]
        self.ba = [0.0, 0.0, 0.0]
        self.R = quat_to_dcm(*self.q)
        self.P = np.eye(N_STATES) * 1e-6
        self._I = np.eye(N_STATES)
        self._F = np.eye(N_STATES)
        self._Q = np.zeros((N_STATES, N_STATES))
        self._q_dt = -1.0
        self._n_pred = 0
        self._ht_dvl = np.zeros((N_STATES, 3))
        self._h_yaw = np.zeros(N_STATES)
        self._h_mag = np.zeros(N_STATES)
        self.omega = (0.0, 0.0, 0.0)   # last bias-corrected body rate, rad/s
        # diagnostics of the last update (filterpy style)
        self.y = None
        self.S = None
        self.K = None
        self.nis = 0.0

    # ------------------------------------------------------------------ set-up
    def set_state(self, p, v, q, bg, ba, P: np.ndarray) -> None:
        self.p, self.v = [float(a) for a in p], [float(a) for a in v]
        w, x, y, z = (float(a) for a in q)
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        self.q = (w * n, x * n, y * n, z * n)
        self.R = quat_to_dcm(*self.q)
        self.bg, self.ba = [float(a) for a in bg], [float(a) for a in ba]
        P = np.array(P, dtype=float)
        if P.shape != (N_STATES, N_STATES):
            raise ValueError(f"P must be {N_STATES}x{N_STATES}, got {P.shape}")
        self.P = 0.5 * (P + P.T)

    def _make_q(self, dt: float) -> None:
        """Discrete process noise for step dt (cached: the loop rate is fixed)."""
        Q = self._Q
        Q[:] = 0.0
        # position/velocity from accelerometer white noise: per-step velocity
        # increment variance = accel_nd^2 * dt (filterpy's piecewise white-noise model,
        # Q_discrete_white_noise(2, dt, var, block_size=3, order_by_dim=False), written out:
        # importing filterpy costs the autopilot's start-up 1.5 s of CPU, docs/PERFORMANCE.md)
        var = self.accel_nd ** 2 / dt
        for i in range(3):
            Q[IP + i, IP + i] = 0.25 * dt ** 4 * var
            Q[IP + i, IV + i] = Q[IV + i, IP + i] = 0.5 * dt ** 3 * var
            Q[IV + i, IV + i] = dt ** 2 * var
        Q[0, 0] += self.pos_rw ** 2 * dt
        Q[1, 1] += self.pos_rw ** 2 * dt
        qa = self.gyro_nd ** 2 * dt
        qbg = self.gyro_bias_rw ** 2 * dt
        qba = self.accel_bias_rw ** 2 * dt
        for i in range(3):
            Q[ITH + i, ITH + i] = qa
            Q[IBG + i, IBG + i] = qbg
            Q[IBA + i, IBA + i] = qba
        F = self._F
        for i in range(3):
            F[IP + i, IV + i] = dt
            F[ITH + i, IBG + i] = -dt
        self._q_dt = dt

    # ----------------------------------------------------------------- predict
    def predict(self, dt: float, gx: float, gy: float, gz: float, ax: float, ay: float, az: float) -> None:
        """Strapdown integration over dt with body rate (rad/s) and specific force (m/s^2), FRD.

        The same arithmetic as ``predict_reference``; the 42 entries of F that change every step
        are written with one ``ndarray.put`` (a numpy item write costs ~0.2 us, the arithmetic less)."""
        if abs(dt - self._q_dt) > 1e-9:
            self._make_q(dt)
        bg, ba = self.bg, self.ba
        wx, wy, wz = gx - bg[0], gy - bg[1], gz - bg[2]
        fx, fy, fz = ax - ba[0], ay - ba[1], az - ba[2]
        self.omega = (wx, wy, wz)
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = self.R
        # specific force to NED plus gravity (down positive)
        an = r0 * fx + r1 * fy + r2 * fz
        ae = r3 * fx + r4 * fy + r5 * fz
        ad = r6 * fx + r7 * fy + r8 * fz + self.g
        p, v = self.p, self.v
        h = 0.5 * dt * dt
        p[0] += v[0] * dt + an * h
        p[1] += v[1] * dt + ae * h
        p[2] += v[2] * dt + ad * h
        v[0] += an * dt
        v[1] += ae * dt
        v[2] += ad * dt
        self.q = quat_mul_rotvec(self.q, wx * dt, wy * dt, wz * dt)
        self.R = quat_to_dcm(*self.q)
        # error-state transition with the prior R (entry order: _F_CHANGING)
        vth = ((r2 * fy - r1 * fz) * dt, (r0 * fz - r2 * fx) * dt, (r1 * fx - r0 * fy) * dt,
               (r5 * fy - r4 * fz) * dt, (r3 * fz - r5 * fx) * dt, (r4 * fx - r3 * fy) * dt,
               (r8 * fy - r7 * fz) * dt, (r6 * fz - r8 * fx) * dt, (r7 * fx - r6 * fy) * dt)
        vba = (-r0 * dt, -r1 * dt, -r2 * dt, -r3 * dt, -r4 * dt, -r5 * dt, -r6 * dt, -r7 * dt, -r8 * dt)
        hdt = 0.5 * dt
        F = self._F
        F.put(_F_CHANGING, [*vth, *vba, *[hdt * e for e in vth], *[hdt * e for e in vba],
                            wz * dt, -wy * dt, -wz * dt, wx * dt, wy * dt, -wx * dt])
        P = F.dot(self.P).dot(F.T)
        P += self._Q
        self._n_pred += 1
        if self._n_pred & 63 == 0:
            # BLAS sums (i, j) and (j, i) in different orders; keep P exactly symmetric
            P += P.T
            P *= 0.5
        self.P = P

    def predict_reference(self, dt: float, gx: float, gy: float, gz: float, ax: float, ay: float,
                          az: float) -> None:
        """``predict`` as first written, one numpy item write per entry of F: the reference the
        hot path is tested against (tests/autopilot/navigation/)."""
        if abs(dt - self._q_dt) > 1e-9:
            self._make_q(dt)
        bg, ba = self.bg, self.ba
        wx, wy, wz = gx - bg[0], gy - bg[1], gz - bg[2]
        fx, fy, fz = ax - ba[0], ay - ba[1], az - ba[2]
        self.omega = (wx, wy, wz)
        r = self.R
        # specific force to NED plus gravity (down positive)
        an = r[0] * fx + r[1] * fy + r[2] * fz
        ae = r[3] * fx + r[4] * fy + r[5] * fz
        ad = r[6] * fx + r[7] * fy + r[8] * fz + self.g
        p, v = self.p, self.v
        h = 0.5 * dt * dt
        p[0] += v[0] * dt + an * h
        p[1] += v[1] * dt + ae * h
        p[2] += v[2] * dt + ad * h
        v[0] += an * dt
        v[1] += ae * dt
        v[2] += ad * dt
        self.q = quat_mul_rotvec(self.q, wx * dt, wy * dt, wz * dt)
        self.R = quat_to_dcm(*self.q)
        # error-state transition, blocks that change each step (with the prior R)
        F = self._F
        # dv/dtheta = -R [f]x dt
        F[3, 6] = (r[2] * fy - r[1] * fz) * dt
        F[3, 7] = (r[0] * fz - r[2] * fx) * dt
        F[3, 8] = (r[1] * fx - r[0] * fy) * dt
        F[4, 6] = (r[5] * fy - r[4] * fz) * dt
        F[4, 7] = (r[3] * fz - r[5] * fx) * dt
        F[4, 8] = (r[4] * fx - r[3] * fy) * dt
        F[5, 6] = (r[8] * fy - r[7] * fz) * dt
        F[5, 7] = (r[6] * fz - r[8] * fx) * dt
        F[5, 8] = (r[7] * fx - r[6] * fy) * dt
        # dv/dba = -R dt
        F[3, 12], F[3, 13], F[3, 14] = -r[0] * dt, -r[1] * dt, -r[2] * dt
        F[4, 12], F[4, 13], F[4, 14] = -r[3] * dt, -r[4] * dt, -r[5] * dt
        F[5, 12], F[5, 13], F[5, 14] = -r[6] * dt, -r[7] * dt, -r[8] * dt
        # dp = 0.5 dt * dv for the same inputs (the 0.5 a dt^2 term of the position step)
        hdt = 0.5 * dt
        for i in range(3):
            F[i, 6], F[i, 7], F[i, 8] = hdt * F[3 + i, 6], hdt * F[3 + i, 7], hdt * F[3 + i, 8]
            F[i, 12], F[i, 13], F[i, 14] = hdt * F[3 + i, 12], hdt * F[3 + i, 13], hdt * F[3 + i, 14]
        # dtheta/dtheta = I - [w]x dt
        F[6, 7] = wz * dt
        F[6, 8] = -wy * dt
        F[7, 6] = -wz * dt
        F[7, 8] = wx * dt
        F[8, 6] = wy * dt
        F[8, 7] = -wx * dt
        P = F.dot(self.P).dot(F.T)
        P += self._Q
        self._n_pred += 1
        if self._n_pred & 63 == 0:
            # BLAS sums (i, j) and (j, i) in different orders; keep P exactly symmetric
            P += P.T
            P *= 0.5
        self.P = P

    # ------------------------------------------------------------------ update
    # A numpy call on a small array costs about the same whatever its size (docs/EXPERIMENTS.md),
    # so the algebra below is arranged for few calls (ndarray.dot, reshape views).
    # The covariance update is Joseph's congruence
    #   P+ = (I - K H) P (I - K H)' + K R K'
    # evaluated as the product itself (not an algebraically equal rewrite such
    # as P - K S K', which loses symmetry and definiteness to rounding: over a
    # 30-minute survey, 10^5 such updates made P indefinite and the filter
    # diverge). It holds for any gain K.

    def fuse_scalar(self, y: float, h: np.ndarray, r: float, gate_nis: float, mask: np.ndarray | None = None) -> bool:
        """Gate then fuse one scalar residual y with Jacobian row h (15,) and noise variance r.

        NIS = y^2 / s with s = h P h' + r from the current P. Returns True if fused.
        ``mask`` (15,) of 0/1 zeroes the gain of states this measurement must not
        correct (a Schmidt "consider" update: their uncertainty still enters S,
        and Joseph's form gives the right covariance for the suboptimal gain).
        """
        P = self.P
        PHt = P.dot(h)
        s = float(PHt.dot(h)) + r
        nis = y * y / s if s > 0.0 else math.inf
        self.y, self.S, self.nis = y, s, nis
        if not (nis <= gate_nis):  # also refuses NaN
            return False
        k = PHt * (1.0 / s)
        if mask is not None:
            k *= mask
        kc = k.reshape(N_STATES, 1)
        IKH = self._I - kc.dot(h.reshape(1, N_STATES))
        P = IKH.dot(P).dot(IKH.T)
        P += (kc * r).dot(k.reshape(1, N_STATES))
        self.P = P
        self.K = k
        self.inject(k.tolist(), y)
        return True

    def fuse(self, y, Ht: np.ndarray, R: np.ndarray, gate_nis: float) -> bool:
        """Gate then fuse residual y (m floats) with the transposed Jacobian Ht (15, m) and noise R (m, m).

        NIS = y' S^-1 y with S = H P H' + R from the current P. Returns True if fused.
        """
        P = self.P
        PHt = P.dot(Ht)
        S = Ht.T.dot(PHt)
        S += R
        Sinv, Sl = _inv_small(S)
        # NIS in plain floats (m <= 3)
        m = len(y)
        nis = 0.0
        for i in range(m):
            row = Sl[i]
            acc = 0.0
            for j in range(m):
                acc += row[j] * y[j]
            nis += y[i] * acc
        self.y, self.S, self.nis = y, S, nis
        if not (nis <= gate_nis):
            return False
        K = PHt.dot(Sinv)
        IKH = self._I - K.dot(Ht.T)
        P = IKH.dot(P).dot(IKH.T)
        P += K.dot(R).dot(K.T)
        self.P = P
        self.K = K
        self.inject(K.dot(y).tolist())
        return True

    def inject(self, d: list, scale: float = 1.0) -> None:
        """Fold an error-state correction (15 floats, times ``scale``) into the nominal state."""
        p, v, bg, ba = self.p, self.v, self.bg, self.ba
        for i in range(3):
            p[i] += d[i] * scale
            v[i] += d[3 + i] * scale
            bg[i] += d[9 + i] * scale
            ba[i] += d[12 + i] * scale
        # q (x) [1, dtheta/2], renormalised: exact to O(dtheta^3), and dtheta < 1e-2 here
        hx, hy, hz = 0.5 * d[6] * scale, 0.5 * d[7] * scale, 0.5 * d[8] * scale
        w, x, y, z = self.q
        nw = w - x * hx - y * hy - z * hz
        nx = x + w * hx + y * hz - z * hy
        ny = y + w * hy - x * hz + z * hx
        nz = z + w * hz + x * hy - y * hx
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = q = (nw * n, nx * n, ny * n, nz * n)
        self.R = quat_to_dcm(*q)

    # -------------------------------------------------------- measurement models
    def heading_model(self) -> tuple[float, np.ndarray]:
        """(yaw rad, h (15,)) of the ZYX yaw of the nominal attitude.

        A small earth-frame rotation dphi changes yaw = atan2(R10, R00) by
        [-R00 R20, -R10 R20, R00^2 + R10^2] . dphi / (R00^2 + R10^2); the body
        error maps as dphi = R dtheta.
        """
        r = self.R
        den = r[0] * r[0] + r[3] * r[3]
        hn0, hn1 = -r[0] * r[6] / den, -r[3] * r[6] / den
        h = self._h_yaw  # reused between calls (fuse does not keep it)
        h[6] = hn0 * r[0] + hn1 * r[3] + r[6]
        h[7] = hn0 * r[1] + hn1 * r[4] + r[7]
        h[8] = hn0 * r[2] + hn1 * r[5] + r[8]
        return math.atan2(r[3], r[0]), h

    def compass_model(self, roll: float, pitch: float, mx: float, my: float, mz: float) -> tuple[float, np.ndarray]:
        """(predicted heading = nominal yaw, h (15,)) of a compass heading tilt-compensated
        with the *estimated* roll/pitch.

        The compass sees m_b = R' m_n; levelling it with the estimated tilt
        T = Ry(pitch) Rx(roll) gives m_l = T m_b = m' - dphi' x m' with
        m' = Rz(yaw)' m_n and dphi' = T dtheta, hence
            dz = dphi'_z - (m_z / H^2) (m_x dphi'_x + m_y dphi'_y),   H^2 = m_x^2 + m_y^2:
        a tilt error moves the measured heading by about tan(inclination) (2.2
        at the sim's field) times itself. (mx, my, mz) is the levelled measured
        field m_l, the linearisation point.

        A yaw-only row (what PX4 and ArduPilot fuse) ignores that leak; the
        tilt error is nearly constant, so it biases the heading and the filter
        becomes overconfident (heading NEES 50x in the Monte-Carlo with a
        0.02 m/s^2 accelerometer bias). Fusing this row with the full gain is
        consistent but lets the compass drive roll/pitch: without DVL the tilt
        ran away by 1 deg in 60 s. So the navigator fuses it as a Schmidt
        "consider" update (COMPASS_GAIN_MASK): the tilt uncertainty enters S,
        the tilt and accel-bias states get no gain.
        """
        h2 = mx * mx + my * my
        a, b = -mz * mx / h2, -mz * my / h2
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        # (a, b, 1) T with rows of T: (cp, sp sr, sp cr), (0, cr, -sr), (-sp, cp sr, cp cr)
        h = self._h_mag  # reused between calls (fuse does not keep it)
        h[6] = a * cp - sp
        h[7] = a * sp * sr + b * cr + cp * sr
        h[8] = a * sp * cr - b * sr + cp * cr
        r = self.R
        return math.atan2(r[3], r[0]), h

    def body_velocity(self) -> tuple:
        r, v = self.R, self.v
        return (
            r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
            r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
            r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
        )

    def body_velocity_model(self) -> tuple[tuple, np.ndarray]:
        """(v_body = R' v, H' (15, 3)): dv_b = R' dv + [v_b]x dtheta."""
        vb = self.body_velocity()
        r = self.R
        u, v, w = vb
        # rows of H' = columns of H: dp (0), dv (R), dtheta ([v_b]x), biases (0).
        # The array is reused between calls (fuse does not keep it).
        Ht = self._ht_dvl
        Ht[3, 0], Ht[3, 1], Ht[3, 2] = r[0], r[1], r[2]
        Ht[4, 0], Ht[4, 1], Ht[4, 2] = r[3], r[4], r[5]
        Ht[5, 0], Ht[5, 1], Ht[5, 2] = r[6], r[7], r[8]
        Ht[6, 1], Ht[6, 2] = w, -v
        Ht[7, 0], Ht[7, 2] = -w, u
        Ht[8, 0], Ht[8, 1] = v, -u
        return vb, Ht

    # -------------------------------------------------------------- realignment
    def reset_position_horizontal(self, north_m: float, east_m: float, var_m2: float) -> None:
        """Set N, E and their covariance (cross terms cleared): a GPS realignment."""
        self.p[0], self.p[1] = north_m, east_m
        P = self.P
        P[0:2, :] = 0.0
        P[:, 0:2] = 0.0
        P[0, 0] = P[1, 1] = var_m2

    def reset_velocity(self, vn: float, ve: float, vd: float, var_m2_s2: float) -> None:
        self.v = [vn, ve, vd]
        P = self.P
        P[3:6, :] = 0.0
        P[:, 3:6] = 0.0
        for i in range(3, 6):
            P[i, i] = var_m2_s2


def _inv_small(S: np.ndarray) -> tuple[np.ndarray, list]:
    """(inverse as array, inverse as nested list) of a symmetric 1x1..3x3 matrix, closed form.

    LAPACK's call overhead dominates at this size.
    """
    m = S.shape[0]
    if m == 1:
        i = [[1.0 / float(S[0, 0])]]
    elif m == 2:
        (a, b), (_, d) = S.tolist()
        r = 1.0 / (a * d - b * b)
        i = [[d * r, -b * r], [-b * r, a * r]]
    elif m == 3:
        (a, b, c), (_, d, e), (_, _, f) = S.tolist()
        A = d * f - e * e
        B = c * e - b * f
        C = b * e - c * d
        r = 1.0 / (a * A + b * B + c * C)
        D = (a * f - c * c) * r
        E = (b * c - a * e) * r
        Fv = (a * d - b * b) * r
        A, B, C = A * r, B * r, C * r
        i = [[A, B, C], [B, D, E], [C, E, Fv]]
    else:
        inv = np.linalg.inv(S)
        return inv, inv.tolist()
    return np.array(i), i
