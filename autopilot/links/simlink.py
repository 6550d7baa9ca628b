"""The sim link, autopilot side: sensor messages in, actuator commands out.

``SensorInbox`` turns decoded messages into the latest sample of each sensor
with a "new since last cycle" flag, converted to SI units. It is the only
place that knows the wire units (docs/ARCHITECTURE.md lists them). Ground
truth (HIL_STATE_QUATERNION) is ignored here by construction.

``SimEndpoint`` is the lockstep protocol: which frames start a cycle, the
HIL_ACTUATOR_CONTROLS reply, and whether the link counts as lost.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

N_CONTROLS = 16
# Lockstep frames are one period apart (a re-sent frame repeats its time). A frame stamped
# before the last answered one, or this far after it, is not from the plant's clock: refused.
MAX_FRAME_STEP_S = 5.0

HIL_SENSOR_ACC = 0x7
HIL_SENSOR_GYRO = 0x7 << 3
HIL_SENSOR_MAG = 0x7 << 6
HIL_SENSOR_ABS_PRESSURE = 1 << 9


@dataclass
class SensorInbox:
    time_s: float = 0.0
    frame_time_usec: int = -1
    gyro_rad_s: tuple = (0.0, 0.0, 0.0)
    accel_m_s2: tuple = (0.0, 0.0, 0.0)
    mag_gauss: tuple = (0.0, 0.0, 0.0)
    abs_pressure_pa: float = math.nan
    temperature_c: float = math.nan
    dvl_velocity_m_s: tuple = (math.nan, math.nan, math.nan)
    dvl_variance_m2_s2: float = math.nan
    dvl_bottom_lock: bool = False
    altitude_m: float = math.nan                # range to the bottom (DISTANCE_SENSOR, down); nan: unknown
    altitude_max_m: float = math.inf
    up_range_m: float = math.nan                # range to the ice or the surface (DISTANCE_SENSOR, up); nan: unknown
    up_range_max_m: float = math.inf
    # The homing transponder (LANDING_TARGET, earth-frame angles): slant range, true bearing to it, fix time
    target_range_m: float = math.nan
    target_bearing_rad: float = math.nan
    target_time_s: float = math.nan
    gps_lat_deg: float = math.nan
    gps_lon_deg: float = math.nan
    gps_fix: bool = False
    gps_h_std_m: float = math.nan
    new_imu: bool = False
    new_mag: bool = False
    new_pressure: bool = False
    new_dvl: bool = False
    new_gps: bool = False
    new_range: bool = False
    new_up_range: bool = False
    new_target: bool = False
    frames: int = 0
    counts: dict = field(default_factory=dict)

    def take(self, msg) -> bool:
        """Store one decoded message; True when it was a sensor frame (HIL_SENSOR)."""
        kind = msg.get_type()
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "HIL_SENSOR":
            updated = msg.fields_updated
            self.frame_time_usec = msg.time_usec
            self.time_s = msg.time_usec * 1e-6
            if updated & (HIL_SENSOR_ACC | HIL_SENSOR_GYRO):
                self.accel_m_s2 = (msg.xacc, msg.yacc, msg.zacc)
                self.gyro_rad_s = (msg.xgyro, msg.ygyro, msg.zgyro)
                self.new_imu = True
            if updated & HIL_SENSOR_MAG:
                self.mag_gauss = (msg.xmag, msg.ymag, msg.zmag)
                self.new_mag = True
            if updated & HIL_SENSOR_ABS_PRESSURE:
                self.abs_pressure_pa = msg.abs_pressure * 100.0
                self.temperature_c = msg.temperature
                self.new_pressure = True
            self.frames += 1
            return True
        if kind == "ODOMETRY":
            self.dvl_velocity_m_s = (msg.vx, msg.vy, msg.vz)
            self.dvl_variance_m2_s2 = msg.velocity_covariance[0]
            self.dvl_bottom_lock = msg.quality > 0 and math.isfinite(msg.vx)
            self.new_dvl = True
        elif kind == "DISTANCE_SENSOR" and msg.orientation == mavlink.MAV_SENSOR_ROTATION_PITCH_270:
            # UINT16_MAX: unknown (no bottom in range)
            self.altitude_m = msg.current_distance / 100.0 if msg.current_distance != 65535 else math.nan
            self.altitude_max_m = msg.max_distance / 100.0
            self.new_range = True
        elif kind == "DISTANCE_SENSOR" and msg.orientation == mavlink.MAV_SENSOR_ROTATION_PITCH_90:
            self.up_range_m = msg.current_distance / 100.0 if msg.current_distance != 65535 else math.nan
            self.up_range_max_m = msg.max_distance / 100.0
            self.new_up_range = True
        elif kind == "LANDING_TARGET" and msg.frame == mavlink.MAV_FRAME_LOCAL_NED:
            self.target_range_m, self.target_bearing_rad = msg.distance, msg.angle_x
            self.target_time_s = msg.time_usec * 1e-6
            self.new_target = True
        elif kind == "HIL_GPS":
            self.gps_fix = msg.fix_type >= 3
            self.gps_lat_deg = msg.lat * 1e-7
            self.gps_lon_deg = msg.lon * 1e-7
            self.gps_h_std_m = msg.eph / 100.0 if msg.eph != 65535 else math.nan
            self.new_gps = True
        return False

    def clear_new(self) -> None:
        self.new_imu = self.new_mag = self.new_pressure = self.new_dvl = self.new_gps = self.new_range = False
        self.new_up_range = self.new_target = False


class Frame(enum.Enum):
    NEW = "new"                  # run a cycle and answer it
    REPEAT = "repeat"            # sitl re-sent the frame last answered: the same reply again, no cycle
    REFUSED = "refused"          # a stamp not on the plant's clock: no cycle, no reply


class SimEndpoint:
    """The autopilot's end of the sim link. ``link`` has ``mav`` (the encoder), ``send(msg) -> bytes``
    and ``send_bytes(data)``: a MavlinkUdp, or anything that records what it is given."""

    def __init__(self, link, now_wall_s: float):
        self.link = link
        self.last_reply: bytes | None = None
        self.last_answered_usec = -1
        self.duplicate_frames = 0
        self.refused_frames = 0
        self.timeouts = 0                        # times the link was declared lost
        self.lost = False
        self._last_frame_wall_s = now_wall_s

    def arrived(self, now_wall_s: float) -> bool:
        """A complete frame arrived; True when it ends a loss (say "restored")."""
        self._last_frame_wall_s = now_wall_s
        restored, self.lost = self.lost, False
        return restored

    def silent_s(self, now_wall_s: float) -> float:
        return now_wall_s - self._last_frame_wall_s

    def check_lost(self, now_wall_s: float, timeout_s: float, frames_seen: bool) -> bool:
        """True once, when frames have flowed and then none came for ``timeout_s`` of wall time."""
        if frames_seen and self.silent_s(now_wall_s) > timeout_s and not self.lost:
            self.lost = True
            self.timeouts += 1
            return True
        return False

    def classify(self, inbox: SensorInbox) -> Frame:
        """Lockstep: what to do with the frame just taken into ``inbox``. A repeated frame's samples
        are forgotten (they were used once already); a refused one's stamp is put back to the last
        answered frame's, so one forged far-future stamp cannot stop the clock for good."""
        if inbox.frame_time_usec == self.last_answered_usec and self.last_reply is not None:
            self.duplicate_frames += 1
            inbox.clear_new()
            return Frame.REPEAT
        if self.last_answered_usec >= 0 and not (
                0 < inbox.frame_time_usec - self.last_answered_usec <= MAX_FRAME_STEP_S * 1e6):
            self.refused_frames += 1
            inbox.time_s = self.last_answered_usec * 1e-6
            inbox.frame_time_usec = self.last_answered_usec
            return Frame.REFUSED
        return Frame.NEW

    def resend(self) -> None:
        self.link.send_bytes(self.last_reply)

    def reply(self, time_usec: int, commands, armed: bool) -> None:
        """HIL_ACTUATOR_CONTROLS answering frame ``time_usec``: one command a thruster, then zeros."""
        controls = [0.0] * N_CONTROLS
        controls[: len(commands)] = [float(c) for c in commands]
        mode_flags = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
        if self.link.wire is not None:              # the generated codec (simwire): pymavlink's bytes, faster
            self.last_reply = self.link.wire.encode("HIL_ACTUATOR_CONTROLS", time_usec, controls, mode_flags, 0)
            self.link.send_bytes(self.last_reply)
        else:
            self.last_reply = self.link.send(self.link.mav.hil_actuator_controls_encode(time_usec, controls, mode_flags,
                                                                                        0))
        self.last_answered_usec = time_usec

    def hello(self) -> None:
        """The sim link's heartbeat: it tells sitl where we are."""
        self.link.send(self.link.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC,
                                                      0, 0, mavlink.MAV_STATE_ACTIVE))
