"""A pilot's joystick over MAVLink (issue 16 item 1), both real processes, judged on sitl's truth.

The test is the ground station that armed: it streams MANUAL_CONTROL every 0.1 s of simulated
time, as QGroundControl does. In ALT_HOLD, entered at the surface, the vertical stick takes the
vehicle down and the released stick holds the new depth; a second station's sticks change
nothing; RC_CHANNELS_OVERRIDE's forward channel drives it ahead; and when the input stops, the
pilot-input failsafe says so and the vehicle holds its depth on neutral sticks.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tools.gcs import SITL_COMPONENT
from tools.harness import Rig, RigOptions

ALT_HOLD = 2
PERIOD_S = 0.1
SPEED_Z = 0.5                          # PILOT_SPEED_Z: full stick moves the depth 0.5 m a second
HOLD_BAND_M = 0.3                      # the held depth on truth, once settled


def test_pilot_flies_alt_hold_and_its_failsafe_holds_the_depth():
    truth = []                                                   # (t_s, north_m, east_m, depth_m)

    def record(msg):
        if msg.get_type() == "HIL_STATE_QUATERNION" and msg.get_srcComponent() == SITL_COMPONENT:
            lat, lon = math.radians(msg.lat * 1e-7), msg.lon * 1e-7
            truth.append((msg.time_usec * 1e-6, lat * 6_371_000.0, math.radians(lon) * 6_371_000.0 * math.cos(lat),
                          -msg.alt / 1000.0))

    opts = RigOptions(seed=0, params={"FS_PILOT_TIMEOUT": 1.0, "PILOT_SPEED_Z": SPEED_Z})
    with Rig(opts) as rig:
        gcs = rig.gcs
        gcs.handlers.append(record)
        rig.arm_when_ready()
        assert gcs.set_mode(ALT_HOLD) == mavlink.MAV_RESULT_ACCEPTED
        other = mavlink.MAVLink(None, srcSystem=254, srcComponent=mavlink.MAV_COMP_ID_MISSIONPLANNER)

        def stream(seconds, msg, also=None):
            end, sent_s = rig.sim_time_s() + seconds, -1.0
            while rig.sim_time_s() < end:
                if rig.sim_time_s() - sent_s >= PERIOD_S:
                    sent_s = rig.sim_time_s()
                    gcs.send(msg)
                    if also is not None:
                        gcs.sock.sendto(also.pack(other), gcs.peers[1])
                gcs.poll(0.005)

        def depths(since_s):
            return [d for t, _, _, d in truth if t >= since_s]

        entry_m = truth[-1][3]
        stream(6.0, gcs.mav.manual_control_encode(1, 0, 0, 0, 0, 0))          # z 0: full down for 6 s
        neutral = gcs.mav.manual_control_encode(1, 0, 0, 500, 0, 0)
        stream(25.0, neutral)
        t0 = rig.sim_time_s()
        stream(10.0, neutral)
        held = depths(t0)
        mean_m = sum(held) / len(held)
        assert mean_m > entry_m + 0.8 * 6.0 * SPEED_Z, (entry_m, mean_m)      # went down about 3 m
        assert max(abs(d - mean_m) for d in held) < HOLD_BAND_M

        # Another station's full up stick, beside our neutral one: ignored.
        t1 = rig.sim_time_s()
        stream(10.0, neutral, also=other.manual_control_encode(1, 0, 0, 1000, 0, 0))
        assert max(abs(d - mean_m) for d in depths(t1)) < HOLD_BAND_M

        # RC override, ArduSub's channel 5 (forward) at full: the vehicle goes ahead (heading held).
        n0, e0 = truth[-1][1:3]
        forward = gcs.mav.rc_channels_override_encode(1, 1, 0, 0, 1500, 1500, 1900, 1500, 0, 0)
        stream(20.0, forward)
        n1, e1 = truth[-1][1:3]
        assert math.hypot(n1 - n0, e1 - e0) > 1.0

        # Silence: the failsafe speaks, the sticks go neutral, the depth is held.
        t2 = rig.sim_time_s()
        gcs.wait(lambda: any("pilot input lost" in t for t in gcs.statustexts), 20.0, "the pilot-input failsafe")
        rig.run_until(rig.sim_time_s() + 20.0, wall_timeout_s=60)
        late = depths(t2 + 10.0)
        assert late and max(abs(d - mean_m) for d in late) < HOLD_BAND_M
        hb = gcs.get("HEARTBEAT")
        assert hb.custom_mode == ALT_HOLD and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
