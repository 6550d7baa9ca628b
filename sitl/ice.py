"""Under the ice: a canopy with pressure ridges and open water, the upward sonar, the homing transponder.

The canopy (``IceCanopy``, ``--ice FILE`` or a shipped name) gives the ice draft over every point
of the local NED frame: a level draft, pressure ridges whose keels reach their own depth, and open
water (a launch hole, a lead) where there is no ice at all. A ridge is a straight keel line with a
triangular cross-section: ``keel_m`` deep on the line, down to the level ice ``width_m / 2`` either
side (its ends are rounded the same way). File format, one statement a line (``#`` starts a
comment; the reader is sitl/linefile.py's, as for the bathymetry grid)::

    draft_m 1.5                     # level ice draft, m below the surface (> 0)
    hole 0 0 15                     # open water: a circle, centre north east (m), radius (m)
    lead -40 300 40 300 20          # open water: a strip from (n1 e1) to (n2 e2), width (m)
    ridge 80 -60 80 60 7 20         # a keel from (n1 e1) to (n2 e2), keel draft (m), width (m)
    transponder 0 0 2               # the homing transponder: north east depth (m); at most one

At least one opening (nothing would surface otherwise); a keel is deeper than the level ice. A line
that is not one of these is refused naming its line.

Truth (sitl/server.py, monitor link only): the vehicle touches the ice when its top (CG depth minus
half the hull height) is above the draft over it; each onset is one contact.

``UpwardSonar``: a single vertical beam from the top of the hull to whatever is above, the ice's
underside or, in open water, the sea surface (as ice-profiling sonars see both); the slant range
along the body's up axis over a locally flat underside, Gaussian noise, a band outside which there
is no return. ``HomingTransponder``: range and bearing between the transponder and the vehicle as a
USBL gives them: a fix every ``period_s``, arriving after the two-way acoustic travel time, Gaussian
noise on the slant range, the true bearing and the elevation. Figures in docs/PLANT.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from .files import ICE_DIR
from .linefile import numbers, statements
from .noise import NormalStream

SOUND_SPEED_M_S = 1450.0          # cold Arctic water (~ -1.5 degC, 34 PSU; UNESCO: ~1440-1450)


class IceError(ValueError):
    """An ice file that cannot be used; the message names the file and line."""


def _segment_distance(n: float, e: float, n1: float, e1: float, n2: float, e2: float) -> float:
    dn, de = n2 - n1, e2 - e1
    length2 = dn * dn + de * de
    s = 0.0 if length2 == 0.0 else min(max(((n - n1) * dn + (e - e1) * de) / length2, 0.0), 1.0)
    return math.hypot(n - (n1 + s * dn), e - (e1 + s * de))


@dataclass(frozen=True)
class Ridge:
    n1: float
    e1: float
    n2: float
    e2: float
    keel_m: float
    width_m: float

    def draft_m(self, n: float, e: float) -> float:
        """The keel's draft here (0 beyond its flanks)."""
        d = _segment_distance(n, e, self.n1, self.e1, self.n2, self.e2)
        return self.keel_m * max(0.0, 1.0 - 2.0 * d / self.width_m)


@dataclass(frozen=True)
class Opening:
    """Open water: a circle (n1 e1 centre, width_m the diameter, n2 e2 = n1 e1) or a strip."""

    n1: float
    e1: float
    n2: float
    e2: float
    width_m: float

    def contains(self, n: float, e: float) -> bool:
        return _segment_distance(n, e, self.n1, self.e1, self.n2, self.e2) <= 0.5 * self.width_m


@dataclass(frozen=True)
class Transponder:
    north_m: float
    east_m: float
    depth_m: float


@dataclass
class IceCanopy:
    level_draft_m: float = 1.0
    ridges: list = field(default_factory=list)
    openings: list = field(default_factory=list)
    transponder: Transponder | None = None

    def open_water(self, n: float, e: float) -> bool:
        return any(o.contains(n, e) for o in self.openings)

    def draft_m(self, n: float, e: float) -> float:
        """The ice's draft over (n, e): 0 in open water."""
        if self.open_water(n, e):
            return 0.0
        return max(self.level_draft_m, *(r.draft_m(n, e) for r in self.ridges)) if self.ridges else self.level_draft_m


def resolve_ice_path(name_or_path: str | Path) -> Path:
    """A path that exists, or a shipped canopy's name (``transect`` -> params/ice/transect.ice)."""
    p = Path(name_or_path)
    if p.exists() or p.parent != Path(".") or p.suffix:
        return p
    return ICE_DIR / f"{p.name}.ice"


