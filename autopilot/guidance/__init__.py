"""Guidance: path laws (L1 on a virtual vehicle, lookahead LOS), the depth profile,
and the mission executor that turns mission items into set-points."""

from autopilot.guidance import executor as _executor
from autopilot.guidance import laws as _laws
from autopilot.guidance import predictor as _predictor
from autopilot.guidance import terrain as _terrain
from autopilot.guidance.executor import (
                                         CurrentChanged,
                                         ItemReached,
                                         MissionExecutor,
                                         MissionFinished,
                                         NavInput,
                                         Setpoint,
)
from autopilot.guidance.geo import LocalFrame
from autopilot.guidance.laws import GuidanceOutput, L1Guidance, LosGuidance, depth_profile, track

PARAMS = _executor.PARAMS + _laws.PARAMS + _predictor.PARAMS + _terrain.PARAMS   # WPNAV_*, L1_*, LOS_*, SURFTRAK_*

__all__ = ["PARAMS", "MissionExecutor", "NavInput", "Setpoint", "ItemReached", "CurrentChanged",
           "MissionFinished", "LocalFrame", "L1Guidance", "LosGuidance", "GuidanceOutput",
           "depth_profile", "track"]
