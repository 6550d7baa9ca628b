"""Seed 000's direct adaptive fuzzy-neural output-feedback controller (DAFNOC), one channel.

Vinh and Phuc fly a finned torpedo's yaw, pitch and roll each with one SISO channel (seed 000
section 3): only the output y is measured, so an observer estimates the error state
e = [y_r - y, y_r' - y'] (eq. 16), a fuzzy-neural network of singleton rules over the estimated
error approximates the ideal law (eqs. 14, 18-19), its output weights adapt online with a
projection that bounds them (eq. 21), and a robust term with a boundary layer covers the
approximation error and the disturbance (eq. 22). Output: a normalised fin command in [-1, 1].
The paper prints no gains; the defaults are ours (docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..mathutil import wrap_pi
from ..params import ParamDef

PARAMS = [
    ParamDef("DAF_KC1", 0.1, 0.01, 100.0, "1/s^2", "DAFNOC: error feedback K_c on e (eq. 14; A0 - B K_c' Hurwitz)"),
    ParamDef("DAF_KC2", 0.5, 0.01, 100.0, "1/s", "DAFNOC: error feedback K_c on e' (eq. 14)"),
    ParamDef("DAF_K01", 4.0, 0.01, 100.0, "1/s", "DAFNOC: observer gain K_0 on e (eq. 16)"),
    ParamDef("DAF_K02", 4.0, 0.01, 1000.0, "1/s^2", "DAFNOC: observer gain K_0 on e' (eq. 16)"),
    ParamDef("DAF_LAMBDA_S", 6.0, 0.0, 100.0, "s",
             "DAFNOC: the error the laws act on is e + lambda e^' (L(s) making H(s) L(s) SPR, eq. 20)"),
    ParamDef("DAF_GAMMA", 0.2, 0.0, 1000.0, "1/(rad s)", "DAFNOC: weight adaptation rate gamma (eq. 21)"),
    ParamDef("DAF_M", 3.0, 0.01, 100.0, "", "DAFNOC: bound m on the weight vector's norm (eq. 21's projection)"),
    ParamDef("DAF_RHO", 1.0, 0.0, 1.0, "", "DAFNOC: robust term's size rho (eq. 22), command units"),
    ParamDef("DAF_PHI_DEG", 12.0, 0.01, 90.0, "deg", "DAFNOC: robust term's boundary layer phi (eq. 22)"),
    ParamDef("DAF_E_DEG", 30.0, 1.0, 180.0, "deg", "DAFNOC: span of the fuzzy sets on the estimated error"),
    ParamDef("DAF_DE_DEG_S", 10.0, 0.1, 360.0, "deg/s", "DAFNOC: span of the fuzzy sets on its rate"),
]

_SETS = 5                    # Gaussian fuzzy sets per input: h = 25 rules
_MAX_STEP_S = 0.05           # the observer's Euler step is stable below 2 / (K_01 + ...) ~ 0.1 s at the defaults


@dataclass(frozen=True)
class DafnocGains:
    kc: tuple[float, float]
    k0: tuple[float, float]
    lambda_s: float
    gamma: float
    weight_bound: float
    rho: float
    phi_rad: float
    e_span_rad: float
    de_span_rad_s: float

    @staticmethod
    def from_params(p) -> DafnocGains:
        return DafnocGains((p["DAF_KC1"], p["DAF_KC2"]), (p["DAF_K01"], p["DAF_K02"]), p["DAF_LAMBDA_S"],
                           p["DAF_GAMMA"], p["DAF_M"],
                           p["DAF_RHO"], math.radians(p["DAF_PHI_DEG"]), math.radians(p["DAF_E_DEG"]),
                           math.radians(p["DAF_DE_DEG_S"]))


def fuzzy_basis(e1: float, e2: float, e_span: float, de_span: float) -> list[float]:
    """xi(e^) of eq. 19: product inference over 5 x 5 Gaussian sets, normalised to sum 1."""
    def grades(x: float, span: float) -> list[float]:
        width = span / (_SETS - 1)
        return [math.exp(-0.5 * ((x - (-span + 2 * span * i / (_SETS - 1))) / width) ** 2) for i in range(_SETS)]
    g1, g2 = grades(e1, e_span), grades(e2, de_span)
    products = [a * b for a in g1 for b in g2]
    total = sum(products)
    return [x / total for x in products] if total > 0.0 else [1.0 / len(products)] * len(products)


def projected_update(theta: list[float], xi: list[float], e1: float, gamma: float, bound: float) -> list[float]:
    """theta' of eq. 21: gamma e1 xi, projected on the sphere ||theta|| = bound when it would leave it."""
    step = [gamma * e1 * x for x in xi]
    norm2 = sum(t * t for t in theta)
    along = e1 * sum(t * x for t, x in zip(theta, xi, strict=True))      # > 0: the step leaves the sphere
    if norm2 >= bound * bound and along > 0.0:
        k = gamma * along / norm2
        step = [s - k * t for s, t in zip(step, theta, strict=True)]
    return step


