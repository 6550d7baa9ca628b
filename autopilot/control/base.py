"""The one interface every control law implements, so the mode manager and
the supervisory switch (seed 001 Fig. 8) can swap laws without knowing them.

A law maps a reference and a measured state of one loop (heading, depth,
surge...) to a normalised demand. ``limited`` says the demand was clipped
further down the chain (allocation or thruster saturation): integrators may
then shrink but not grow (anti-windup where it belongs, as in AC_PID).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class LoopState:
    """What a single-loop law sees: measurement and its rate, in SI units."""

    value: float          # e.g. yaw_rad or depth_m
    rate: float           # e.g. yaw_rate_rad_s or depth_rate_m_s (measured, not differentiated)
    time_s: float


class Controller(Protocol):
    name: str

    def reset(self, output: float = 0.0) -> None:
        """Forget history; start so that the next output is ``output`` (bumpless transfer)."""

    def update(self, reference: float, state: LoopState, dt_s: float, limited: bool = False) -> float:
        """One step of the law; returns the demand."""

    def report(self) -> dict[str, float]:
        """The law's internal figures (terms, gains) for telemetry and logs."""
