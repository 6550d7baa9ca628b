"""Thrusters: normalised command in [-1, 1] -> thrust (N) -> body wrench.

First cut (issue 2): thrust demand proportional to the command, saturated
at the thruster's forward / reverse limits, through a first-order lag
integrated exactly over each physics step.
"""

from __future__ import annotations

import numpy as np

from .vehicle import VehicleModel


class ThrusterBank:
    def __init__(self, vehicle: VehicleModel):
        self.matrix = vehicle.thrust_matrix()                       # (6, n)
        self.max_forward_n = np.array([t.max_forward_n for t in vehicle.thrusters])
        self.max_reverse_n = np.array([t.max_reverse_n for t in vehicle.thrusters])
        self.time_constant_s = np.array([t.time_constant_s for t in vehicle.thrusters])
        self.count = len(vehicle.thrusters)
        self.thrust_n = np.zeros(self.count)
        self.efficiency = np.ones(self.count)                         # 0 = thruster lost

    def demand_n(self, commands: np.ndarray) -> np.ndarray:
        c = np.clip(np.nan_to_num(commands[: self.count]), -1.0, 1.0)
        return np.where(c >= 0.0, c * self.max_forward_n, c * self.max_reverse_n) * self.efficiency

    def step(self, commands: np.ndarray, dt_s: float) -> np.ndarray:
        """Advance the rotor lag by dt_s; return the wrench [X Y Z K M N] to hold over the step."""
        alpha = 1.0 - np.exp(-dt_s / self.time_constant_s)
        self.thrust_n = self.thrust_n + alpha * (self.demand_n(commands) - self.thrust_n)
        return self.matrix @ self.thrust_n
