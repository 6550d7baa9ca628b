"""Thrust allocation: a body wrench demand -> one normalised command per thruster.

The frame's thrust matrix B (6 x n: thruster forces in N -> [X Y Z K M N])
comes from the vehicle description's ``thrusters`` section (params/frames/) (the frame definition,
like ArduSub's motor matrix). The minimum-norm solution f = B^+ tau is exact
for every wrench the frame can produce; the axes it cannot produce (roll on
a frame with every thruster in one plane) are zeroed. Surge has the lowest
priority (as in ArduSub's motor mixing, attitude before throttle): the
thrusters first make heave, sway and the moments, and surge gets what
authority is left, so a vehicle at full speed can still steer and hold
depth. If the priority part alone saturates, it is scaled as a whole, so the
wrench keeps its direction; either way ``limited`` tells the control laws to
stop winding up.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml


@dataclass(frozen=True)
class ThrusterGeometry:
    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]
    max_forward_n: float
    max_reverse_n: float
    kind: str = "force"          # "moment": a pure moment about ``direction`` (seed 002's tau_q, tau_r)


def load_frame(path: Path) -> list[ThrusterGeometry]:
    """The ``thrusters`` section of the autopilot's vehicle description (params/frames/NAME.yaml)."""
    doc = yaml.safe_load(Path(path).read_text())
    out = []
    for i, t in enumerate(doc.get("thrusters", [])):
        try:
            kind = str(t.get("kind", "force"))
            if kind not in ("force", "moment"):
                raise ValueError(f"kind {kind!r} is neither force nor moment")
            out.append(ThrusterGeometry(str(t["name"]), tuple(map(float, t.get("position_m", (0, 0, 0)))),
                                        tuple(map(float, t["direction"])),
                                        float(t["max_forward_n"]), float(t["max_reverse_n"]), kind))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: thruster {i}: {exc}") from None
    if not out:
        raise ValueError(f"{path}: no thrusters")
    return out


_NO_SHARE_N = 1e-9     # N: a thruster whose share of the surge demand is below this has none


class Allocator:
    def __init__(self, thrusters: list[ThrusterGeometry]):
        cols = []
        for t in thrusters:
            d = np.array(t.direction) / np.linalg.norm(t.direction)
            if t.kind == "moment":
                cols.append(np.concatenate([np.zeros(3), d]))
            else:
                cols.append(np.concatenate([d, np.cross(t.position_m, d)]))
        self.B = np.array(cols).T                                    # (6, n)
        self.B_pinv = np.linalg.pinv(self.B)
        self.max_forward_n = np.array([t.max_forward_n for t in thrusters])
        self.max_reverse_n = np.array([t.max_reverse_n for t in thrusters])
        self.count = len(thrusters)
        # The per-cycle path works on plain floats: a 6 x n product is cheaper
        # by hand than numpy's call overhead at this size.
        self._rows = [tuple(float(v) for v in row) for row in self.B_pinv]
        self._fwd = [float(v) for v in self.max_forward_n]
        self._rev = [float(v) for v in self.max_reverse_n]

    def forces(self, wrench) -> list[float]:
        """Thruster forces (N) that produce ``wrench`` (its reachable part) exactly."""
        X, Y, Z, K, M, N = wrench
        return [a * X + b * Y + c * Z + d * K + e * M + f * N for a, b, c, d, e, f in self._rows]

    def allocate(self, wrench) -> tuple[list[float], bool]:
        """Normalised commands in [-1, 1] and whether the demand had to be cut."""
        X = wrench[0]
        base = self.forces((0.0, *wrench[1:]))
        surge = [row[0] * X for row in self._rows]
        # Largest share alpha of the surge demand that fits beside the rest, per thruster.
        alpha = 1.0
        for b, ds, fwd, rev in zip(base, surge, self._fwd, self._rev):
            # A thruster with no share of surge (the pseudo-inverse leaves ~1e-17 N there) does not limit it:
            # else a saturated heave (a dive) would stop the vehicle.
            if ds > _NO_SHARE_N:
                alpha = min(alpha, max(0.0, (fwd - b) / ds))
            elif ds < -_NO_SHARE_N:
                alpha = min(alpha, max(0.0, (-rev - b) / ds))
        forces = [b + alpha * ds for b, ds in zip(base, surge)]
        commands = [f / (fwd if f >= 0.0 else rev) for f, fwd, rev in zip(forces, self._fwd, self._rev)]
        worst = max(abs(c) for c in commands)
        limited = alpha < 1.0
        if worst > 1.0 + 1e-12:
            commands = [c / worst for c in commands]
            limited = True
        return commands, limited
