"""Thrust allocation: a body wrench demand -> one normalised command per thruster.

The frame's thrust matrix B (6 x n: thruster forces in N -> [X Y Z K M N])
comes from the vehicle description's ``thrusters`` (params/frames/, parsed by autopilot/vehicle.py;
the frame definition, like ArduSub's motor matrix). The minimum-norm solution f = B^+ tau is exact
for every wrench the frame can produce; the axes it cannot produce (roll on
a frame with every thruster in one plane) are zeroed. Surge has the lowest
priority (as in ArduSub's motor mixing, attitude before throttle): the
thrusters first make heave, sway and the moments, and surge gets what
authority is left, so a vehicle at full speed can still steer and hold
depth. If the priority part alone saturates, it is scaled as a whole, so the
wrench keeps its direction; either way ``limited`` tells the control laws to
stop winding up. A fin's limits are given at its reference speed; ``allocate`` takes the speed
through the water and scales them by (u / u_ref)^2 (lift ~ u^2), u at least the fin's floor.
"""

from __future__ import annotations

import numpy as np

from ..vehicle import Thruster, axis_capability, load_frame

__all__ = ["Allocator", "load_frame"]   # load_frame: the frame's loader (autopilot/vehicle.py), for the callers here


_NO_SHARE_N = 1e-9     # N: a thruster whose share of the surge demand is below this has none


class Allocator:
    def __init__(self, thrusters: list[Thruster]):
        self.B = np.array([t.column for t in thrusters]).T             # (6, n)
        self.B_pinv = np.linalg.pinv(self.B)
        self.max_forward_n = np.array([t.max_forward_n for t in thrusters])
        self.max_reverse_n = np.array([t.max_reverse_n for t in thrusters])
        self.count = len(thrusters)
        self.capability = axis_capability(thrusters)                   # per axis X Y Z K M N: a pilot's full stick
        # The per-cycle path works on plain floats: a 6 x n product is cheaper
        # by hand than numpy's call overhead at this size.
        self._rows = [tuple(float(v) for v in row) for row in self.B_pinv]
        self._fwd = [float(v) for v in self.max_forward_n]
        self._rev = [float(v) for v in self.max_reverse_n]
        self._fins = [(i, t.reference_speed_m_s, t.min_speed_m_s) for i, t in enumerate(thrusters) if t.kind == "fin"]
        self._fwd_now, self._rev_now = self._fwd, self._rev         # the limits of the last allocation
        self.has_fins = bool(self._fins)

    def _limits(self, speed_m_s: float) -> tuple[list[float], list[float]]:
        """Forward and reverse limits at this speed through the water (a fin's scale with u^2)."""
        if not self._fins:
            return self._fwd, self._rev
        fwd, rev = list(self._fwd), list(self._rev)
        for i, ref, floor in self._fins:
            scale = (max(abs(speed_m_s), floor) / ref) ** 2
            fwd[i] *= scale
            rev[i] *= scale
        return fwd, rev

    def wrench(self, commands) -> tuple[float, ...]:
        """The body wrench (X Y Z K M N) that normalised ``commands`` stand for (after allocation's scaling)."""
        forces = [c * (fwd if c >= 0.0 else rev) for c, fwd, rev in zip(commands, self._fwd_now, self._rev_now,
                                                                        strict=False)]
        return tuple(float(sum(b * f for b, f in zip(row, forces, strict=False))) for row in self.B)

    def forces(self, wrench) -> list[float]:
        """Thruster forces (N) that produce ``wrench`` (its reachable part) exactly."""
        X, Y, Z, K, M, N = wrench
        return [a * X + b * Y + c * Z + d * K + e * M + f * N for a, b, c, d, e, f in self._rows]

    def allocate(self, wrench, speed_m_s: float = 0.0) -> tuple[list[float], bool]:
        """Normalised commands in [-1, 1] and whether the demand had to be cut; ``speed_m_s`` is the
        surge speed through the water (only fins depend on it)."""
        self._fwd_now, self._rev_now = fwd_all, rev_all = self._limits(speed_m_s)
        X = wrench[0]
        base = self.forces((0.0, *wrench[1:]))
        surge = [row[0] * X for row in self._rows]
        # Largest share alpha of the surge demand that fits beside the rest, per thruster.
        alpha = 1.0
        for b, ds, fwd, rev in zip(base, surge, fwd_all, rev_all, strict=False):
            # A thruster with no share of surge (the pseudo-inverse leaves ~1e-17 N there) does not limit it:
            # else a saturated heave (a dive) would stop the vehicle.
            if ds > _NO_SHARE_N:
                alpha = min(alpha, max(0.0, (fwd - b) / ds))
            elif ds < -_NO_SHARE_N:
                alpha = min(alpha, max(0.0, (-rev - b) / ds))
        forces = [b + alpha * ds for b, ds in zip(base, surge, strict=False)]
        commands = [f / (fwd if f >= 0.0 else rev) for f, fwd, rev in zip(forces, fwd_all, rev_all, strict=False)]
        limited = alpha < 1.0
        for i, _, _ in self._fins:
            # A fin saturates alone (slow, it can give little): scaling the whole wrench by it
            # would take the propeller's thrust, and with it the speed the fin needs.
            if abs(commands[i]) > 1.0:
                commands[i] = 1.0 if commands[i] > 0.0 else -1.0
                limited = True
        worst = max(abs(c) for c in commands)
        if worst > 1.0 + 1e-12:
            commands = [c / worst for c in commands]
            limited = True
        return commands, limited
