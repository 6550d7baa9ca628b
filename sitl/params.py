"""sitl's own run-time parameters (SIM_*), as ArduPilot's SITL has: faults,
noise and currents, readable and settable over MAVLink on the monitor link.

sitl may not import autopilot/, so this is its own small table: name (<= 16
characters, MAVLink's param_id), default, range, units, description. A set
outside the range is refused and the value left as it was. ``SimParams``
holds the values and calls ``on_change(name, old, new, source)`` after every
accepted change; sitl.server applies them to the sensors, thrusters and sea.
A fault schedule (``--faults FILE``) is a list of such changes at given
simulated times (``load_fault_schedule``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

NAME_MAX = 16
MAX_THRUSTERS = 8

# Sensor prefixes: accelerometer, gyro, compass (magnetometer), pressure, DVL, GPS.
SENSOR_PREFIX = {"ACC": "accel", "GYR": "gyro", "MAG": "compass", "BARO": "pressure", "DVL": "dvl", "GPS": "gps"}
SENSOR_UNITS = {"ACC": "m/s^2", "GYR": "rad/s", "MAG": "gauss", "BARO": "hPa", "DVL": "m/s", "GPS": "m"}
AXES = {"ACC": "XYZ", "GYR": "XYZ", "MAG": "XYZ", "BARO": "", "DVL": "XYZ", "GPS": "NED"}


class SimParamError(ValueError):
    """A SIM_* name, value or fault file that cannot be accepted."""


@dataclass(frozen=True)
class SimParamDef:
    name: str
    default: float
    min: float
    max: float
    units: str = ""
    description: str = ""
    is_int: bool = False

    def __post_init__(self) -> None:
        if not self.name or len(self.name) > NAME_MAX:
            raise SimParamError(f"parameter name {self.name!r} must be 1-{NAME_MAX} characters")
        if not self.min <= self.default <= self.max:
            raise SimParamError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def check(self, value) -> float:
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise SimParamError(f"{self.name}: {value!r} is not a number") from None
        if not math.isfinite(value):
            raise SimParamError(f"{self.name}: {value} is not finite")
        if self.is_int:
            value = float(round(value))
        if not self.min <= value <= self.max:
            raise SimParamError(f"{self.name}: {value:g} outside [{self.min:g}, {self.max:g}] {self.units}".rstrip())
        return value


def _sensor_params() -> list[SimParamDef]:
    out = []
    for p, units in SENSOR_UNITS.items():
        out.append(SimParamDef(f"SIM_{p}_DROP", 0, 0, 1, "", f"{SENSOR_PREFIX[p]}: 1 = dropout (no new samples)", True))
        out.append(SimParamDef(f"SIM_{p}_STUCK", 0, 0, 1, "", f"{SENSOR_PREFIX[p]}: 1 = stuck at its last output",
                               True))
        out.append(SimParamDef(f"SIM_{p}_NOISE", 1.0, 0.0, 100.0, "", f"{SENSOR_PREFIX[p]}: noise scale factor"))
        if p == "BARO":
            out.append(SimParamDef("SIM_BARO_BIAS", 0.0, -1000.0, 1000.0, units, "pressure: bias step"))
        else:
            big = {"ACC": 50.0, "GYR": 5.0, "MAG": 2.0, "DVL": 5.0, "GPS": 1000.0}[p]
            for a in AXES[p]:
                out.append(SimParamDef(f"SIM_{p}_BIAS{a}", 0.0, -big, big, units,
                                       f"{SENSOR_PREFIX[p]}: bias step, axis {a}"))
    return out


def _thruster_params() -> list[SimParamDef]:
    return [SimParamDef(f"SIM_THR{i}_EFF", 1.0, 0.0, 1.0, "",
                        f"thruster {i} efficiency factor (1 healthy, 0 lost)") for i in range(1, MAX_THRUSTERS + 1)]


PARAMS: list[SimParamDef] = [
    *_sensor_params(),
    *_thruster_params(),
    SimParamDef("SIM_CUR_N", 0.0, -10.0, 10.0, "m/s", "current, north component (earth frame)"),
    SimParamDef("SIM_CUR_E", 0.0, -10.0, 10.0, "m/s", "current, east component"),
    SimParamDef("SIM_CUR_D", 0.0, -10.0, 10.0, "m/s", "current, down component"),
    SimParamDef("SIM_CUR_STEP_T", -1.0, -1.0, 1e6, "s", "time of the current step (-1 = none)"),
    SimParamDef("SIM_CUR_STP_N", 0.0, -10.0, 10.0, "m/s", "current after the step, north"),
    SimParamDef("SIM_CUR_STP_E", 0.0, -10.0, 10.0, "m/s", "current after the step, east"),
    SimParamDef("SIM_CUR_STP_D", 0.0, -10.0, 10.0, "m/s", "current after the step, down"),
    SimParamDef("SIM_CUR_GM_SPD", 0.0, 0.0, 5.0, "m/s", "Gauss-Markov current speed std (0 = off)"),
    SimParamDef("SIM_CUR_GM_DIR", 0.0, 0.0, 180.0, "deg", "Gauss-Markov current direction std (0 = off)"),
    SimParamDef("SIM_CUR_GM_TAU", 300.0, 1.0, 1e5, "s", "Gauss-Markov correlation time"),
    # Turbulence (seconds scale): first-order Gauss-Markov per NED axis; values in docs/PLANT.md.
    SimParamDef("SIM_CUR_TB_H", 0.0, 0.0, 2.0, "m/s", "turbulence std, north and east each (0 = off)"),
    SimParamDef("SIM_CUR_TB_V", 0.0, 0.0, 1.0, "m/s", "turbulence std, down (0 = off)"),
    SimParamDef("SIM_CUR_TB_TAU", 5.0, 0.1, 600.0, "s", "turbulence correlation time"),
    SimParamDef("SIM_FLOOR_M", 60.0, 0.5, 12000.0, "m", "seafloor mean depth (a grid's mean when one is loaded)"),
    # The default bottom's shape (sitl/bathymetry.py SlopedBottom); with a --bathymetry grid they do nothing.
    SimParamDef("SIM_FLOOR_SLP", 1.0, 0.0, 100.0, "%", "seafloor slope (down toward SIM_FLOOR_SDIR)"),
    SimParamDef("SIM_FLOOR_SDIR", 45.0, 0.0, 360.0, "deg", "direction the seafloor slopes down toward"),
    SimParamDef("SIM_FLOOR_RIP_A", 0.5, 0.0, 50.0, "m", "seafloor ripple amplitude"),
    SimParamDef("SIM_FLOOR_RIP_L", 40.0, 1.0, 10000.0, "m", "seafloor ripple wavelength"),
    SimParamDef("SIM_FLOOR_RDIR", 0.0, 0.0, 360.0, "deg", "direction the seafloor ripples vary along"),
    # seed 001 section 7.2's "pull rope" disturbance: an external yaw moment on the body.
    SimParamDef("SIM_EXT_MZ_NM", 0.0, -1000.0, 1000.0, "N m", "external yaw moment on the body (e.g. a pull rope)"),
]


FLOOR_SHAPE = ("SIM_FLOOR_SLP", "SIM_FLOOR_SDIR", "SIM_FLOOR_RIP_A", "SIM_FLOOR_RIP_L", "SIM_FLOOR_RDIR")


def param_defs(grid_bottom: bool = False) -> list[SimParamDef]:
    """The table for a run: with a --bathymetry grid the default bottom's shape parameters do not
    apply, so they are not offered (a set of one is refused as unknown, not ignored)."""
    return [d for d in PARAMS if not (grid_bottom and d.name in FLOOR_SHAPE)]


class SimParams:
    """Values of ``defs`` in declaration order (the MAVLink index)."""

    def __init__(self, defs: list[SimParamDef] = PARAMS, on_change=None):
        self.defs = list(defs)
        self._by_name = {d.name: d for d in self.defs}
        if len(self._by_name) != len(self.defs):
            raise SimParamError("duplicate SIM_* parameter names")
        self.values = {d.name: float(d.default) for d in self.defs}
        self.on_change = on_change

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __len__(self) -> int:
        return len(self.defs)

    def index(self, name: str) -> int:
        return self.defs.index(self._by_name[name])

    def name_at(self, index: int) -> str:
        return self.defs[index].name

    def get(self, name: str) -> float:
        return self.values[name]

    def definition(self, name: str) -> SimParamDef:
        try:
            return self._by_name[name]
        except KeyError:
            raise SimParamError(f"unknown parameter {name!r}") from None

    def set(self, name: str, value, source: str = "") -> float:
        """Range-check and store; return the new value; raise SimParamError and keep the old one."""
        value = self.definition(name).check(value)
        old = self.values[name]
        self.values[name] = value
        if self.on_change is not None and value != old:
            self.on_change(name, old, value, source)
        return value


@dataclass(frozen=True)
class FaultEvent:
    time_s: float
    param: str
    value: float


def load_fault_schedule(path: str | Path, params: SimParams | None = None) -> list[FaultEvent]:
    """A scenario file: a YAML list (or ``faults:`` list) of {time_s, param, value}, sorted by time.
    Every entry is checked against the SIM_* table; a bad one raises naming its position."""
    params = params or SimParams()
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SimParamError(f"cannot read fault file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise SimParamError(f"{path}: {exc}") from None
    if isinstance(doc, dict):
        doc = doc.get("faults")
    if not isinstance(doc, list):
        raise SimParamError(f"{path}: expected a list of {{time_s, param, value}} (or a 'faults:' list)")
    events = []
    for i, item in enumerate(doc):
        where = f"{path}: entry {i + 1}"
        if not isinstance(item, dict) or set(item) != {"time_s", "param", "value"}:
            raise SimParamError(f"{where}: needs exactly time_s, param and value")
        try:
            t = float(item["time_s"])
        except (TypeError, ValueError):
            raise SimParamError(f"{where}: time_s {item['time_s']!r} is not a number") from None
        if not (math.isfinite(t) and t >= 0):
            raise SimParamError(f"{where}: time_s must be >= 0")
        name = str(item["param"])
        try:
            value = params.definition(name).check(item["value"])
        except SimParamError as exc:
            raise SimParamError(f"{where}: {exc}") from None
        events.append(FaultEvent(t, name, value))
    events.sort(key=lambda e: e.time_s)
    return events
