"""Shared test stand-ins for the autopilot's units that are built without sockets or sitl:
a navigation solution, a navigator that is ready (or not), the vehicle context and the registry."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.app import all_param_defs
from autopilot.coordination.context import VehicleContext
from autopilot.mission.store import MissionStore
from autopilot.navigation import NavState
from autopilot.params import ParamRegistry

LAT0, LON0 = 60.0, 5.0
M_PER_DEG_LAT, M_PER_DEG_LON = 111_000.0, 55_500.0   # near 60 N; exact geodesy is navigation's business


def nav_state(north_m=0.0, east_m=0.0, depth_m=5.0, yaw_rad=0.0, u_m_s=0.0, time_s=10.0) -> NavState:
    return NavState(time_s=time_s, position_ned_m=(north_m, east_m, depth_m), velocity_ned_m_s=(u_m_s, 0.0, 0.0),
                    velocity_body_m_s=(u_m_s, 0.0, 0.0), quaternion_wxyz=(1.0, 0.0, 0.0, 0.0), roll_rad=0.0,
                    pitch_rad=0.0, yaw_rad=yaw_rad, body_rate_rad_s=(0.0, 0.0, 0.0), depth_m=depth_m,
                    depth_rate_m_s=0.0)


class StubNavigator:
    """What VehicleContext reads of the Navigator: good_to_control, origin and the earth frame."""

    def __init__(self, good_to_control=True, origin=True):
        self.good_to_control = good_to_control
        self.origin = (LAT0, LON0) if origin else None

    def geodetic_to_ned(self, lat_deg, lon_deg, depth_m=0.0):
        return (lat_deg - LAT0) * M_PER_DEG_LAT, (lon_deg - LON0) * M_PER_DEG_LON, depth_m

    def ned_to_geodetic(self, north_m, east_m, down_m=0.0):
        return LAT0 + north_m / M_PER_DEG_LAT, LON0 + east_m / M_PER_DEG_LON, -down_m


def vehicle(state=None, **navigator) -> VehicleContext:
    """A vehicle context on a stub navigator, with an empty mission (no file)."""
    return VehicleContext(StubNavigator(**navigator), MissionStore(None), predictor=None, state=state)


def registry(**values) -> ParamRegistry:
    reg = ParamRegistry(all_param_defs())
    for name, value in values.items():
        reg.set(name, value)
    return reg


class FakeSimLink:
    """A sim-link MavlinkUdp without a socket: records what goes out."""

    def __init__(self):
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.sent, self.resent = [], []
        self.wire = None              # no generated codec: replies go through pymavlink (send)

    def send(self, msg) -> bytes:
        data = msg.pack(self.mav)
        self.sent.append(msg)
        return data

    def send_bytes(self, data: bytes) -> None:
        self.resent.append(data)
