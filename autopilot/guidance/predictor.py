"""The horizontal state one thrust delay ahead: a Smith predictor for path following.

The Arctic AUV's horizontal thrusters act 3 s after they are told (seed 001
section 7.1.1, d = 6 at 0.5 s). Whatever guidance and the heading loop
decide now reaches the water at t + D, and the motion over [t, t + D] is
already fixed by the thrust sent over [t - D, t]. So the state at t + D
follows from the measured state now and those commands in flight, through
a model of the vehicle; guidance that steers from that predicted state
(and a heading loop closed on it) sees a plant without the dead time, as
in the Smith predictor (Smith 1957; the predictor form, which starts from
the measured state, so a steady disturbance is seen as soon as it acts).

The model is Fossen's three-degree-of-freedom manoeuvring model (surge,
sway, yaw; 2021, sec. 6.5 and 10.3) in the water-relative velocity, with
the rigid-body and added-mass Coriolis terms (the Munk moment that makes
the yaw at 1 knot three times as sensitive as at hover) and linear plus
quadratic damping, from the autopilot's nominal model (params/frames/): its ``rigid_body`` and
``hydrodynamics`` sections (``load_nominal_model``), and the current from
the autopilot's own estimate. Roll and pitch are left out (passively
stable). It is integrated with the midpoint rule in steps of ``step_s``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from autopilot.params import ParamDef

PARAMS = [
    ParamDef("WPNAV_PRED", 1, 0, 1, "",
             "Path following on the state predicted one thrust delay ahead (0: on the measured state)", is_int=True),
]


@dataclass(frozen=True)
class HorizontalState:
    """Position (NED, m), heading (rad), velocity over the ground in body axes (m/s), yaw rate (rad/s)."""

    north_m: float
    east_m: float
    yaw_rad: float
    u_m_s: float
    v_m_s: float
    r_rad_s: float

    @property
    def course_rad(self) -> float:
        return self.yaw_rad + math.atan2(self.v_m_s, self.u_m_s)

    @property
    def speed_m_s(self) -> float:
        return math.hypot(self.u_m_s, self.v_m_s)


class ManoeuvringPredictor:
    """Predicts the horizontal state ``delay_s`` ahead from the state now and the thrust sent since.

    ``record(time_s, X, Y, N)`` books the body force and yaw moment the thrusters were told at
    ``time_s`` (they act from ``time_s + delay_s``); ``predict(time_s, state, current_ne)`` runs
    the model over [time_s, time_s + delay_s] on the commands booked over the delay before.
    """

    def __init__(self, mass_kg: float, added: tuple, inertia_z: float, surge: tuple, sway: tuple, yaw: tuple,
                 delay_s: float, step_s: float = 0.3, added_mass_coriolis: bool = True):
        if delay_s < 0 or step_s <= 0:
            raise ValueError("delay_s must be >= 0 and step_s > 0")
        self.m = mass_kg
        self.a_u, self.a_v, self.a_r = added          # -X_udot, -Y_vdot, -N_rdot (positive)
        self.m_u, self.m_v, self.m_r = mass_kg + self.a_u, mass_kg + self.a_v, inertia_z + self.a_r
        self.surge, self.sway, self.yaw = surge, sway, yaw   # (linear, quadratic) damping, Fossen's signs (< 0)
        self.delay_s = delay_s
        self.history_s = delay_s       # commands kept this long back (at least the delay)
        self.step_s = step_s
        # False: the added-mass Coriolis terms (C_A, the Munk moment) left out, as seed 001 eq. 6 does at low speed
        self.added_mass_coriolis = added_mass_coriolis
        self.block_s = 0.1
        self._blocks: deque[list[float]] = deque()     # [start_s, duration_s, X, Y, N], oldest first
        self._pending: tuple[float, float, float, float] | None = None   # the last command, held until now
        self._water: tuple[float, float, float] | None = None             # (time_s, u, v) through the water

    @classmethod
    def from_nominal(cls, model, **kw) -> ManoeuvringPredictor:
        """From the vehicle description's ``NominalModel`` (autopilot/vehicle.py); the delay includes the rotor lag."""
        surge = next(a for a in model.axes if a.name == "surge")
        yaw = next(a for a in model.axes if a.name == "yaw")
        delay = max(model.delays_s[0], model.delays_s[2], model.sway_delay_s) + model.thruster_tau_s
        kw.setdefault("added_mass_coriolis", model.added_mass_coriolis)
        return cls(model.mass_kg, (model.added[0], model.added[1], model.added[5]), model.inertia_kg_m2[2],
                   (surge.linear, surge.quadratic), (model.sway.linear, model.sway.quadratic),
                   (yaw.linear, yaw.quadratic), delay, **kw)

    def record(self, time_s: float, surge_n: float, sway_n: float, yaw_nm: float) -> None:
        pending = self._pending
        if pending is not None and time_s > pending[0]:
            t0, dur = pending[0], time_s - pending[0]
            blocks = self._blocks
            last = blocks[-1] if blocks else None
            if last is not None and abs(last[0] + last[1] - t0) < 1e-9 and last[1] + dur <= self.block_s + 1e-9:
                # Blocks of up to block_s hold their mean: a step is several blocks, and a
                # prediction walks a few dozen blocks instead of one record per control cycle.
                total = last[1] + dur
                for k in (2, 3, 4):
                    last[k] = (last[k] * last[1] + pending[k - 1] * dur) / total
                last[1] = total
            else:
                blocks.append([t0, dur, pending[1], pending[2], pending[3]])
            keep_s = max(self.delay_s, self.history_s)
            while blocks and blocks[0][0] + blocks[0][1] < time_s - keep_s - self.block_s:
                blocks.popleft()
        self._pending = (time_s, surge_n, sway_n, yaw_nm)

    def set_delay(self, delay_s: float) -> None:
        """Fly another thrust delay (one identified in flight, adaptive/thrust_delay.py); the commands
        on record stay, so the next prediction already uses them."""
        if delay_s < 0:
            raise ValueError("delay_s must be >= 0")
        self.delay_s = float(delay_s)
        self.history_s = max(self.history_s, self.delay_s)

    def reset(self) -> None:
        self._blocks.clear()
        self._pending = None
        self._water = None

    def water_velocity(self, time_s: float, r_rad_s: float) -> tuple[float, float]:
        """(u, v) through the water, m/s: the model run on the thrust acting now, a speed log from thrust.

        The current is the ground velocity minus this (``CrabCompensation``); with it both
        components of the current are seen on a straight leg, not only the one across the hull.
        """
        if self._water is None:
            self._water = (time_s, 0.0, 0.0)
        t0, u, v = self._water
        h = min(max(time_s - t0, 0.0), 1.0)
        if h > 0.0:
            X, Y, _ = self._step_means(time_s - self.delay_s - h, h, 1)[0]
            # Surge and sway through the water, the yaw rate measured
            # (Fossen 2021 eq. 6.119 without the current's terms)
            du = (X + self.m_v * v * r_rad_s + (self.surge[0] + self.surge[1] * abs(u)) * u) / self.m_u
            dv = (Y - self.m_u * u * r_rad_s + (self.sway[0] + self.sway[1] * abs(v)) * v) / self.m_v
            u, v = u + h * du, v + h * dv
        if not (math.isfinite(u) and math.isfinite(v)):
            self._water = None          # a model that diverged (far outside its envelope): start again
            return 0.0, 0.0
        self._water = (time_s, u, v)
        return u, v

    def predict(self, time_s: float, state: HorizontalState, current_ne_m_s=(0.0, 0.0)) -> HorizontalState | None:
        """The state at ``time_s + delay_s``; commands not on record (before it starts) count as zero.
        None when the model diverged (not finite): guidance then flies the measured state."""
        if self.delay_s <= 0.0:
            return state
        n_steps = max(1, math.ceil(self.delay_s / self.step_s - 1e-9))
        h = self.delay_s / n_steps
        # Hot path (every AUTO cycle): the model's constants as locals, the midpoint rule inline.
        m, a_u, a_v = self.m, self.a_u, self.a_v
        m_u, m_v, m_r = self.m_u, self.m_v, self.m_r
        (xu, xuu), (yv, yvv), (nr, nrr) = self.surge, self.sway, self.yaw
        if not self.added_mass_coriolis:
            a_u = a_v = 0.0              # the masses (m_u, m_v) keep their added mass; C_A is left out
        munk = a_v - a_u
        c_n, c_e = current_ne_m_s
        cos, sin = math.cos, math.sin

        def rates(psi, u, v, r, X, Y, N):
            # M nu' = tau - C_RB(nu) nu - C_A(nu_r) nu_r + D(nu_r) nu_r + M_A d/dt(R^T v_c)  (Fossen 2021 eq. 10.138)
            cp, sp = cos(psi), sin(psi)
            c_u, c_v = cp * c_n + sp * c_e, cp * c_e - sp * c_n
            u_r, v_r = u - c_u, v - c_v
            du = (X + m * v * r + a_v * v_r * r + (xu + xuu * abs(u_r)) * u_r + a_u * r * c_v) / m_u
            dv = (Y - m * u * r - a_u * u_r * r + (yv + yvv * abs(v_r)) * v_r - a_v * r * c_u) / m_v
            dr = (N - munk * u_r * v_r + (nr + nrr * abs(r)) * r) / m_r
            return cp * u - sp * v, sp * u + cp * v, du, dv, dr

        n, e, psi, u, v, r = state.north_m, state.east_m, state.yaw_rad, state.u_m_s, state.v_m_s, state.r_rad_s
        hh = 0.5 * h
        for X, Y, N in self._step_means(time_s - self.delay_s, h, n_steps):
            dn, de, du, dv, dr = rates(psi, u, v, r, X, Y, N)
            dn, de, du2, dv2, dr2 = rates(psi + hh * r, u + hh * du, v + hh * dv, r + hh * dr, X, Y, N)
            n, e, psi = n + h * dn, e + h * de, psi + h * (r + hh * dr)
            u, v, r = u + h * du2, v + h * dv2, r + h * dr2
        if not all(map(math.isfinite, (n, e, psi, u, v, r))):
            return None
        return HorizontalState(n, e, psi, u, v, r)

    def _step_means(self, start_s: float, h: float, n_steps: int) -> list[tuple[float, float, float]]:
        """The mean command over each of ``n_steps`` sending intervals of ``h`` from ``start_s``.

        Means, not samples: a step is many control cycles long, and a sample would weigh one
        cycle's command as if it were held for the whole step, which closes a loop through the
        predictor with many times the gain the plant has (it chatters at the cycle rate).
        Time without a command on record counts as zero thrust.
        """
        segments = [(b[0], b[0] + b[1], b[2], b[3], b[4]) for b in self._blocks]
        if self._pending is not None:
            t, X, Y, N = self._pending
            segments.append((t, math.inf, X, Y, N))
        out = []
        i, n = 0, len(segments)
        for k in range(n_steps):
            a = start_s + k * h
            b = a + h
            sx = sy = sn = 0.0
            while i < n and segments[i][1] <= a:
                i += 1
            j = i
            while j < n and segments[j][0] < b:
                t0, t1, X, Y, N = segments[j]
                w = min(t1, b) - max(t0, a)
                if w > 0.0:
                    sx += w * X
                    sy += w * Y
                    sn += w * N
                j += 1
            out.append((sx / h, sy / h, sn / h))
        return out
