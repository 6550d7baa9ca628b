"""The one PID core of the control layer, and the fixed-gain PID built on it.

``PidCore`` is the law of seed 001 eqs. 48-53 in its general form

    u = kp e - kd rate + I + T + feed-forward (+ a fading transfer offset)

with the D term on the measured rate, not the differentiated error (eq. 37:
velocity feedback removes a closed-loop zero and a derivative kick on
set-point steps), integral separation (eq. 49: I accumulates only while
|e| <= i_band, and is frozen, not dropped, outside), the robust term T of
eqs. 52-53 (``robust`` = epsilon), and anti-windup as in AC_PID: while the
output is saturated here or ``limited`` further down the chain, the
integrator may shrink towards zero but not grow. Bumpless transfer: after
``reset(output)`` the next output is ``output``; the difference to the law's
own demand is an offset that fades with ``bump_tc_s``; a gain change through
``set_gains`` is bumpless the same way.

Every law uses it: ``FixedPid`` (the fallback the control layer always has
ready, seed 001 section 7.2), the self-tuning and the predictive PID
(selftuning.py, predictive.py). Non-finite input is the caller's to refuse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..mathutil import wrap_pi
from .base import LoopState


@dataclass(frozen=True, kw_only=True)
class PidGains:
    """Gains and bounds of one PID; keyword-only, so a call site cannot swap ki and kd."""

    kp: float
    ki: float = 0.0
    kd: float = 0.0              # on the measured rate
    i_max: float = 0.0           # bound on |integral term|, output units
    out_max: float = math.inf    # bound on |output|
    i_band: float = math.inf     # integrate only while |error| <= i_band (seed 001 eq. 49)
    robust: float = 0.0          # epsilon of the robust term (seed 001 eq. 53); 0 = none


def _clamp(x: float, bound: float) -> float:
    return min(max(x, -bound), bound)


class PidCore:
    """The law on an error and a rate already in the law's units. See the module docstring.

    Two choices differ between the laws and are options here:
    - ``preload_integral``: on a transfer (``reset``) inside the band, the integrator takes what P
      and D leave of the handed-over output (the fixed PID: near the set-point that output is the
      disturbance estimate); otherwise it all goes into the fading offset (the adaptive laws,
      whose integral is that estimate already).
    - ``saturation``: what counts as saturated for anti-windup: ``"demand"`` this step's demand
      before the integrator step (AC_PID's), ``"output"`` the last output (the adaptive laws').
    """

    def __init__(self, gains: PidGains, *, bump_tc_s: float = 2.0, preload_integral: bool = False,
                 saturation: str = "output"):
        if bump_tc_s <= 0:
            raise ValueError("bump_tc_s must be > 0")
        if saturation not in ("demand", "output"):
            raise ValueError(f"saturation must be 'demand' or 'output', not {saturation!r}")
        self._check(gains)
        self._gains = gains
        self._next: PidGains | None = None
        self.bump_tc_s = bump_tc_s
        self.preload_integral = preload_integral
        self._saturation_on_demand = saturation == "demand"
        self.reset(0.0)
        self._preset: float | None = None     # a fresh law starts from its own output, not from a transfer

    @staticmethod
    def _check(g: PidGains) -> None:
        if not all(math.isfinite(v) and v >= 0.0 for v in (g.kp, g.ki, g.kd, g.robust)):
            raise ValueError(f"gains must be finite and >= 0, got {g}")
        if g.i_max < 0 or g.i_band < 0 or not g.out_max > 0:
            raise ValueError(f"i_max and i_band must be >= 0, out_max > 0, got {g}")

    @property
    def gains(self) -> PidGains:
        """The gains in force from the next step on."""
        return self._next or self._gains

    def set_gains(self, gains: PidGains, bumpless: bool = True) -> None:
        """New gains from the next step; ``bumpless`` keeps that step's output where it was."""
        self._check(gains)
        if bumpless:
            self._next = gains
        else:
            self._gains, self._next = gains, None

    def retune(self, gains: PidGains) -> None:
        """New kp, ki, kd (an identified model's design), the bounds kept; bumpless."""
        self.set_gains(replace(self.gains, kp=gains.kp, ki=gains.ki, kd=gains.kd))

    def reset(self, output: float = 0.0) -> None:
        """Clear the integral; the next output will be ``output`` (then the offset fades)."""
        self.integral = 0.0
        self.offset = 0.0
        self._preset = float(output) if math.isfinite(output) else 0.0
        self.last_output = self._preset
        self.terms = {"p": 0.0, "d": 0.0, "i": 0.0, "t": 0.0, "offset": 0.0}

    @staticmethod
    def _pd_t(g: PidGains, e: float, rate: float) -> tuple[float, float, float]:
        p = g.kp * e
        d = -g.kd * rate
        # eqs. 52-53: while the error grows (de/dt = -rate: the reference is piecewise constant)
        t = g.robust * abs(p + d) * math.copysign(1.0, e) if g.robust and e * -rate > 0.0 else 0.0
        return p, d, t

    def step(self, error: float, rate: float, dt_s: float, limited: bool = False,
             i_error: float | None = None, feed_forward: float = 0.0) -> float:
        """One step; ``i_error`` (default ``error``) is what the integral (and its band) acts on."""
        ie = error if i_error is None else i_error
        g_old = self._gains
        if self._next is not None:
            self._gains, self._next = self._next, None
        g = self._gains
        # the offset fades first, so a transfer made on this step lands exactly
        if dt_s > 0.0 and self.offset:
            self.offset *= math.exp(-dt_s / self.bump_tc_s)
        p, d, t = self._pd_t(g, error, rate)
        if g is not g_old and self._preset is None:
            p0, d0, t0 = self._pd_t(g_old, error, rate)
            self.offset += (p0 + d0 + t0) - (p + d + t)
        inside = g.ki > 0.0 and abs(error) <= g.i_band and abs(ie) <= g.i_band
        if inside and self._preset is not None and self.preload_integral:
            self.integral = _clamp(self._preset - (p + d + t + feed_forward), g.i_max)
        if inside and dt_s > 0.0:
            new_i = _clamp(self.integral + g.ki * ie * dt_s, g.i_max)
            demand = p + d + t + self.integral + feed_forward if self._saturation_on_demand else self.last_output
            if limited or abs(demand) >= g.out_max:
                # anti-windup: only towards zero, and not past it
                if self.integral > 0.0:
                    new_i = min(max(new_i, 0.0), self.integral)
                else:
                    new_i = max(min(new_i, 0.0), self.integral)
            self.integral = new_i
        raw = p + d + t + self.integral + feed_forward
        if self._preset is not None:
            self.offset = self._preset - raw
            self._preset = None
        u = _clamp(raw + self.offset, g.out_max)
        self.terms = {"p": p, "d": d, "i": self.integral, "t": t, "offset": self.offset}
        self.last_output = u
        return u


