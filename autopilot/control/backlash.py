"""Inverse of the backlash-like hysteresis (seed 003 eq. 3) on an actuator's normalised command.

Seed 003's law only dominates the hysteresis's bounded offset d(tau) with
its cubic damping term. Where that offset is a large part of the actuator's
range (a worn gear train), a law that asks for w gets something else for
seconds and limit-cycles. The autopilot knows the commands it sent and the
hysteresis's nominal parameters (its vehicle description), so it can run the
same model and send, each cycle, the command v whose modelled output is the
w it wants.

Over a step in which v moves linearly from v0 to v1 (s = sgn(v1 - v0), k = s (B1 - c) / Lambda):

    w(v1) = c v1 + k + (w0 - c v0 - k) exp(-Lambda |v1 - v0|)          (exact, eq. 3)

When c > 2 B1 (seed 003's c = 1, B1 = 0.346), w first moves the
wrong way after a reversal: it has its extremum at |v1 - v0| = ln(Lambda A / c) / Lambda,
A = w0 - c v0 - k, and is monotonic beyond it. The inverse searches that
monotonic part by bisection; a w out of reach gives the full command.
"""

from __future__ import annotations

import math


def hysteresis_step(c: float, lam: float, b1: float, v0: float, w0: float, v1: float) -> float:
    """Seed 003 eq. 3 integrated exactly for v moving linearly from v0 to v1: the output at v1."""
    dv = v1 - v0
    if dv == 0.0:
        return w0
    s = 1.0 if dv > 0 else -1.0
    k = s * (b1 - c) / lam
    return c * v1 + k + (w0 - c * v0 - k) * math.exp(-lam * abs(dv))


class BacklashInverse:
    """Tracks the modelled (v, w) of one actuator and inverts it. Units: normalised command in [-1, 1]."""

    def __init__(self, c: float, lam: float, b1: float, v_max: float = 1.0):
        if not (c > 0 and lam > 0 and c > b1):
            raise ValueError("hysteresis needs c > 0, lambda > 0 and c > b1 (seed 003 eq. 3)")
        self.c, self.lam, self.b1, self.v_max = c, lam, b1, v_max
        self.reset()

    def reset(self, v: float = 0.0, w: float = 0.0) -> None:
        self.v, self.w = v, w

    def output(self, v1: float) -> float:
        return hysteresis_step(self.c, self.lam, self.b1, self.v, self.w, v1)

    def command(self, w_wanted: float) -> float:
        """The command to send so that the modelled output is ``w_wanted``; the model advances to it."""
        v0, w0 = self.v, self.w
        if not math.isfinite(w_wanted) or abs(w_wanted - w0) < 1e-12:
            return v0
        s = 1.0 if w_wanted > w0 else -1.0
        k = s * (self.b1 - self.c) / self.lam
        a = w0 - self.c * v0 - k
        # beyond the extremum the output moves monotonically with v
        start = math.log(self.lam * s * a / self.c) / self.lam if self.lam * s * a > self.c else 0.0
        lo = v0 + s * max(start, 0.0)
        hi = s * self.v_max
        if s * (hi - lo) <= 0.0 or s * (self.output(hi) - w_wanted) <= 0.0:
            v1 = hi if s * (hi - v0) > 0 else v0       # out of reach: as far as the command goes
        else:
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if s * (self.output(mid) - w_wanted) < 0.0:
                    lo = mid
                else:
                    hi = mid
            v1 = hi
        self.w = self.output(v1)
        self.v = v1
        return v1
