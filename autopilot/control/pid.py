"""The fixed-gain PID: the law the control layer always has ready (seed 001
section 7.2 falls back to it whenever the identified model is not valid).

The D term acts on the measured rate, not on the differentiated error (seed
001 eq. 37: velocity feedback removes a closed-loop zero and a derivative
kick on set-point steps). Anti-windup as in AC_PID: while the output is
saturated here or ``limited`` further down the chain, the integrator may
shrink but not grow; with integral separation (seed 001 eq. 49) it stops
while the error is outside a band, so a long slew does not wind it up.
Non-finite input leaves the state alone and gives 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .base import LoopState


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped into (-pi, pi]: every heading error the short way."""
    a = math.fmod(angle_rad + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


@dataclass
class PidGains:
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    i_max: float = 0.0           # bound on |ki * integral|, output units
    out_max: float = math.inf    # bound on |output|
    i_band: float = math.inf     # integrate only while |error| <= i_band (seed 001 eq. 49)


class FixedPid:
    """u = kp e + ki int(e) - kd rate (+ feed-forward), e = reference - value."""

    def __init__(self, name: str, gains: PidGains, angle: bool = False, bump_tc_s: float = 2.0):
        self.name = name
        self.gains = gains
        self.angle = angle
        self.bump_tc_s = bump_tc_s
        self._i_term = 0.0
        self._bump = 0.0
        self._bump_to: float | None = None
        self._last = {"p": 0.0, "i": 0.0, "d": 0.0, "error": 0.0, "output": 0.0}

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
        self._i_term = 0.0
        self._bump = 0.0
        self._bump_to = output if math.isfinite(output) else 0.0

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False,
               feed_forward: float = 0.0) -> float:
        if not (math.isfinite(reference) and math.isfinite(state.value) and math.isfinite(state.rate)):
            return 0.0
        g = self.gains
        error = reference - state.value
        if self.angle:
            error = wrap_pi(error)
        p = g.kp * error
        d = -g.kd * state.rate
        if self._bump_to is not None and g.ki > 0.0 and abs(error) <= g.i_band:
            self._i_term = max(-g.i_max, min(g.i_max, self._bump_to - (p + d + feed_forward)))
        unclipped = p + self._i_term + d + feed_forward
        if g.ki > 0.0 and dt_s > 0.0 and abs(error) <= g.i_band:
            step = g.ki * error * dt_s
            saturated = limited or abs(unclipped) >= g.out_max
            # Anti-windup: while saturated only a step that reduces |I| is taken.
            if not saturated or (step * self._i_term < 0.0):
                self._i_term = max(-g.i_max, min(g.i_max, self._i_term + step))
        raw = p + self._i_term + d + feed_forward
        if self._bump_to is not None:
            self._bump = self._bump_to - raw
            self._bump_to = None
        elif self._bump and dt_s > 0.0:
            self._bump *= math.exp(-dt_s / self.bump_tc_s)
        out = max(-g.out_max, min(g.out_max, raw + self._bump))
        self._last = {"p": p, "i": self._i_term, "d": d, "error": error, "output": out}
        return out

    def report(self) -> dict[str, float]:
        return dict(self._last)
