"""The comparison law for seed 003's Table 1: a tuned PID, named as such.

Seed 003 compares against its reference [42] without describing that law
beyond its results, so the comparison here is the straightforward peer an
engineer would fly: the same guidance and the same kinematic step (the
virtual controls alpha_u, alpha_r and the dynamic-surface filters of
autopilot/control/neural_damping.py), with the kinetic step done by two of
the project's fixed PIDs on the filtered surge-speed and yaw-rate
references, plus the same m_i beta_i' feed-forward. Gains tuned on the
calm, backlash-free plant (docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .base import LoopState
from .neural_damping import (
    KinematicStep,
    NeuralDampingGains,
    ShipCommand,
    ShipState,
    ShipTarget,
)
from .pid import FixedPid, PidGains


@dataclass(frozen=True)
class ShipPidGains:
    surge_kp: float = 4.0e5        # N / (m/s)
    surge_ki: float = 4.0e4        # N / m
    surge_imax: float = 4.0e5      # N
    yaw_kp: float = 4.0e8          # N m / (rad/s)
    yaw_ki: float = 4.0e7          # N m / rad
    yaw_imax: float = 4.0e6        # N m


class ShipPid:
    name = "tuned PID (in place of seed 003's ref. [42])"

    def __init__(self, m_u_kg: float, m_r_kg_m2: float, tau_u_max_n: float, tau_r_max_nm: float,
                 gains: ShipPidGains | None = None, kinematics: NeuralDampingGains | None = None,
                 tau_u_min_n: float | None = None, u_max_m_s: float = math.inf):
        gains = gains or ShipPidGains()
        kinematics = kinematics or NeuralDampingGains()
        self.m_u, self.m_r, self.c = float(m_u_kg), float(m_r_kg_m2), kinematics.c
        self.tau_u_max, self.tau_r_max = tau_u_max_n, tau_r_max_nm
        self.tau_u_min = -tau_u_max_n if tau_u_min_n is None else tau_u_min_n
        self.step1 = KinematicStep(kinematics, u_max_m_s)
        self.surge = FixedPid("ship surge", PidGains(kp=gains.surge_kp, ki=gains.surge_ki, i_max=gains.surge_imax,
                                                         out_max=tau_u_max_n))
        self.yaw = FixedPid("ship yaw rate", PidGains(kp=gains.yaw_kp, ki=gains.yaw_ki, i_max=gains.yaw_imax,
                                                           out_max=tau_r_max_nm))

    def reset(self) -> None:
        self.step1.reset()
        self.surge.reset()
        self.yaw.reset()

    def update(self, ship: ShipState, target: ShipTarget, dt_s: float) -> ShipCommand:
        alpha_u, alpha_r, beta_u, beta_r, beta_u_dot, beta_r_dot, z, psi_err = self.step1.update(ship, target, dt_s)
        tau_u = self.surge.update(beta_u, LoopState(ship.u_m_s, 0.0, 0.0), dt_s,
                                  feed_forward=self.m_u * beta_u_dot / self.c)
        tau_r = self.yaw.update(beta_r, LoopState(ship.r_rad_s, 0.0, 0.0), dt_s,
                                feed_forward=self.m_r * beta_r_dot / self.c)
        tau_u = min(max(tau_u, self.tau_u_min), self.tau_u_max)
        return ShipCommand(tau_u, tau_r, alpha_u, alpha_r, z, psi_err)
