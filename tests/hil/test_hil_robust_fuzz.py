"""Fuzzing both autopilot ports (bounded: a few thousand datagrams each, seconds of wall time).

The campaign (tools/bench/fuzz.fuzz_campaign) arms, holds 5 m in ALT_HOLD,
then sends random bytes, truncated / oversized / bad-CRC frames, unknown
message ids and well-formed messages with hostile values to the ground-station
port and to the sim-link socket (impersonating sitl)."""

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools.bench.fuzz import KINDS, Fuzzer, fuzz_campaign

# The kernel drops part of a burst when another test holds the cores: the counts are judged alone.
pytestmark = pytest.mark.alone


@pytest.fixture(scope="module")
def campaign():
    return fuzz_campaign(frames_per_port=3000, seed=1, max_wall_s=30.0)


def test_the_autopilot_survives_and_keeps_answering(campaign):
    assert campaign["crashes"] == 0, campaign["stderr_tail"]
    assert campaign["heartbeat_after"] and not campaign["stalled_after"], campaign["after_error"]
    assert campaign["streams_after"]                  # a forged far-future frame must not stop the clock
    assert campaign["ack_after"] == mavlink.MAV_RESULT_ACCEPTED          # a valid command still works
    assert campaign["task_errors"] == 0


def test_what_it_refused_changed_nothing(campaign):
    assert (campaign["mode_before"], campaign["armed_before"]) == (2, True)
    assert campaign["mode_after"] == campaign["mode_before"]
    assert campaign["armed_after"] == campaign["armed_before"]
    # Parameters the fuzzer tried to set to NaN / inf / absurd values, and the (empty) mission.
    assert campaign["params_before"]["DH_DEPTH_M"] == 5.0
    assert campaign["params_after"] == campaign["params_before"]
    assert campaign["mission_count_before"] == 0 and campaign["mission_count_after"] == 0
    # No NaN reached the thrusters: sitl refuses (and counts) non-finite commands.
    assert campaign["sitl_bad_packets"] == 0
    assert campaign["max_depth_error_during_fuzz_m"] <= 0.2


def test_what_it_dropped_is_counted(campaign):
    assert campaign["fuzz"]["gcs"]["sent"] == 3000 and campaign["fuzz"]["sim"]["sent"] == 3000
    # At least the bad-CRC and truncated frames are counted, on both ports: refused by the parser, or
    # dropped unread and counted as dropped (under load the kernel drops part of the 3000-datagram burst).
    assert campaign["gcs_bad_packets"] > 0 and campaign["sim_bad_packets"] > 0
    assert campaign["gcs_bad_packets"] + campaign["gcs_dropped"] >= 300
    assert campaign["sim_bad_packets"] + campaign["sim_dropped"] >= 300
    assert campaign["sys_status_drop_count"] > 0
    # Forged sensor frames stamped in the past or far in the future are refused, not flown.
    assert campaign["refused_frames"] > 10


def test_the_bench_judges_it_as_this_test_does(campaign):
    # campaign["failures"] is what `auv bench robustness` counts against ``ok``: every check above.
    assert campaign["failures"] == []


def test_the_fuzzer_is_seeded_and_covers_every_kind():
    a, b = Fuzzer("gcs", 5), Fuzzer("gcs", 5)
    assert [a.next() for _ in range(200)] == [b.next() for _ in range(200)]
    assert all(a.counts[k] > 0 for k in KINDS)
    s = Fuzzer("sim", 5)
    kinds = {s.next()[0] for _ in range(200)}
    assert kinds == set(KINDS)


def test_hostile_messages_are_well_formed_and_hostile():
    f = Fuzzer("gcs", 2)
    m = mavlink.MAVLink(None)
    m.robust_parsing = True
    seen = set()
    for _ in range(300):
        msgs = m.parse_buffer(f.well_formed()) or []
        assert len(msgs) == 1 and msgs[0].get_type() != "BAD_DATA"
        msg = msgs[0]
        seen.add(msg.get_type())
        if msg.get_type() == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            assert msg.param1 not in (0.0, 1.0)                  # never a real arm or disarm
        if msg.get_type() == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            valid = (math.isfinite(msg.param1) and int(msg.param1) & 1 and math.isfinite(msg.param2)
                     and msg.param2 in (0, 2, 9, 19))
            assert not valid
    assert {"COMMAND_LONG", "SET_MODE", "PARAM_SET", "SET_POSITION_TARGET_LOCAL_NED"} <= seen
