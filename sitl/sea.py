"""Water currents in the earth (NED) frame: constant, stepped, and Gauss-Markov.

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
component is the base's. The model is time-stamped: ``update(t_s, dt_s)``
advances it, ``current`` reads it; the plant holds it over a physics step.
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


class Sea:
    def __init__(self, settings: CurrentSettings | None = None, seed: np.random.SeedSequence | int = 0):
        self.settings = settings or CurrentSettings()
        self._noise = NormalStream(seed)
        self._dv = 0.0                    # Gauss-Markov deviation of speed (m/s)
        self._dbeta = 0.0                 # ... of direction (rad)
        self.time_s = 0.0
        self.current = self._compose(0.0)

    def _base(self, t_s: float) -> tuple:
        s = self.settings
        if s.step_time_s >= 0.0 and t_s >= s.step_time_s:
            return tuple(float(c) for c in s.step_ned_m_s)
        return tuple(float(c) for c in s.base_ned_m_s)

    def _compose(self, t_s: float) -> tuple:
        n, e, d = self._base(t_s)
        if self._dv == 0.0 and self._dbeta == 0.0:
            return (n, e, d)
        speed = max(0.0, math.hypot(n, e) + self._dv)
        beta = math.atan2(e, n) + self._dbeta
        return (speed * math.cos(beta), speed * math.sin(beta), d)

    def update(self, t_s: float, dt_s: float) -> tuple:
        """Advance the current to time t_s (the end of a step of dt_s) and return it (NED, m/s)."""
        s = self.settings
        if s.gm_speed_sigma_m_s > 0.0 or s.gm_direction_sigma_rad > 0.0 or self._dv or self._dbeta:
            a = math.exp(-dt_s / s.gm_time_constant_s) if s.gm_time_constant_s > 0 else 0.0
            k = math.sqrt(max(0.0, 1.0 - a * a))
            self._dv = a * self._dv + s.gm_speed_sigma_m_s * k * self._noise.next()
            self._dbeta = a * self._dbeta + s.gm_direction_sigma_rad * k * self._noise.next()
        self.time_s = t_s
        self.current = self._compose(t_s)
        return self.current
