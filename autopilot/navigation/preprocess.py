"""Per-sensor preprocessing in front of the EKF: outlier rejection and optional low-pass.

Each sensor stream goes through one ``Channel``, which checks every sample in
this order and counts each rejection by reason:

1. ``range``: not finite, or its norm outside the physically possible band
   (an accelerometer reading 30 g, a magnetometer reading 5 gauss).
2. ``frozen``: the raw sample has been bit-identical to the previous one for
   at least ``frozen_s`` seconds. A live sensor always has some noise, so a
   vector that repeats exactly is stuck (a dead I2C bus, a hung driver). The
   channel reports ``frozen`` so health can say so; samples are rejected until
   the value moves again.
3. ``spike``: a component differs from the last accepted value by more than
   ``jump_abs + jump_rate * (t - t_accepted)``: a jump no real motion can make
   in that time (single-sample glitches, bit errors).
   ``step``: when ``relock_n`` consecutive rejected samples agree with each
   other (so the change persists), the channel accepts the new level and
   counts a step: a genuine step (a bias jump, a fast manoeuvre) is handed
   to the EKF, whose innovation gate then judges it.
4. optional first-order low-pass (``lpf_hz`` > 0) on accepted samples. Off by
   default for every sensor: the EKF already weights noise optimally, and a
   low-pass adds lag the measurement models do not know about. It is there
   for vibrating installations (IMU anti-aliasing) and coarse pressure
   sensors.

Pure logic: time comes in as an argument; no clocks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

REASONS = ("range", "frozen", "spike", "step")


@dataclass
class ChannelSpec:
    """Limits of one sensor stream (units those of the samples)."""

    name: str
    norm_min: float = 0.0          # smallest possible vector norm
    norm_max: float = math.inf     # largest possible vector norm
    jump_abs: float = math.inf     # largest plausible change between consecutive samples
    jump_rate: float = 0.0         # plus this much per second since the last accepted sample
    frozen_s: float = 0.0          # bit-identical for this long => stuck (0 disables)
    relock_n: int = 5              # consecutive agreeing rejections => accept as a step
    lpf_hz: float = 0.0            # first-order low-pass cut-off (0 = off)


@dataclass
class Channel:
    """One sensor stream's checks and counters. ``process`` returns the sample to use or None."""

    spec: ChannelSpec
    counts: dict = field(default_factory=lambda: {r: 0 for r in REASONS})
    accepted: int = 0
    frozen: bool = False
    _last_raw: tuple | None = None
    _same_since_s: float = 0.0
    _ref: tuple | None = None          # last accepted raw sample
    _ref_time_s: float = 0.0
    _run: int = 0                      # consecutive spike rejections
    _run_last: tuple | None = None     # last rejected sample of the run
    _run_time_s: float = 0.0
    _lpf: list | None = None
    _lpf_time_s: float = 0.0

    @property
    def rejected(self) -> int:
        return sum(self.counts.values()) - self.counts["step"]

    def reset(self) -> None:
        """Forget history (not the counters)."""
        self._last_raw = self._ref = self._run_last = self._lpf = None
        self._run = 0
        self.frozen = False

    def _exceeds(self, a: tuple, b: tuple, dt_s: float) -> bool:
        lim = self.spec.jump_abs + self.spec.jump_rate * max(dt_s, 0.0)
        for x, y in zip(a, b):
            if abs(x - y) > lim:
                return True
        return False

    def process(self, time_s: float, sample: tuple) -> tuple | None:
        spec = self.spec
        # 1. range
        n2 = 0.0
        for x in sample:
            if not math.isfinite(x):
                self.counts["range"] += 1
                return None
            n2 += x * x
        n = math.sqrt(n2)
        if n < spec.norm_min or n > spec.norm_max:
            self.counts["range"] += 1
            return None
        # 2. frozen (bit-identical raw samples)
        if sample == self._last_raw:
            if spec.frozen_s > 0.0 and time_s - self._same_since_s >= spec.frozen_s:
                self.frozen = True
        else:
            self._last_raw = sample
            self._same_since_s = time_s
            self.frozen = False
        if self.frozen:
            self.counts["frozen"] += 1
            return None
        # 3. spike / step against the last accepted sample
        if self._ref is not None and self._exceeds(sample, self._ref, time_s - self._ref_time_s):
            if self._run and not self._exceeds(sample, self._run_last, time_s - self._run_time_s):
                self._run += 1
            else:
                self._run = 1
            self._run_last, self._run_time_s = sample, time_s
            if self._run < spec.relock_n:
                self.counts["spike"] += 1
                return None
            self.counts["step"] += 1
            self._lpf = None  # a step is not smoothed over
        self._run = 0
        self._ref, self._ref_time_s = sample, time_s
        self.accepted += 1
        # 4. optional low-pass
        if spec.lpf_hz <= 0.0:
            return sample
        if self._lpf is None:
            self._lpf = list(sample)
        else:
            a = 1.0 - math.exp(-2.0 * math.pi * spec.lpf_hz * max(time_s - self._lpf_time_s, 0.0))
            lp = self._lpf
            for i, x in enumerate(sample):
                lp[i] += a * (x - lp[i])
        self._lpf_time_s = time_s
        return tuple(self._lpf)

    def report(self) -> dict[str, int]:
        return {"accepted": self.accepted, **self.counts}


class Preprocessor:
    """The channels of the navigation sensors, by name: gyro, accel, mag, pressure, dvl, gps."""

    def __init__(self, specs: list[ChannelSpec]):
        self.channels = {s.name: Channel(s) for s in specs}

    def __getitem__(self, name: str) -> Channel:
        return self.channels[name]

    def process(self, name: str, time_s: float, sample: tuple) -> tuple | None:
        return self.channels[name].process(time_s, sample)

    def report(self) -> dict[str, dict[str, int]]:
        return {n: c.report() for n, c in self.channels.items()}
