"""The adaptive layer as the autopilot runs it (seed 001 Fig. 5, middle):
one online identifier per loop at the adaptive sampling period, the
residual-buoyancy estimate for the depth loop (seed 001 eq. 55), and the
estimates it hands to the control layer's supervisory switches.

Control quantities are in the paper's "control units" (seed 001 section
7.1.2: U = 55.062 units hold the 2.7 N positive buoyancy, so one unit is
0.049 N of thrust). CU_FORCE_N and CU_MOMENT_NM turn them into the
control layer's newtons and newton-metres, so the paper's gains and
identified K apply unchanged.
"""

from __future__ import annotations

import math

from ..params import ParamDef
from .buoyancy import ResidualBuoyancyEstimator
from .models import DEPTH_SCALE, HEADING_SCALE
from .online import IdentConfig, IdentEstimate, OnlineIdentifier
from .telemetry import estimate_values
from .thrust_delay import DelayEstimate, ThrustDelayEstimator

PARAMS = [
    ParamDef("CU_FORCE_N", 2.7 / 55.062, 1e-4, 100.0, "N/unit",
             "thrust of one control unit (seed 001 7.1.2: 55.062 units hold the 2.7 N buoyancy)"),
    ParamDef("CU_MOMENT_NM", 0.40 * 2.7 / 55.062, 1e-5, 100.0, "N m/unit",
             "yaw moment of one control unit: CU_FORCE_N across the main pair's 0.40 m arm"),
]


class AdaptiveLayer:
    def __init__(self, params):
        self.params = params
        self.heading = OnlineIdentifier(IdentConfig.model_from_params(params, "heading"),
                                        IdentConfig.from_params(params, "heading"), scale=HEADING_SCALE, angular=True)
        self.depth = OnlineIdentifier(IdentConfig.model_from_params(params, "depth"),
                                      IdentConfig.from_params(params, "depth"), scale=DEPTH_SCALE)
        self.buoyancy = ResidualBuoyancyEstimator()
        self.buoyancy_units: float | None = None     # g of eq. 55 (control units; negative = floats up)
        self.heading_estimate: IdentEstimate | None = None
        self.depth_estimate: IdentEstimate | None = None
        self.thrust_delay = ThrustDelayEstimator.from_params(params)
        self.thrust_delay_estimate: DelayEstimate | None = None

    def observe(self, u_heading: float, u_depth: float, dt_s: float, time_s: float | None = None,
                yaw_moment_sent_nm: float | None = None) -> None:
        """The control applied this control cycle (control units) and, for the thrust-delay scan,
        the yaw moment the thrusters were told after allocation (N m) at ``time_s``."""
        self.heading.observe_control(u_heading, dt_s)
        if time_s is not None and yaw_moment_sent_nm is not None:
            self.thrust_delay.observe(time_s, yaw_moment_sent_nm, dt_s)
        g = self.buoyancy_units
        # seed 001 eq. 55: the depth loop's input is the resultant u_f = u + g.
        self.depth.observe_control(u_depth + (g if g is not None else 0.0), dt_s)

    def update(self, time_s: float, nav, u_depth: float, depth_ref_m: float | None) -> None:
        """One adaptive-layer sample (every ID_SAMPLE_S); skipped while no control has been observed
        since the last one (the cycle that arms runs this before the control loop's first output)."""
        if not self.heading.control_observed:
            return
        est = self.heading.update(time_s, nav.yaw_rad, nav.body_rate_rad_s[2])
        if est is not None:
            self.heading_estimate = est
        self.thrust_delay_estimate = self.thrust_delay.update(nav.time_s, nav.body_rate_rad_s[2])
        if depth_ref_m is not None:
            b = self.buoyancy.update(time_s, u_depth, nav.depth_m, nav.depth_rate_m_s, depth_ref_m)
            if b is not None and math.isfinite(b.g):
                self.buoyancy_units = b.g
        if self.buoyancy_units is not None:
            est = self.depth.update(time_s, nav.depth_m, nav.depth_rate_m_s)
            if est is not None:
                self.depth_estimate = est

    def named_values(self) -> dict[str, float]:
        out = {}
        if self.heading_estimate is not None:
            out.update(estimate_values(self.heading_estimate, "H"))
        if self.depth_estimate is not None:
            out.update(estimate_values(self.depth_estimate, "D"))
        td = self.thrust_delay_estimate
        if td is not None:
            out.update({"IDT_D_S": td.delay_s, "IDT_RATIO": td.residual_ratio, "IDT_OK": float(td.confident)})
        if self.buoyancy_units is not None:
            out["BUOY_N"] = -self.buoyancy_units * self.params["CU_FORCE_N"]
        return out
