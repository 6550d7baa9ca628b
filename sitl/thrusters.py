"""Actuators: normalised command in [-1, 1] -> thrust (N, or N m) -> body wrench.

Per actuator, in the order a real thruster chain applies them (each stage
set in the vehicle YAML, docs/PLANT.md):

1. transport delay: the command takes ``delay_s`` to reach the thruster
   (a ring buffer of whole physics steps);
2. backlash-like hysteresis, optional (seed 003 eq. 3), on the normalised
   command, integrated exactly for a command that moves linearly over a step;
3. dead zone: |command| < ``dead_zone`` gives nothing, above it the command
   is rescaled so that +/-1 still means full thrust;
4. first-order rotor lag on the normalised rotor speed n, integrated exactly
   over each physics step (time constant ``time_constant_s``);
5. thrust curve: ``linear`` T = n T_max, ``quadratic`` T = n|n| T_max (the
   propeller law T = k n|n| with k = T_max / n_max^2), or a ``table`` of
   (n, T) rows interpolated linearly; T_max is ``max_forward_n`` for n > 0
   and ``max_reverse_n`` for n < 0 (asymmetric saturation);
6. efficiency: the YAML's value times the run-time fault factor (0 = lost).

A fin (``kind: fin``) instead turns the command into a deflection (servo lag ``time_constant_s``,
rate limit ``max_rate_rad_s``, at most ``max_deflection_rad``) and lifts along its direction in
proportion to its angle of attack, the deflection less the flow's angle at the fin:
L = k |u_r| (delta u_r - v_l), v_l the water's velocity relative to the fin along the lift
direction ((v_r + omega x r_fin) . d), with induced drag k delta^2 u_r^2 against the flow. The
v_l term is the fins' weathercock stability, which a torpedo hull needs (its Munk moment turns it
away from the flow). ``ThrusterBank.step`` takes the body velocity through the water and rates.

Plain Python floats: for six thrusters numpy's per-call overhead costs far more
than the arithmetic (figures: docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import math

from .vehicle import Thruster, VehicleModel


class _Actuator:
    __slots__ = ("spec", "delay_steps", "buffer", "head", "hyst_in", "hyst_out", "alpha", "n",
                 "fwd", "rev", "dz", "curve", "table_x", "table_y", "efficiency", "fault_efficiency",
                 "thrust", "col", "fin", "deflection_rad", "rate_step_rad", "drag")

    def __init__(self, spec: Thruster, dt_s: float):
        self.spec = spec
        self.delay_steps = int(round(spec.delay_s / dt_s))
        self.buffer = [0.0] * self.delay_steps
        self.head = 0
        self.hyst_in = 0.0
        self.hyst_out = 0.0
        self.alpha = 1.0 if spec.time_constant_s <= 0 else 1.0 - math.exp(-dt_s / spec.time_constant_s)
        self.n = 0.0
        self.fwd = spec.max_forward_n
        self.rev = spec.max_reverse_n
        self.dz = spec.dead_zone
        self.curve = spec.curve
        self.table_x = [a for a, _ in spec.table]
        self.table_y = [b for _, b in spec.table]
        self.efficiency = spec.efficiency
        self.fault_efficiency = 1.0
        self.thrust = 0.0
        self.col = tuple(float(c) for c in spec.wrench_column())
        self.fin = spec.kind == "fin"
        self.deflection_rad = 0.0
        self.rate_step_rad = spec.max_rate_rad_s * dt_s
        self.drag = 0.0                    # a fin's induced drag this step, N along -flow

    def fin_step(self, c: float, flow) -> float:
        """A fin: deflection after the servo's lag and rate limit, then lift (N) in this flow
        (u_r, v_r, w_r, p, q, r: the body's velocity through the water and its rates)."""
        spec = self.spec
        move = self.alpha * (c * spec.max_deflection_rad - self.deflection_rad)
        step = self.rate_step_rad
        self.deflection_rad += step if move > step else -step if move < -step else move
        k = spec.lift_n_s2_m2_rad * self.efficiency * self.fault_efficiency
        u, v, w, p, q, r = flow
        rx, ry, rz = spec.position_m
        dx, dy, dz = spec.direction
        lateral = ((v + r * rx - p * rz) * dy + (w + p * ry - q * rx) * dz    # (v_r + omega x r_fin) . d
                   + (u + q * rz - r * ry) * dx)
        d = self.deflection_rad
        self.drag = k * d * d * u * u * (1.0 if u >= 0.0 else -1.0)
        self.thrust = k * abs(u) * (d * u - lateral)
        return self.thrust

    def _table(self, n: float) -> float:
        xs, ys = self.table_x, self.table_y
        if n <= xs[0]:
            return ys[0]
        if n >= xs[-1]:
            return ys[-1]
        lo, hi = 0, len(xs) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if xs[mid] <= n:
                lo = mid
            else:
                hi = mid
        t = (n - xs[lo]) / (xs[hi] - xs[lo])
        return ys[lo] + t * (ys[hi] - ys[lo])

    def step(self, c: float) -> float:
        if self.delay_steps:
            buf = self.buffer
            out = buf[self.head]
            buf[self.head] = c
            self.head = (self.head + 1) % self.delay_steps
            c = out
        h = self.spec.hysteresis
        if h is not None:
            c = self._hysteresis(h, c)
        a = c if c >= 0.0 else -c
        if a <= self.dz:
            c = 0.0
        elif self.dz:
            c = (a - self.dz) / (1.0 - self.dz) * (1.0 if c > 0 else -1.0)
        self.n += self.alpha * (c - self.n)
        n = self.n
        if self.curve == "linear":
            t = n * (self.fwd if n >= 0.0 else self.rev)
        elif self.curve == "quadratic":
            t = n * abs(n) * (self.fwd if n >= 0.0 else self.rev)
        else:
            t = self._table(n)
        t *= self.efficiency * self.fault_efficiency
        self.thrust = t
        return t

    def _hysteresis(self, h, v1: float) -> float:
        """Seed 003 eq. 3 over one step, v moving linearly from v0 to v1: along v,
        dw/dv = Lambda s (c v - w) + B1 with s = sgn(dv), whose exact solution is
        w(v1) = c v1 + s (B1 - c)/Lambda + (w0 - c v0 - s (B1 - c)/Lambda) exp(-Lambda |dv|)."""
        v0, w0 = self.hyst_in, self.hyst_out
        dv = v1 - v0
        if dv == 0.0:
            return w0
        s = 1.0 if dv > 0 else -1.0
        k = s * (h.b1 - h.c) / h.lam
        w1 = h.c * v1 + k + (w0 - h.c * v0 - k) * math.exp(-h.lam * abs(dv))
        self.hyst_in, self.hyst_out = v1, w1
        return w1


_STILL = (0.0,) * 6


class ThrusterBank:
    """All actuators of a vehicle. ``step(commands)`` -> wrench [X Y Z K M N] to hold over the step."""

    def __init__(self, vehicle: VehicleModel, dt_s: float = 0.01):
        self.dt_s = dt_s
        self.actuators = [_Actuator(t, dt_s) for t in vehicle.thrusters]
        self.count = len(self.actuators)
        self.names = [t.name for t in vehicle.thrusters]
        self.fins = any(a.fin for a in self.actuators)

    @property
    def thrust_n(self) -> list[float]:
        return [a.thrust for a in self.actuators]

    def set_fault_efficiency(self, index: int, factor: float) -> None:
        """Run-time efficiency factor of one actuator (1 healthy, 0 lost)."""
        self.actuators[index].fault_efficiency = float(factor)

    def step(self, commands, dt_s: float | None = None, flow=_STILL) -> list[float]:
        """Advance every actuator by one physics step (dt fixed at construction); ``flow`` is the body's
        velocity through the water and its rates (u_r, v_r, w_r, p, q, r), what a fin's lift needs."""
        if dt_s is not None and abs(dt_s - self.dt_s) > 1e-12:
            raise ValueError(f"ThrusterBank built for dt {self.dt_s} s, stepped with {dt_s} s")
        X = Y = Z = K = M = N = 0.0
        n_cmd = len(commands)
        for i, act in enumerate(self.actuators):
            c = float(commands[i]) if i < n_cmd else 0.0
            if not (c == c):                       # NaN -> 0
                c = 0.0
            c = 1.0 if c > 1.0 else -1.0 if c < -1.0 else c
            if act.fin:
                t = act.fin_step(c, flow)
                X -= act.drag
            else:
                t = act.step(c)
            if t:
                c0, c1, c2, c3, c4, c5 = act.col
                X += t * c0; Y += t * c1; Z += t * c2; K += t * c3; M += t * c4; N += t * c5
        return [X, Y, Z, K, M, N]
