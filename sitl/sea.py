"""Water currents in the earth (NED) frame: constant, stepped, Gauss-Markov drift, turbulence.

    v_c(t) = [V cos(beta), V sin(beta), w_c]

The base current v_0 = (n, e, d) may be replaced by another at a given time
(seed 000 steps it to [4, 4, 0.5] m/s at 20 s). With Gauss-Markov
variation on, the horizontal speed V and direction beta wander about the
base's speed |v_0,h| and direction atan2(e, n) as first-order Gauss-Markov
processes (Fossen 2021 section 10.3.1, eq. 10.151: V_dot + mu V = w):

    x_dot = -(x - x_mean) / T + w,   stationary standard deviation sigma,

integrated exactly over a step dt (an Ornstein-Uhlenbeck step):

    x_{k+1} = x_mean + a (x_k - x_mean) + sigma sqrt(1 - a^2) n_k,  a = exp(-dt / T),

so the statistics do not depend on the step. V is kept >= 0. The vertical
component is the base's.

Turbulence, at the seconds scale, is added on top: a first-order Gauss-Markov
velocity per NED axis about zero (the same exact step), horizontal std sigma_h
on north and east, vertical std sigma_v on down, one correlation time. It draws
from its own noise stream (a fixed child of the sea's seed), and only while on,
so turning it on or off changes no other stream's sequence (docs/PLANT.md
section 4 for the intensities and why).

The model is time-stamped: ``update(t_s, dt_s)`` advances it, ``current``
reads it; the plant holds it over a physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .noise import NormalStream


@dataclass
class CurrentSettings:
    base_ned_m_s: tuple = (0.0, 0.0, 0.0)
    step_time_s: float = -1.0                  # < 0: no step
    step_ned_m_s: tuple = (0.0, 0.0, 0.0)
    gm_speed_sigma_m_s: float = 0.0            # 0: no Gauss-Markov variation
    gm_direction_sigma_rad: float = 0.0
    gm_time_constant_s: float = 300.0
    turb_h_sigma_m_s: float = 0.0              # 0 (both): no turbulence
    turb_v_sigma_m_s: float = 0.0
    turb_time_constant_s: float = 5.0


TURBULENCE_SEED_KEY = 0                        # the turbulence stream's spawn key under the sea's seed


def gauss_markov_step(x: float, a: float, sigma_k: float, n: float) -> float:
    """One exact step of x_dot = -x/T + w about 0: a = exp(-dt/T), sigma_k = sigma sqrt(1 - a^2)."""
    return a * x + sigma_k * n


class Sea:
    def __init__(self, settings: CurrentSettings | None = None, seed: np.random.SeedSequence | int = 0):
        self.settings = settings or CurrentSettings()
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._noise = NormalStream(ss)
        # A child built, not spawned: spawning would count on the caller's SeedSequence.
        self._turb_noise = NormalStream(np.random.SeedSequence(
            ss.entropy, spawn_key=(*ss.spawn_key, TURBULENCE_SEED_KEY), pool_size=ss.pool_size))
        self._dv = 0.0                    # Gauss-Markov deviation of speed (m/s)
        self._dbeta = 0.0                 # ... of direction (rad)
        self.turbulence_ned_m_s = (0.0, 0.0, 0.0)
        self.time_s = 0.0
        self.current = self._compose(0.0)

    def _base(self, t_s: float) -> tuple:
        s = self.settings
        if s.step_time_s >= 0.0 and t_s >= s.step_time_s:
            return tuple(float(c) for c in s.step_ned_m_s)
        return tuple(float(c) for c in s.base_ned_m_s)

    def _compose(self, t_s: float) -> tuple:
        n, e, d = self._base(t_s)
        if self._dv != 0.0 or self._dbeta != 0.0:
            speed = max(0.0, math.hypot(n, e) + self._dv)
            beta = math.atan2(e, n) + self._dbeta
            n, e = speed * math.cos(beta), speed * math.sin(beta)
        if self.turbulence_ned_m_s == (0.0, 0.0, 0.0):
            return (n, e, d)
        tn, te, td = self.turbulence_ned_m_s
        return (n + tn, e + te, d + td)

    def update(self, t_s: float, dt_s: float) -> tuple:
        """Advance the current to time t_s (the end of a step of dt_s) and return it (NED, m/s)."""
        s = self.settings
        if s.gm_speed_sigma_m_s > 0.0 or s.gm_direction_sigma_rad > 0.0 or self._dv or self._dbeta:
            a = math.exp(-dt_s / s.gm_time_constant_s) if s.gm_time_constant_s > 0 else 0.0
            k = math.sqrt(max(0.0, 1.0 - a * a))
            self._dv = gauss_markov_step(self._dv, a, s.gm_speed_sigma_m_s * k, self._noise.next())
            self._dbeta = gauss_markov_step(self._dbeta, a, s.gm_direction_sigma_rad * k, self._noise.next())
        if s.turb_h_sigma_m_s > 0.0 or s.turb_v_sigma_m_s > 0.0 or self.turbulence_ned_m_s != (0.0, 0.0, 0.0):
            # Switched off, the state decays with its own correlation time rather than vanishing in a step.
            a = math.exp(-dt_s / s.turb_time_constant_s) if s.turb_time_constant_s > 0 else 0.0
            k = math.sqrt(max(0.0, 1.0 - a * a))
            z_n, z_e, z_d = self._turb_noise.take(3)     # standard normals
            tn, te, td = self.turbulence_ned_m_s
            self.turbulence_ned_m_s = (gauss_markov_step(tn, a, s.turb_h_sigma_m_s * k, z_n),
                                       gauss_markov_step(te, a, s.turb_h_sigma_m_s * k, z_e),
                                       gauss_markov_step(td, a, s.turb_v_sigma_m_s * k, z_d))
        self.time_s = t_s
        self.current = self._compose(t_s)
        return self.current