def robust_term(e1: float, rho: float, phi: float) -> float:
    """v of eq. 22: rho sgn(e1) outside the boundary layer phi, rho e1 / phi inside."""
    if abs(e1) > phi:
        return rho if e1 > 0.0 else -rho
    return rho * e1 / phi


class Dafnoc:
    """One channel: ``update(reference, measured, reference_rate, dt)`` -> command in [-1, 1]."""

    name = "dafnoc"

    def __init__(self, gains: DafnocGains, angle: bool = True):
        self.gains = gains
        self.angle = angle
        self.reset()

    def reset(self) -> None:
        self.e_hat = [0.0, 0.0]                 # estimated [e, e']
        self.theta = [0.0] * (_SETS * _SETS)     # the rules' output singletons
        self.last = {"e1": 0.0, "u_f": 0.0, "v": 0.0, "u": 0.0}

    def update(self, reference: float, measured: float, dt_s: float, limited: bool = False) -> float:
        """``limited``: the command could not be given in full (a fin at its limit, or too slow to
        lift): the weights then do not adapt, as a PID's integral does not wind up."""
        g = self.gains
        e1 = reference - measured                # only the output is measured (E1 = C' e)
        if self.angle:
            e1 = wrap_pi(e1)
        if not math.isfinite(e1):
            return 0.0
        xi = fuzzy_basis(self.e_hat[0], self.e_hat[1], g.e_span_rad, g.de_span_rad_s)
        u_f = sum(t * x for t, x in zip(self.theta, xi, strict=True))              # eq. 18
        # eqs. 20-22 act on the output error through L(s) = 1 + lambda s, which makes H(s) L(s) SPR
        # for the double-integrator error model (H(s) L(s) ~ (1 + lambda s) / s^2 closed by K_0)
        s_err = e1 + g.lambda_s * self.e_hat[1]
        v = robust_term(s_err, g.rho, g.phi_rad)                                    # eq. 22
        u = min(max(u_f + v, -1.0), 1.0)                                            # eq. 15
        if dt_s > 0.0:
            # eq. 21, then eq. 16 (A0 e^ - B K_c' e^ + K_0 (E1 - E1^)), both one Euler step; the step is
            # capped (the first cycle after a pause can be seconds long, past the observer's Euler limit)
            dt_s = min(dt_s, _MAX_STEP_S)
            if not limited and abs(u_f + v) < 1.0:
                step = projected_update(self.theta, xi, s_err, g.gamma, g.weight_bound)
                theta = [t + dt_s * s for t, s in zip(self.theta, step, strict=True)]
                norm = math.sqrt(sum(t * t for t in theta))
                # the projection keeps d||theta||/dt <= 0 on the bound; a discrete step may still
                # cross it by O(dt^2): put it back
                self.theta = theta if norm <= g.weight_bound else [t * g.weight_bound / norm for t in theta]
            a, b = self.e_hat
            innovation = e1 - a
            self.e_hat = [a + dt_s * (b + g.k0[0] * innovation),
                          b + dt_s * (-g.kc[0] * a - g.kc[1] * b + g.k0[1] * innovation)]
        self.last = {"e1": e1, "s": s_err, "u_f": u_f, "v": v, "u": u}
        return u
