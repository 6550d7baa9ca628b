"""The vehicle as coordination and the links query it: the latest navigation solution, whether it
is good enough to fly on, the earth frame it is in, the mission, guidance's predictor and the pilot's sticks.

It satisfies modes' ``ModeContext`` and is what the command dispatcher and the telemetry
snapshot read, so none of them needs the ``Autopilot`` object. The navigation task sets ``state``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..guidance.predictor import ManoeuvringPredictor
from ..mission.store import MissionStore
from ..navigation import Navigator, NavState
from ..navigation.rangefinder import RangeReading, VerticalRange
from .pilot import NEUTRAL, PilotInput, Sticks


@dataclass
class VehicleContext:
    nav: Navigator
    mission_store: MissionStore
    predictor: ManoeuvringPredictor | None = None
    state: NavState | None = None           # this cycle's navigation solution (None until initialised)
    pilot: PilotInput = field(default_factory=PilotInput)   # the links hand it MANUAL_CONTROL / RC override
    sticks: Sticks = NEUTRAL                # this cycle's sticks (the coordination task sets them)
    bottom: VerticalRange = field(default_factory=VerticalRange)     # the DVL's range to the bottom
    ice: object = None                      # coordination/ice.IceState (the app sets it: it needs the params)
    thrust_fault: bool = False              # a thruster fault is active (the coordination task sets it)

    def bottom_range(self) -> RangeReading | None:
        return self.bottom.reading

    def nav_ok(self) -> bool:
        return self.state is not None and self.nav.good_to_control

    def position_ok(self) -> bool:
        return self.nav.origin is not None

    def to_ned(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        n, e, _ = self.nav.geodetic_to_ned(lat_deg, lon_deg)
        return n, e

    def to_geo(self, north_m: float, east_m: float) -> tuple[float, float]:
        lat, lon, _ = self.nav.ned_to_geodetic(north_m, east_m)
        return lat, lon