class FixedPid:
    """u = kp e + ki int(e) - kd rate (+ feed-forward), e = reference - value, in SI units."""

    def __init__(self, name: str, gains: PidGains, angle: bool = False, bump_tc_s: float = 2.0):
        self.name = name
        self.angle = angle
        self.core = PidCore(gains, bump_tc_s=bump_tc_s, preload_integral=True, saturation="demand")
        self._error = 0.0

    @property
    def gains(self) -> PidGains:
        return self.core.gains

    @gains.setter
    def gains(self, gains: PidGains) -> None:
        """A parameter change: taken at once (not faded in, as a user changing HDG_KP expects)."""
        self.core.set_gains(gains, bumpless=False)

    def reset(self, output: float = 0.0) -> None:
        """Start so that the next output is ``output`` (bumpless transfer from another law).

        At the next update, if the error is inside the integral band, the
        integrator takes what the P and D terms leave of ``output`` (as much as
        it can hold); the rest is an offset faded out with time constant
        ``bump_tc_s``. Outside the band the integrator starts empty and all of
        it fades: a transient demand (a turn handed over mid-way) loaded into
        an integrator that integral separation then freezes would stay for
        good, and hold the heading tens of degrees off its set-point.
        """
        self.core.reset(output)

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False,
               feed_forward: float = 0.0) -> float:
        if not (math.isfinite(reference) and math.isfinite(state.value) and math.isfinite(state.rate)):
            return 0.0
        error = reference - state.value
        if self.angle:
            error = wrap_pi(error)
        self._error = error
        return self.core.step(error, state.rate, dt_s, limited, feed_forward=feed_forward)

    def report(self) -> dict[str, float]:
        t = self.core.terms
        return {"p": t["p"], "i": t["i"], "d": t["d"], "error": self._error, "output": self.core.last_output}
