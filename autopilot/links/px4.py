"""What MAVSDK reads the PX4 way. Our flight modes in PX4's numbering, for ground stations that
read and command modes like that (MAVSDK with MAV_AUTOPILOT_GENERIC): HEARTBEAT.custom_mode on
`--gcs-px4` outputs, and a DO_SET_MODE that carries a PX4 sub-mode in param3 (ArduSub's clients
never send one). And EXTENDED_SYS_STATE's landed state, given a submarine's meaning.

PX4 packs the main mode in custom_mode bits 16-23 and the AUTO sub-mode in bits 24-31.
SURFACE takes LAND's place, as ArduSub's SURFACE takes ArduCopter's LAND number; docs/CLIENTS.md
lists what has no counterpart either way.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from ..coordination import modes

# mode number -> (PX4 main mode, AUTO sub-mode)
PX4_CUSTOM_MODES = {modes.MANUAL: (1, 0), modes.ALT_HOLD: (2, 0), modes.POSHOLD: (4, 3), modes.AUTO: (4, 4),
                    modes.SURFACE: (4, 6), modes.GUIDED: (6, 0), modes.STABILIZE: (7, 0)}
# The same table read backwards, and PX4's POSCTL as POSHOLD too.
_FROM_PX4 = {pair: number for number, pair in PX4_CUSTOM_MODES.items()} | {(3, 0): modes.POSHOLD}


def px4_custom_mode(number: int) -> int:
    """HEARTBEAT.custom_mode in PX4's layout for our mode ``number``; 0 (unknown) if it has none."""
    main, sub = PX4_CUSTOM_MODES.get(number, (0, 0))
    return main << 16 | sub << 24


def mode_from_px4(main: int, sub: int) -> int | None:
    """Our mode for a PX4 (main, sub) pair, None if there is none."""
    return _FROM_PX4.get((main, sub))


def landed_state(depth_m: float | None, surfaced_depth_m: float, mode_number: int) -> int:
    """EXTENDED_SYS_STATE.landed_state for a submarine: the surface is its ground. Surfaced (no deeper than
    SURF_DEPTH_M) is ON_GROUND, submerged IN_AIR, rising in SURFACE mode LANDING; UNDEFINED before a depth."""
    if depth_m is None or not math.isfinite(depth_m):
        return mavlink.MAV_LANDED_STATE_UNDEFINED
    if depth_m <= surfaced_depth_m:
        return mavlink.MAV_LANDED_STATE_ON_GROUND
    return mavlink.MAV_LANDED_STATE_LANDING if mode_number == modes.SURFACE else mavlink.MAV_LANDED_STATE_IN_AIR