def load_ice(name_or_path: str | Path) -> IceCanopy:
    """Read an ice file (format in the module docstring); a bad line is named."""
    path = resolve_ice_path(name_or_path)
    canopy = IceCanopy()
    counts = {"draft_m": 1, "hole": 3, "lead": 5, "ridge": 6, "transponder": 3}
    for where, words in statements(path, IceError, "ice"):
        kind = words[0]
        if kind not in counts:
            raise IceError(f"{where}: unknown statement {kind!r} (expected one of {', '.join(counts)})")
        if len(words) != counts[kind] + 1:
            raise IceError(f"{where}: {kind} takes {counts[kind]} numbers")
        v = numbers(words[1:], where, IceError)
        if kind == "draft_m":
            if not v[0] > 0:
                raise IceError(f"{where}: draft_m must be > 0 (metres below the surface)")
            canopy.level_draft_m = v[0]
        elif kind == "hole":
            if not v[2] > 0:
                raise IceError(f"{where}: a hole's radius must be > 0")
            canopy.openings.append(Opening(v[0], v[1], v[0], v[1], 2.0 * v[2]))
        elif kind == "lead":
            if not v[4] > 0:
                raise IceError(f"{where}: a lead's width must be > 0")
            canopy.openings.append(Opening(*v))
        elif kind == "ridge":
            if not (v[4] > 0 and v[5] > 0):
                raise IceError(f"{where}: a ridge's keel draft and width must be > 0")
            canopy.ridges.append(Ridge(*v))
        else:
            if canopy.transponder is not None:
                raise IceError(f"{where}: only one transponder")
            if v[2] < 0:
                raise IceError(f"{where}: the transponder's depth must be >= 0")
            canopy.transponder = Transponder(*v)
    if not canopy.openings:
        raise IceError(f"{path}: needs open water (a hole or a lead line)")
    for r in canopy.ridges:
        if r.keel_m <= canopy.level_draft_m:
            raise IceError(f"{path}: a ridge keel of {r.keel_m:g} m is not below the level ice "
                           f"({canopy.level_draft_m:g} m)")
    return canopy


def _cos_tilt(x) -> float:
    """The cosine of the body's up axis with the earth's (R_22 of the body -> NED rotation): 1 when level."""
    qx, qy = x[4], x[5]
    return 1.0 - 2.0 * (qx * qx + qy * qy)


class UpwardSonar:
    """An upward-looking echo sounder on top of the hull (``top_m`` above the CG)."""

    def __init__(self, seed, top_m: float, rate_hz: float = 5.0, noise_m: float = 0.05,
                 min_range_m: float = 0.3, max_range_m: float = 100.0):
        if not (rate_hz > 0 and noise_m >= 0 and 0 <= min_range_m < max_range_m):
            raise ValueError("ice sonar: rate > 0, noise >= 0 and 0 <= min range < max range")
        self.noise = NormalStream(seed)
        self.top_m, self.period_s = float(top_m), 1.0 / rate_hz
        self.noise_m, self.min_range_m, self.max_range_m = float(noise_m), float(min_range_m), float(max_range_m)
        self._next_s = 0.0
        self.dropout = False

    def sample(self, t_s: float, x, canopy: IceCanopy) -> float | None:
        """The range (m) when a ping is due: nan for no return, ``min_range_m`` when closer; else None."""
        if t_s + 1e-9 < self._next_s:
            return None
        self._next_s += self.period_s * max(1, math.floor((t_s + 1e-9 - self._next_s) / self.period_s) + 1)
        if self.dropout:
            return None
        cos_up = _cos_tilt(x)                           # 1 when level, looking straight up
        vertical = (x[2] - self.top_m) - canopy.draft_m(x[0], x[1])
        if cos_up < 0.1 or vertical <= 0.0:
            return self.min_range_m if vertical <= 0.0 else math.nan
        s = vertical / cos_up + self.noise_m * self.noise.next()
        if s > self.max_range_m:
            return math.nan
        return max(s, self.min_range_m)


@dataclass(frozen=True)
class TransponderFix:
    time_s: float                 # when the fix was taken (its latency is the acoustic travel)
    range_m: float                # slant range
    bearing_rad: float            # true bearing from the vehicle to the transponder
    elevation_rad: float          # the transponder's angle above the vehicle's horizontal


