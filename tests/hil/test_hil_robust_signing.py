"""MAVLink 2 signing on the ground-station link (--signing-key FILE)."""

import hashlib
import json
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.links.udp import SIGNING_EPOCH_S, MavlinkUdp, load_signing_key
from tools.gcs import GroundStation, LinkTimeout
from tools.harness import Rig, RigOptions
from tools.mavclient import waypoints

KEY = hashlib.sha256(b"auvpilot test key").digest()
OTHER_KEY = hashlib.sha256(b"not the key").digest()


def _client_mav(key=None, system=255, component=190, link_id=0):
    m = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
    if key is not None:
        _sign(m, key, link_id)
    return m


def _sign(m, key, link_id=0):
    m.signing.secret_key = key
    m.signing.sign_outgoing = True
    m.signing.link_id = link_id
    m.signing.timestamp = int((time.time() - SIGNING_EPOCH_S) * 100_000)
    m.signing.allow_unsigned_callback = lambda mav, msg_id: True     # a GCS takes sitl's unsigned truth too


def _arm(m):
    return m.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(m)


@pytest.fixture
def link():
    vehicle = MavlinkUdp(("127.0.0.1", 0))
    vehicle.setup_signing(KEY)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    yield vehicle, sender
    vehicle.sock.close()
    sender.close()


def _deliver(vehicle, sender, data: bytes) -> list:
    sender.sendto(data, vehicle.address)
    for _ in range(100):
        out = vehicle.receive()
        if out or vehicle.bad_packets:
            return out
        time.sleep(0.002)
    return []


def test_key_file_raw_or_mavproxy_passphrase(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    assert load_signing_key(raw) == KEY
    phrase = tmp_path / "phrase.txt"
    phrase.write_text("correct horse battery staple\n")
    assert load_signing_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty"
    empty.write_text("  \n")
    with pytest.raises(ValueError):
        load_signing_key(empty)


def test_signed_accepted_unsigned_and_wrong_key_refused(link):
    vehicle, sender = link
    assert [m.get_type() for m in _deliver(vehicle, sender, _arm(_client_mav(KEY)))] == ["COMMAND_LONG"]
    assert _deliver(vehicle, sender, _arm(_client_mav(None, component=191))) == []
    assert _deliver(vehicle, sender, _arm(_client_mav(OTHER_KEY, component=192))) == []
    st = vehicle.signing_stats()
    assert st["signed_accepted"] == 1 and st["refused"] == 2 and st["bad_signatures"] == 1
    assert vehicle.bad_packets == 2
    # Unsigned heartbeats are admitted: an unsigned GCS may watch, not command.
    hb = _client_mav(None, component=193)
    out = _deliver(vehicle, sender, hb.heartbeat_encode(6, 8, 0, 0, 0).pack(hb))
    assert [m.get_type() for m in out] == ["HEARTBEAT"] and vehicle.signing_stats()["unsigned_admitted"] == 1
    # What the vehicle sends is signed.
    data = vehicle.send(vehicle.mav.heartbeat_encode(12, 0, 0, 0, 0))
    assert data[2] & mavlink.MAVLINK_IFLAG_SIGNED and len(data) == len(data) and data[-13] == 0


def test_a_replayed_signed_packet_is_refused(link):
    vehicle, sender = link
    packet = _arm(_client_mav(KEY))
    assert len(_deliver(vehicle, sender, packet)) == 1
    assert _deliver(vehicle, sender, packet) == []
    assert vehicle.signing_stats()["refused"] == 1


def test_a_forged_future_timestamp_does_not_lock_out_the_real_sender(link):
    # pymavlink records a stream's timestamp before checking the signature; the link checks first.
    vehicle, sender = link
    forger = _client_mav(OTHER_KEY)
    forger.signing.timestamp = (1 << 48) - 10
    assert _deliver(vehicle, sender, _arm(forger)) == []
    out = _deliver(vehicle, sender, _arm(_client_mav(KEY)))
    assert [m.get_type() for m in out] == ["COMMAND_LONG"]


def test_unsigned_packets_teach_no_peers(link):
    vehicle, sender = link
    _deliver(vehicle, sender, _arm(_client_mav(None)))
    assert sender.getsockname() not in vehicle.peers
    _deliver(vehicle, sender, _arm(_client_mav(KEY)))
    assert sender.getsockname() in vehicle.peers


def test_signed_ground_station_commands_unsigned_one_cannot(tmp_path):
    keyfile = tmp_path / "gcs.key"
    keyfile.write_text("auvpilot signing passphrase\n")
    key = hashlib.sha256(b"auvpilot signing passphrase").digest()
    opts = RigOptions(params={"DH_DEPTH_M": 5.0}, autopilot_args=["--signing-key", str(keyfile), "--stats-json"])
    with Rig(opts) as rig, GroundStation() as intruder, GroundStation() as wrong:
        _sign(rig.gcs.mav, key)
        _sign(wrong.mav, OTHER_KEY, link_id=3)
        rig.gcs.wait_autopilot(60)
        hb = rig.gcs.wait_message("HEARTBEAT", 15)                # generous: a loaded machine is slow
        assert hb.get_signed()                                    # the vehicle signs its telemetry
        vehicle_addr = rig.gcs.peers[1]
        for gs in (intruder, wrong):
            gs.peers[1] = vehicle_addr
            with pytest.raises(LinkTimeout):                      # refused: no ack, and no telemetry back
                gs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=1.0)
        assert not rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        rig.arm_when_ready()                                      # the signed station can
        assert rig.gcs.set_mode(2) == mavlink.MAV_RESULT_ACCEPTED
        for gs in (intruder, wrong):
            with pytest.raises(LinkTimeout):
                gs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, timeout_s=1.0)
        hb = rig.gcs.wait_message("HEARTBEAT", 15)                # generous: a loaded machine is slow
        assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == 2
        # Parameter sets and mission uploads: refused unsigned, done signed.
        for gs in (intruder, wrong):
            gs.send(gs.mav.param_set_encode(1, 1, b"DH_DEPTH_M", 9.0, mavlink.MAV_PARAM_TYPE_REAL32))
            gs.send(gs.mav.mission_count_encode(1, 1, 3, 0))
        rig.gcs.poll(0.3)
        with rig.gcs.client() as client:
            assert client.param_get("DH_DEPTH_M") == pytest.approx(5.0)
            assert client.mission_count() == 0
            assert client.param_set("DH_DEPTH_M", 4.0) == 4.0
            client.mission_upload(waypoints(3))                       # Refused unless MAV_MISSION_ACCEPTED
            assert client.mission_count() == 3
        for gs in (intruder, wrong):
            assert gs.poll(0.2) == 0                                  # heard nothing: not a peer
        # An unsigned heartbeat is admitted: the watcher is learned and gets (signed) telemetry.
        intruder.send(intruder.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        assert intruder.wait_message("HEARTBEAT", 5).custom_mode == 2
    stats = json.loads(rig.autopilot.stdout.read().strip().splitlines()[-1])
    signing = stats["gcs_signing"]
    assert signing["signing"] is True and signing["refused"] >= 16   # 3 tries x 2 commands + 2 messages, x 2 stations
    assert signing["bad_signatures"] >= 6 and signing["signed_accepted"] > 0
    assert stats["gcs_bad_packets"] >= signing["refused"]
