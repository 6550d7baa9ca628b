"""A hedge-algebra controller (HAC) for one orientation channel, seed 000's second law.

Seed 000 compares DAFNOC with its authors' hedge-algebra controller (its reference [4], not
reproduced in the paper), and gives the target function its parameters are designed for (eq. 28).
This is the hedge-algebra controller as that literature builds it: the error and its rate are
semantised onto [0, 1] (piecewise linearly, 0 on the neutral label W); the linguistic labels of
one generator pair {small, large} with the hedges {Very, Little} are quantified by the hedge
algebra's fuzziness measures (theta = fm(small), alpha = mu(Little)); a PD-like rule table over
seven labels gives the output label at each pair of quantified values, and the control is the
bilinear interpolation of that table's semantic surface, desemantised to a fin command in
[-1, 1].
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from ..mathutil import wrap_pi
from ..params import ParamDef

PARAMS = [
    ParamDef("HA_THETA", 0.5, 0.05, 0.95, "", "hedge algebra: fuzziness measure theta = fm(small)"),
    ParamDef("HA_ALPHA", 0.5, 0.05, 0.95, "", "hedge algebra: fuzziness measure alpha = mu(Little)"),
    ParamDef("HA_E_DEG", 30.0, 1.0, 180.0, "deg", "hedge algebra: the error semantised onto [0, 1] over +/- this"),
    ParamDef("HA_DE_DEG_S", 10.0, 0.1, 360.0, "deg/s", "hedge algebra: the rate semantised over +/- this"),
    ParamDef("HA_GAIN", 1.0, 0.01, 1.0, "", "hedge algebra: the command at the output's extreme labels"),
]


def quantified_labels(theta: float, alpha: float) -> list[float]:
    """The semantically quantifying mapping of the seven labels 0, V small, small, W, large,
    V large, 1 (Very the positive hedge, beta = 1 - alpha = mu(Very)): v(small) = theta - alpha
    theta, v(V small) = v(small) - (1 - alpha) fm(V small) with fm(V small) = beta theta, and
    their mirrors about W = theta."""
    beta = 1.0 - alpha
    small = theta - alpha * theta
    very_small = small - (1.0 - alpha) * beta * theta
    large = theta + alpha * (1.0 - theta)
    very_large = large + (1.0 - alpha) * beta * (1.0 - theta)
    return [0.0, very_small, small, theta, large, very_large, 1.0]


@dataclass(frozen=True)
class HaGains:
    theta: float
    alpha: float
    e_span_rad: float
    de_span_rad_s: float
    gain: float

    @staticmethod
    def from_params(p) -> HaGains:
        return HaGains(p["HA_THETA"], p["HA_ALPHA"], math.radians(p["HA_E_DEG"]), math.radians(p["HA_DE_DEG_S"]),
                       p["HA_GAIN"])


def _semantise(x: float, span: float, w: float) -> float:
    """[-span, span] onto [0, 1], piecewise linear with 0 on the neutral W."""
    r = min(max(x / span, -1.0), 1.0)
    return w * (1.0 + r) if r < 0.0 else w + (1.0 - w) * r


def _desemantise(s: float, w: float) -> float:
    return (s - w) / w if s < w else (s - w) / (1.0 - w)


class HedgeAlgebraController:
    """``update(reference, measured, rate, dt)`` -> fin command in [-1, 1]."""

    name = "hedge_algebra"

    def __init__(self, gains: HaGains, angle: bool = True):
        self.gains = gains
        self.angle = angle
        self.grid = quantified_labels(gains.theta, gains.alpha)
        # PD-like rules: the output label is the error's plus the rate's, about W (index 3)
        self.table = [[self.grid[min(max(i + j - 3, 0), 6)] for j in range(7)] for i in range(7)]
        self.last = {"e": 0.0, "u": 0.0}

    def reset(self) -> None:
        self.last = {"e": 0.0, "u": 0.0}

    def surface(self, s_e: float, s_de: float) -> float:
        """The semantic output at quantified inputs: bilinear on the quantified grid."""
        g = self.grid
        i = min(max(bisect.bisect_right(g, s_e) - 1, 0), 5)
        j = min(max(bisect.bisect_right(g, s_de) - 1, 0), 5)
        a = (s_e - g[i]) / (g[i + 1] - g[i])
        b = (s_de - g[j]) / (g[j + 1] - g[j])
        t = self.table
        return ((1 - a) * (1 - b) * t[i][j] + a * (1 - b) * t[i + 1][j]
                + (1 - a) * b * t[i][j + 1] + a * b * t[i + 1][j + 1])

    def update(self, reference: float, measured: float, rate: float, dt_s: float = 0.0) -> float:
        e = reference - measured
        if self.angle:
            e = wrap_pi(e)
        if not (math.isfinite(e) and math.isfinite(rate)):
            return 0.0
        g = self.gains
        # the error's rate is -rate for a set-point held still
        w = g.theta
        s = self.surface(_semantise(e, g.e_span_rad, w), _semantise(-rate, g.de_span_rad_s, w))
        u = g.gain * _desemantise(s, w)
        self.last = {"e": e, "u": u}
        return u
