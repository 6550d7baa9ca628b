"""Missions: items as data (items), the persisted active mission (store), the MAVLink
mission microservice (protocol). The executor that flies them is in autopilot.guidance."""

from autopilot.mission.items import PARAMS, MissionItem, is_home_item, validate_item, validate_mission
from autopilot.mission.protocol import MissionProtocol
from autopilot.mission.store import MissionFileError, MissionStore, read_wpl, write_wpl

__all__ = ["PARAMS", "MissionItem", "MissionProtocol", "MissionStore", "MissionFileError",
           "is_home_item", "validate_item", "validate_mission", "read_wpl", "write_wpl"]
