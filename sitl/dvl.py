"""A four-beam Janus DVL over the seabed: per-beam range and lock, velocity from the beams that lock.

Each beam points ``beam_angle_deg`` (30) off the body's down axis at an azimuth about it
(45, 135, 225, 315 deg from forward: the usual X mounting). A ping casts each beam into the
earth frame and finds where it meets the bottom (sitl/bathymetry.py via Environment). A beam
locks when

- its slant range is within the DVL's altitude band seen along the beam,
  ``min_altitude_m / cos(beam)`` .. ``max_altitude_m / cos(beam)`` (on a flat bottom, level,
  exactly the altitude band), and
- it meets the bottom at an incidence (beam to the bottom's normal) of at most
  ``max_incidence_deg``: on a steep slope the beams looking down it graze and lose lock.

Each locked beam measures the velocity along itself, d_i . v + noise, with a standard deviation
sigma_beam = sqrt(2) sin(beam) (noise_m_s + noise_frac |v|): the floor plus a fraction of the speed,
scaled so that four beams give ``noise_m_s + noise_frac |v|`` on each horizontal axis (the figure a
datasheet quotes; the vertical axis comes out tighter, sigma_beam / (2 cos(beam))). The velocity is
the least-squares solution over the locked beams (three suffice: three independent directions);
its horizontal variance is sigma_beam^2 [(D^T D)^-1]_xx. The altitude reported is the mean
vertical range of the locked beams.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ping:
    """One ping's geometry: per beam, slant range (m, nan if no return) and lock."""

    ranges_m: tuple
    locked: tuple
    vertical_m: tuple           # each beam's range times its earth-down component

    @property
    def n_locked(self) -> int:
        return sum(self.locked)

    @property
    def altitude_m(self) -> float:
        """Mean vertical range of the locked beams (nan when none locks)."""
        v = [h for h, ok in zip(self.vertical_m, self.locked) if ok]
        return sum(v) / len(v) if v else math.nan


class JanusDvl:
    def __init__(self, beam_angle_deg: float = 30.0, azimuths_deg=(45.0, 135.0, 225.0, 315.0),
                 min_altitude_m: float = 0.3, max_altitude_m: float = 80.0, max_incidence_deg: float = 60.0,
                 noise_m_s: float = 0.0, noise_frac: float = 0.0, range_noise_frac: float = 0.0):
        if not 0.0 < beam_angle_deg < 90.0:
            raise ValueError("dvl: beam_angle_deg must be in (0, 90)")
        if len(azimuths_deg) < 3:
            raise ValueError("dvl: needs at least three beams")
        if not 0.0 <= min_altitude_m < max_altitude_m:
            raise ValueError("dvl: min_altitude_m must be >= 0 and below max_altitude_m")
        if min(noise_m_s, noise_frac, range_noise_frac) < 0.0:
            raise ValueError("dvl: noise figures must be >= 0")
        th = math.radians(beam_angle_deg)
        self.beams_body = [(math.sin(th) * math.cos(math.radians(a)), math.sin(th) * math.sin(math.radians(a)),
                            math.cos(th)) for a in azimuths_deg]
        self.cos_beam = math.cos(th)
        self.min_altitude_m, self.max_altitude_m = float(min_altitude_m), float(max_altitude_m)
        self.cos_max_incidence = math.cos(math.radians(max_incidence_deg))
        self._beam_gain = math.sqrt(2.0) * math.sin(th)      # velocity sd -> beam sd with four beams
        self.noise_m_s, self.noise_frac, self.range_noise_frac = float(noise_m_s), float(noise_frac), \
            float(range_noise_frac)

    @property
    def n_beams(self) -> int:
        return len(self.beams_body)

    # -- geometry -----------------------------------------------------------
    def ping(self, env, position_ned, r_nb) -> Ping:
        """Cast every beam from ``position_ned`` (the vehicle's, m) with body->NED rotation ``r_nb``
        (3x3 rows) onto ``env``'s bottom."""
        ranges, locked, vertical = [], [], []
        s_min = self.min_altitude_m / self.cos_beam
        s_max = self.max_altitude_m / self.cos_beam
        for d in self.beams_body:
            u = [r_nb[i][0] * d[0] + r_nb[i][1] * d[1] + r_nb[i][2] * d[2] for i in range(3)]
            s = _cast(env, position_ned, u, 1.5 * s_max)
            ok = False
            if math.isfinite(s):
                gn, ge = env.bottom.gradient(position_ned[0] + s * u[0], position_ned[1] + s * u[1])
                # bottom normal (gn, ge, -1): incidence cos = |u . normal| / |normal|
                cos_inc = abs(u[0] * gn + u[1] * ge - u[2]) / math.sqrt(gn * gn + ge * ge + 1.0)
                ok = s_min <= s <= s_max and cos_inc >= self.cos_max_incidence
            ranges.append(s)
            locked.append(ok)
            vertical.append(s * u[2])
        return Ping(tuple(ranges), tuple(locked), tuple(vertical))

    # -- measurement --------------------------------------------------------
    def beam_sigma(self, speed_m_s: float, scale: float = 1.0) -> float:
        return scale * self._beam_gain * (self.noise_m_s + self.noise_frac * speed_m_s)

    def solve(self, ping: Ping, v_body, noise: list[float], scale: float = 1.0):
        """(velocity, horizontal variance) from the locked beams' noisy along-beam velocities;
        None with fewer than three. ``noise``: one standard normal per beam."""
        rows = [d for d, ok in zip(self.beams_body, ping.locked) if ok]
        if len(rows) < 3:
            return None
        sigma = self.beam_sigma(math.sqrt(sum(c * c for c in v_body)), scale)
        D = np.array(rows)
        m = D @ np.asarray(v_body, dtype=float) + sigma * np.array([z for z, ok in zip(noise, ping.locked) if ok])
        DtD = D.T @ D
        v = np.linalg.solve(DtD, D.T @ m)
        var_x = sigma * sigma * float(np.linalg.inv(DtD)[0, 0])
        return v.tolist(), var_x

    def noisy_altitude(self, ping: Ping, noise: list[float], scale: float = 1.0) -> float:
        """The reported altitude with range noise (a fraction of each beam's range)."""
        k = scale * self.range_noise_frac
        v = [h * (1.0 + k * z) for h, ok, z in zip(ping.vertical_m, ping.locked, noise) if ok]
        return sum(v) / len(v) if v else math.nan


def _cast(env, p, u, s_hi: float) -> float:
    """The first range s > 0 at which p + s u meets the bottom, nan if none within s_hi."""
    if u[2] <= 1e-6:
        return math.nan                            # looking level or up: no bottom return

    def f(s):
        return p[2] + s * u[2] - env.bottom_depth_m(p[0] + s * u[0], p[1] + s * u[1])

    f0 = f(0.0)
    if f0 >= 0.0:
        return 0.0                                 # on (or in) the bottom
    # March out in steps small against the relief's scale, then bisect the bracket.
    step = max(0.25, min(-f0 / u[2] / 8.0, 5.0))
    lo, s = 0.0, step
    while s <= s_hi:
        if f(s) >= 0.0:
            hi = s
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                if f(mid) >= 0.0:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 1e-4:
                    break
            return 0.5 * (lo + hi)
        lo, s = s, s + step
    return math.nan