class HomingTransponder:
    """Range and bearing to the transponder, a fix every ``period_s`` delivered after the two-way travel time."""

    def __init__(self, seed, period_s: float = 2.0, range_sd_m: float = 0.3, bearing_sd_deg: float = 0.5,
                 max_range_m: float = 2000.0, turnaround_s: float = 0.1):
        if not (period_s > 0 and range_sd_m >= 0 and bearing_sd_deg >= 0 and max_range_m > 0):
            raise ValueError("transponder: period > 0, noise >= 0, max range > 0")
        self.noise = NormalStream(seed)
        self.period_s, self.range_sd_m = float(period_s), float(range_sd_m)
        self.bearing_sd_rad, self.max_range_m = math.radians(bearing_sd_deg), float(max_range_m)
        self.turnaround_s = float(turnaround_s)
        self._next_s = 0.0
        self._pending: list[tuple[float, TransponderFix]] = []
        self.dropout = False

    def step(self, t_s: float, x, tp: Transponder) -> TransponderFix | None:
        """Take a fix if one is due; return the newest fix delivered by ``t_s`` (or None)."""
        if t_s + 1e-9 >= self._next_s:
            self._next_s += self.period_s * max(1, math.floor((t_s + 1e-9 - self._next_s) / self.period_s) + 1)
            dn, de, dd = tp.north_m - x[0], tp.east_m - x[1], tp.depth_m - x[2]
            slant = math.sqrt(dn * dn + de * de + dd * dd)
            if not self.dropout and slant <= self.max_range_m:
                z = self.noise.take(3)
                fix = TransponderFix(t_s, slant + self.range_sd_m * z[0],
                                     math.atan2(de, dn) + self.bearing_sd_rad * z[1],
                                     math.atan2(-dd, math.hypot(dn, de)) + self.bearing_sd_rad * z[2])
                self._pending.append((t_s + 2.0 * slant / SOUND_SPEED_M_S + self.turnaround_s, fix))
        out = None
        while self._pending and self._pending[0][0] <= t_s + 1e-9:
            out = self._pending.pop(0)[1]
        return out


class UnderIce:
    """sitl's under-ice instruments and truth for one canopy: the sonar and the transponder on the sim link,
    the contacts and the ice over the vehicle on the monitor (sitl/server.py calls it once a frame)."""

    def __init__(self, canopy: IceCanopy, top_m: float, seed: int):
        self.canopy, self.top_m = canopy, float(top_m)
        # Their own noise streams, apart from the sensor suite's (sitl/noise.py)
        sonar_seed, tp_seed = np.random.SeedSequence([int(seed), 0x1CE]).spawn(2)
        self.sonar = UpwardSonar(sonar_seed, self.top_m)
        self.transponder = HomingTransponder(tp_seed) if canopy.transponder is not None else None
        self.contacts, self._in_contact = 0, False
        self.min_clearance_m = math.inf

    def clearance_m(self, x) -> float:
        """The true gap from the hull's top to the ice over it (inf in open water)."""
        draft = self.canopy.draft_m(x[0], x[1])
        return math.inf if draft <= 0.0 else (x[2] - self.top_m) - draft

    def check(self, t_s: float, x) -> str | None:
        """Count each touch of the ice on truth (the top above the draft); the text to say at its onset."""
        clearance = self.clearance_m(x)
        self.min_clearance_m = min(self.min_clearance_m, clearance)
        touching, was = clearance < 0.0, self._in_contact
        self._in_contact = touching
        if touching and not was:
            self.contacts += 1
            return f"Ice contact {self.contacts} at {t_s:.1f} s n {x[0]:.0f} e {x[1]:.0f}"
        return None

    def messages(self, time_us: int, x, encode) -> bytes:
        """This frame's upward range (DISTANCE_SENSOR, orientation up) and transponder fix (LANDING_TARGET),
        encoded by ``encode(name, *fields)`` (the sim link's codec)."""
        t = time_us / 1e6
        parts = []
        s = self.sonar
        r = s.sample(t, x, self.canopy)
        if r is not None:
            cm = 65535 if not math.isfinite(r) else int(min(r * 100, 65534))     # UINT16_MAX: no return
            parts.append(encode("DISTANCE_SENSOR", time_us // 1000, int(s.min_range_m * 100),
                                int(s.max_range_m * 100), cm, mavlink.MAV_DISTANCE_SENSOR_ULTRASOUND, 1,
                                mavlink.MAV_SENSOR_ROTATION_PITCH_90, 255))
        fix = self.transponder.step(t, x, self.canopy.transponder) if self.transponder is not None else None
        if fix is not None:
            # LANDING_TARGET: the target the vehicle homes on, as angles and a distance; frame LOCAL_NED says the
            # angles are in earth axes (angle_x the true bearing to it, angle_y its elevation), the stamp is when
            # the fix was taken; the sizes carry no figure (nan).
            nan = float("nan")
            parts.append(encode("LANDING_TARGET", int(round(fix.time_s * 1e6)), 0, mavlink.MAV_FRAME_LOCAL_NED,
                                fix.bearing_rad, fix.elevation_rad, fix.range_m, nan, nan, 0.0, 0.0, 0.0,
                                [1.0, 0.0, 0.0, 0.0], mavlink.LANDING_TARGET_TYPE_RADIO_BEACON, 0))
        return b"".join(parts)

    def truth(self, x) -> tuple:
        """(name, value) for the monitor: the ice over the vehicle (0: open water), its top's clearance
        (inf in open water), the contacts so far."""
        return ((b"SIM_ICE_DR", self.canopy.draft_m(x[0], x[1])), (b"SIM_ICE_CL", self.clearance_m(x)),
                (b"SIM_ICE_N", float(self.contacts)))

    def figures(self) -> dict:
        return {"ice_contacts": self.contacts, "ice_min_clearance_m": min(self.min_clearance_m, 1e9)}
