"""Self-tuning PID of seed 001 section 6 (eqs. 37-53).

    u = Kp e - Kd r + K'i integral(e) + T                       (eq. 51)

with e = reference - measurement and r the measured rate (velocity feedback
in the D term, eq. 37: the closed loop loses a zero). The gains follow the
identified model rate/u = K / (tau s + 1) and the design (wn, zeta):

    Kp = wn^2 tau / K           (eq. 41)
    Kd = (2 zeta wn tau - 1) / K (eq. 42; held at 0 when negative: the plant's
                                  own damping already exceeds the design)
    Ki = wn / 10 Kp             (eq. 50)

Integral separation (eqs. 48-49): the integral accumulates only while
|e| <= eta. Outside the band it is frozen, not dropped: eq. 49 read as
K'i = 0 would make the output jump by the whole integral at the band's edge,
and the frozen integral is the disturbance estimate (current, buoyancy) from
the last hold, which the next hold wants.

Robust term (eqs. 52-53): T = Kt sig(e) while e de/dt > 0 (the error is
growing), with Kt = epsilon |Kp e - Kd r|. de/dt is taken as -r (the
reference is piecewise constant; differencing a stepped reference would fire
the term on every step).

Units: the law works in model units (heading in degrees, K in deg/s per
control unit as seed 001 reports it); ``scale`` converts the SI LoopState
(rad, rad/s or m, m/s) to them. With ``angular=True`` the heading error is
wrapped to (-pi, pi] before scaling, so every turn goes the short way.
The output is in the paper's control units; the allocation scales it.

Bumpless: ``reset(output)`` and every gain change add an offset that makes
the next output equal to the previous one; the offset then fades with time
constant ``bump_tc_s``. ``limited`` (or the law's own output clamp) lets the
integrator shrink but not grow.
"""

from __future__ import annotations

import math
from dataclasses import replace

from autopilot.adaptive.models import LoopModel
from autopilot.control.base import LoopState
from autopilot.control.pid import PidCore, PidGains
from autopilot.mathutil import wrap_pi
from autopilot.params import ParamDef

PARAMS = [
    ParamDef("ST_WN", 0.2, 0.01, 5.0, "rad/s", "Self-tuning design natural frequency (seed 001 eqs. 39-42)"),
    ParamDef("ST_ZETA", 1.0, 0.1, 3.0, "", "Self-tuning design damping ratio (seed 001 eqs. 39-42)"),
    ParamDef("ST_ETA", 2.0, 0.0, 1000.0, "deg or m", "Integral separation band eta (seed 001 eq. 49)"),
    ParamDef("ST_EPS", 0.1, 0.0, 2.0, "", "Robust term scale epsilon, Kt = eps |PD| (seed 001 eq. 53)"),
    ParamDef("ST_IMAX", 300.0, 0.0, 1e5, "control units", "Limit of the integral term"),
    ParamDef("ST_UMAX", 1000.0, 0.0, 1e6, "control units", "Output limit of the law"),
    ParamDef("ST_BUMP_TC", 2.0, 0.01, 120.0, "s", "Fade time constant of the bumpless-transfer offset"),
    # The depth loop's own design: its plant (K 0.0042 cm/s per unit, tau 0.4965 s, no delay) is
    # fast and heavily damped, so the heading's wn 0.2 would make it a 0.02 rad/s crawl. wn 1,
    # zeta 1 give Kp 118 units/cm (580 N/m, the fixed DEP_KP's 600), Kd 0 (the plant's own
    # damping is the design's), Ki 11.8. The output limit is the vertical pair's 120 N upward.
    ParamDef("ST_D_WN", 1.0, 0.01, 10.0, "rad/s", "Depth self-tuning design natural frequency (eqs. 39-42)"),
    ParamDef("ST_D_ZETA", 1.0, 0.1, 3.0, "", "Depth self-tuning design damping ratio (eqs. 39-42)"),
    ParamDef("ST_D_UMAX", 2450.0, 0.0, 1e6, "control units", "Output limit of the depth self-tuning law"),
]


def design_gains(K: float, tau_s: float, wn: float, zeta: float) -> PidGains:
    """seed 001 eqs. 41, 42 and 50 for the model rate/u = K / (tau s + 1)."""
    if not (K > 0.0 and tau_s > 0.0 and wn > 0.0 and zeta > 0.0):
        raise ValueError(f"design needs K, tau, wn, zeta > 0, got K={K} tau={tau_s} wn={wn} zeta={zeta}")
    kp = wn * wn * tau_s / K                              # eq. 41
    kd = max((2.0 * zeta * wn * tau_s - 1.0) / K, 0.0)    # eq. 42
    ki = wn / 10.0 * kp                                   # eq. 50
    return PidGains(kp=kp, ki=ki, kd=kd)


