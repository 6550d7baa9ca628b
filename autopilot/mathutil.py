"""The autopilot's one angle wrap (every layer takes a heading error the short way with it)."""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi


def wrap_pi(angle: float, period: float = TWO_PI) -> float:
    """``angle`` wrapped into (-period/2, period/2]: (-pi, pi] for radians, (-180, 180] with period 360.

    fmod rather than %: exact for the small multiples of the period met here, and it is on the
    per-cycle path (navigation, guidance, the control laws).
    """
    half = 0.5 * period
    a = math.fmod(angle + half, period)
    if a <= 0.0:
        a += period
    return a - half
