"""SET_POSITION_TARGET_LOCAL_NED decoded: type_mask and coordinate frame into a ``TrajectorySetpoint``.

MAVLink's POSITION_TARGET_TYPEMASK: a set bit means "ignore this field". Accepted, per
horizontal (x, y) and vertical (z) part: position, velocity, position + velocity, and either of
those with an acceleration (the feed-forward of a velocity); yaw and yaw rate independently.
Anything else is an unsupported combination and the message is ignored and counted, as ArduSub
does: x without y (or vx without vy...), an acceleration without a velocity, the force bit (9),
or nothing to use at all. Fields a set bit ignores may hold anything (PX4 and MAVSDK send NaN).

Frames, as ArduSub reads them: LOCAL_NED (positions from the origin), LOCAL_OFFSET_NED
(positions from the vehicle), BODY_NED and BODY_OFFSET_NED (positions from the vehicle in axes
turned by its heading, velocities and accelerations turned by its heading), and BODY_FRD (as
BODY_OFFSET_NED). z is always down: depth, or a depth change in the offset frames.
SET_POSITION_TARGET has no acknowledgement: a refusal is only counted (and visible in the
autopilot's statistics), the set-point stream is the ground station's to watch.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ..guidance.offboard import TrajectorySetpoint

_X, _Y, _Z = 1 << 0, 1 << 1, 1 << 2
_VX, _VY, _VZ = 1 << 3, 1 << 4, 1 << 5
_AX, _AY, _AZ = 1 << 6, 1 << 7, 1 << 8
_FORCE, _YAW, _YAW_RATE = 1 << 9, 1 << 10, 1 << 11

_OFFSET_FRAMES = (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED,
                  mavlink.MAV_FRAME_BODY_FRD)
_BODY_FRAMES = (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED, mavlink.MAV_FRAME_BODY_FRD)
FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, *_OFFSET_FRAMES)


def _pair(mask: int, bx: int, by: int) -> bool | None:
    """Both fields used (True), both ignored (False), or one of them only (None: unsupported)."""
    ix, iy = bool(mask & bx), bool(mask & by)
    return None if ix != iy else not ix


def decode_local_ned(msg, here_ne_m: tuple[float, float], here_depth_m: float,
                     yaw_rad: float) -> TrajectorySetpoint | str:
    """The set-point ``msg`` asks for, in the navigation's NED frame, or why it is not understood.

    ``here_*`` and ``yaw_rad``: the vehicle now, for the offset and body frames. Values are not
    range-checked here (guidance/offboard.limits_violation).
    """
    frame, mask = msg.coordinate_frame, int(msg.type_mask)
    if frame not in FRAMES:
        return "frame"
    if mask & _FORCE:
        return "type_mask"
    pos_xy, vel_xy, acc_xy = _pair(mask, _X, _Y), _pair(mask, _VX, _VY), _pair(mask, _AX, _AY)
    pos_z, vel_z, acc_z = not mask & _Z, not mask & _VZ, not mask & _AZ
    if None in (pos_xy, vel_xy, acc_xy) or (acc_xy and not vel_xy) or (acc_z and not vel_z):
        return "type_mask"
    use_yaw, use_rate = not mask & _YAW, not mask & _YAW_RATE
    if not (pos_xy or vel_xy or pos_z or vel_z or use_yaw or use_rate):
        return "type_mask"
    c, s = (math.cos(yaw_rad), math.sin(yaw_rad)) if frame in _BODY_FRAMES else (1.0, 0.0)

    def turned(x: float, y: float) -> tuple[float, float]:
        return (c * x - s * y, s * x + c * y)

    ne = depth = None
    if pos_xy:
        ne = turned(msg.x, msg.y)
        if frame in _OFFSET_FRAMES:
            ne = (here_ne_m[0] + ne[0], here_ne_m[1] + ne[1])
    if pos_z:
        depth = here_depth_m + msg.z if frame in _OFFSET_FRAMES else msg.z
    return TrajectorySetpoint(
        ne_m=ne, depth_m=depth,
        velocity_ne_m_s=turned(msg.vx, msg.vy) if vel_xy else None, depth_rate_m_s=msg.vz if vel_z else None,
        accel_ne_m_s2=turned(msg.afx, msg.afy) if acc_xy else None, depth_accel_m_s2=msg.afz if acc_z else None,
        yaw_rad=msg.yaw if use_yaw else None, yaw_rate_rad_s=msg.yaw_rate if use_rate else None)