def separated_pid(gains: PidGains, *, eta: float, epsilon: float, i_limit: float, output_limit: float,
                  bump_tc_s: float) -> PidCore:
    """The adaptive laws' core: ``gains`` (kp, ki, kd) with eq. 49's band ``eta``, eq. 53's ``epsilon``."""
    if eta < 0 or epsilon < 0 or i_limit < 0 or output_limit <= 0:
        raise ValueError("eta, epsilon, i_limit must be >= 0; output_limit > 0")
    return PidCore(replace(gains, i_max=i_limit, out_max=output_limit, i_band=eta, robust=epsilon),
                   bump_tc_s=bump_tc_s)


def loop_error(reference: float, state: LoopState, scale: float, angular: bool) -> tuple[float, float]:
    """(error, rate) in model units; the heading error wrapped to (-pi, pi] first."""
    e = reference - state.value
    if angular:
        e = wrap_pi(e)
    return scale * e, scale * state.rate


def _finite(*vals: float) -> bool:
    return all(math.isfinite(v) for v in vals)


class SelfTuningPid:
    """Controller: the seed 001 self-tuning PID, its gains set from an identified (K, tau)."""

    def __init__(self, model: LoopModel, *, wn: float = 0.2, zeta: float = 1.0, eta: float = 2.0,
                 epsilon: float = 0.1, i_limit: float = 300.0, output_limit: float = 1000.0,
                 bump_tc_s: float = 2.0, scale: float = 1.0, angular: bool = False, name: str = "selftuning"):
        self.name = name
        self.scale = scale
        self.angular = angular
        self.wn, self.zeta = wn, zeta
        self.model = model
        self.core = separated_pid(design_gains(model.K, model.tau_s, wn, zeta), eta=eta, epsilon=epsilon,
                                  i_limit=i_limit, output_limit=output_limit, bump_tc_s=bump_tc_s)
        self.n_retunes = 0
        self.n_nonfinite = 0

    @staticmethod
    def design_params(loop: str = "heading") -> tuple[str, str, str]:
        """Names of the (wn, zeta, output limit) parameters of ``loop`` 'heading' or 'depth'."""
        return ("ST_D_WN", "ST_D_ZETA", "ST_D_UMAX") if loop == "depth" else ("ST_WN", "ST_ZETA", "ST_UMAX")

    @classmethod
    def from_params(cls, params, model: LoopModel, *, scale: float = 1.0, angular: bool = False,
                    name: str = "selftuning", loop: str = "heading") -> SelfTuningPid:
        """Build from the ST_* parameters (a ParamRegistry or a dict); ``loop`` picks the design."""
        wn, zeta, umax = cls.design_params(loop)
        return cls(model, wn=params[wn], zeta=params[zeta], eta=params["ST_ETA"],
                   epsilon=params["ST_EPS"], i_limit=params["ST_IMAX"], output_limit=params[umax],
                   bump_tc_s=params["ST_BUMP_TC"], scale=scale, angular=angular, name=name)

    @property
    def gains(self) -> PidGains:
        return self.core.gains

    def set_model(self, K: float, tau_s: float, delay_s: float | None = None) -> None:
        """Retune from a newly identified model (bumpless); delay is ignored by this law."""
        gains = design_gains(K, tau_s, self.wn, self.zeta)
        self.model = LoopModel(K, tau_s, self.model.delay_s if delay_s is None else delay_s)
        self.core.retune(gains)
        self.n_retunes += 1

    def set_design(self, wn: float, zeta: float) -> None:
        self.wn, self.zeta = wn, zeta
        self.core.retune(design_gains(self.model.K, self.model.tau_s, wn, zeta))

    def reset(self, output: float = 0.0) -> None:
        self.core.reset(output)

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False) -> float:
        if not _finite(reference, state.value, state.rate, dt_s):
            self.n_nonfinite += 1
            return 0.0
        if dt_s < 0.0:
            raise ValueError(f"dt_s must be >= 0, got {dt_s}")
        e, r = loop_error(reference, state, self.scale, self.angular)
        return self.core.step(e, r, dt_s, limited)

    def report(self) -> dict[str, float]:
        g = self.gains
        return {"kp": g.kp, "kd": g.kd, "ki": g.ki, "K": self.model.K, "tau": self.model.tau_s,
                "out": self.core.last_output, **self.core.terms}
