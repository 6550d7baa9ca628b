"""The autopilot's end of the lockstep sim link (autopilot/links/simlink.py), without sockets."""

from __future__ import annotations

from autopilot_stubs import FakeSimLink
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.links.simlink import MAX_FRAME_STEP_S, Frame, SensorInbox, SimEndpoint


def _frame(inbox: SensorInbox, time_usec: int) -> None:
    msg = mavlink.MAVLink_hil_sensor_message(time_usec, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1013.25, 0, 0, 15.0,
                                             0x7 | 0x7 << 3 | 0x7 << 6 | 1 << 9)
    assert inbox.take(msg)


def test_reply_carries_one_command_a_thruster_and_the_armed_flag():
    link = FakeSimLink()
    end = SimEndpoint(link, 0.0)
    end.reply(20000, [0.5, -1.0, 0.25], armed=True)
    (msg,) = link.sent
    assert msg.time_usec == 20000 and list(msg.controls[:4]) == [0.5, -1.0, 0.25, 0.0] and len(msg.controls) == 16
    assert msg.mode == mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    end.reply(40000, [0.0, 0.0, 0.0], armed=False)
    assert link.sent[-1].mode == 0 and end.last_answered_usec == 40000


def test_a_repeated_frame_gets_the_same_reply_and_runs_nothing():
    link, inbox = FakeSimLink(), SensorInbox()
    end = SimEndpoint(link, 0.0)
    _frame(inbox, 20000)
    assert end.classify(inbox) is Frame.NEW
    end.reply(inbox.frame_time_usec, [0.3], armed=True)
    _frame(inbox, 20000)                                      # sitl timed out and sent it again
    assert end.classify(inbox) is Frame.REPEAT and not inbox.new_imu   # its samples were used once already
    end.resend()
    assert link.resent == [end.last_reply] and end.duplicate_frames == 1


def test_frames_off_the_plant_clock_are_refused_and_the_stamp_restored():
    link, inbox = FakeSimLink(), SensorInbox()
    end = SimEndpoint(link, 0.0)
    _frame(inbox, 1_000_000)
    end.classify(inbox)
    end.reply(inbox.frame_time_usec, [0.0], armed=False)
    for stamp in (980_000, 1_000_000 + int(MAX_FRAME_STEP_S * 1e6) + 1):    # back in time; far in the future
        _frame(inbox, stamp)
        assert end.classify(inbox) is Frame.REFUSED
        assert (inbox.frame_time_usec, inbox.time_s) == (1_000_000, 1.0)
    assert end.refused_frames == 2
    _frame(inbox, 1_020_000)
    assert end.classify(inbox) is Frame.NEW


def test_link_lost_once_then_restored():
    end = SimEndpoint(FakeSimLink(), 10.0)
    assert not end.check_lost(11.0, 0.7, frames_seen=False)            # never had frames: not lost
    assert end.check_lost(11.0, 0.7, frames_seen=True) and end.lost
    assert not end.check_lost(12.0, 0.7, frames_seen=True) and end.timeouts == 1   # said once
    assert end.arrived(12.1) and not end.lost
    assert not end.arrived(12.12) and end.silent_s(12.5) == 12.5 - 12.12


def test_hello_is_a_submarine_heartbeat():
    link = FakeSimLink()
    SimEndpoint(link, 0.0).hello()
    assert link.sent[0].get_type() == "HEARTBEAT" and link.sent[0].type == mavlink.MAV_TYPE_SUBMARINE
