"""The pilot's sticks: MANUAL_CONTROL and RC_CHANNELS_OVERRIDE decoded, checked and timed out.

ArduSub's conventions (a joystick through QGroundControl or MAVProxy): MANUAL_CONTROL x forward,
y right, r clockwise yaw on -1000..1000 and z vertical on 0..1000 with 500 neutral (above 500
climbs); RC_CHANNELS_OVERRIDE on ArduSub's channel map, 3 throttle (vertical), 4 yaw, 5 forward,
6 lateral, 1100-1900 us with 1500 neutral. Everything here is in -1..1, +z up.

Out-of-range values are clamped and counted (a stick is never passed on beyond full deflection);
a value MAVLink marks as unused leaves that axis neutral (MANUAL_CONTROL's INT16_MAX) or as it was
(RC override's UINT16_MAX; 0 releases the channel to neutral). Input from a station other than
the one that armed the vehicle is refused and counted by the caller (links/commands.py).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

from ..params import ParamDef

PARAMS = [
    ParamDef("PILOT_GAIN", 0.5, 0.1, 1.0, "",
             "joystick gain: full stick asks this share of an axis's thrust (ArduSub's JS_GAIN_DEFAULT)"),
    ParamDef("PILOT_SPEED_Z", 0.5, 0.05, 3.0, "m/s",
             "climb or descent rate at full vertical stick in the depth-holding modes (ArduSub's PILOT_SPEED_UP/DN)"),
    ParamDef("PILOT_SPEED_XY", 0.5, 0.05, 3.0, "m/s", "POSHOLD: speed of the held position at full stick"),
    ParamDef("PILOT_YAW_RATE", 20.0, 1.0, 180.0, "deg/s", "turn rate at full yaw stick in the heading-holding modes"),
]

_INT16_MAX = 32767
_UINT16_MAX = 65535
_RC_NEUTRAL_US, _RC_HALF_US = 1500.0, 400.0
# ArduSub's RCMAP: the channel (1-based) of each stick.
RC_THROTTLE, RC_YAW, RC_FORWARD, RC_LATERAL = 3, 4, 5, 6


@dataclass(frozen=True)
class Sticks:
    """One pilot input, each axis in -1..1: forward, right, up, clockwise."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    r: float = 0.0
    buttons: int = 0

    @property
    def neutral(self) -> bool:
        return self.x == self.y == self.z == self.r == 0.0


NEUTRAL = Sticks()


def _clamp(value: float, counts: Counter) -> float:
    if value > 1.0 or value < -1.0:
        counts["clamped"] += 1
        return 1.0 if value > 0.0 else -1.0
    return value


def from_manual_control(x: int, y: int, z: int, r: int, buttons: int, counts: Counter) -> Sticks:
    """MANUAL_CONTROL's fields (int16) as sticks; clamped values are counted in ``counts``."""
    def axis(v: int, centre: float, half: float) -> float:
        return 0.0 if v == _INT16_MAX else _clamp((v - centre) / half, counts)
    return Sticks(axis(x, 0.0, 1000.0), axis(y, 0.0, 1000.0), axis(z, 500.0, 500.0), axis(r, 0.0, 1000.0),
                  int(buttons) & 0xFFFF)


def from_rc_override(channels_us, previous: Sticks, counts: Counter) -> Sticks:
    """RC_CHANNELS_OVERRIDE's chan1_raw.. (us) as sticks: UINT16_MAX keeps an axis, 0 releases it."""
    def axis(channel: int, was: float) -> float:
        us = channels_us[channel - 1]
        if us == _UINT16_MAX:
            return was
        if us == 0:
            return 0.0
        return _clamp((us - _RC_NEUTRAL_US) / _RC_HALF_US, counts)
    return replace(previous, x=axis(RC_FORWARD, previous.x), y=axis(RC_LATERAL, previous.y),
                   z=axis(RC_THROTTLE, previous.z), r=axis(RC_YAW, previous.r))


class PilotInput:
    """The latest sticks and when they came (wall clock, as ArduSub times its pilot input)."""

    def __init__(self):
        self.sticks = NEUTRAL
        self.last_s: float | None = None         # last accepted input, None since arming
        self.counts: Counter = Counter()         # accepted, clamped, wrong sender, wrong target

    def accept(self, sticks: Sticks, now_s: float) -> None:
        self.sticks, self.last_s = sticks, now_s
        self.counts["accepted"] += 1

    def refuse(self, reason: str) -> None:
        self.counts[reason] += 1

    def rearm(self) -> None:
        """A new arming: input before it does not count, and no failsafe until the pilot gives some."""
        self.sticks, self.last_s = NEUTRAL, None

    def lost(self, now_s: float, timeout_s: float) -> bool:
        return self.last_s is not None and now_s - self.last_s > timeout_s

    def current(self, now_s: float, timeout_s: float) -> Sticks:
        """The sticks to fly: neutral once the input is older than the timeout."""
        return NEUTRAL if self.last_s is None or self.lost(now_s, timeout_s) else self.sticks
