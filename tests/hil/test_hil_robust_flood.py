"""HIL floods (tools/harness.Rig, lockstep, loopback; tools/bench/flood.py senders in their own process):
a misbehaving ground station costs messages, never the control loop; acknowledged parameter
changes survive a kill -9 under a flood."""

import json
import random
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.coordination.modes import ALT_HOLD
from tools.bench.flood import (
    FAILSAFE_PREFIXES,
    StatsReader,
    _recovery_s,
    datagrams,
    rss_mb,
    start_sender,
)
from tools.gcs import AUTOPILOT_COMPONENT, LinkTimeout
from tools.harness import Rig, RigOptions

# Under pytest-xdist this module runs with no other test beside it: the flood senders' rate is wall-clock.
pytestmark = pytest.mark.alone

HOLD_M = 5.0


def _hold_rig(tmp_path=None, **kw):
    # sitl --timeout 5: a reply missing for 5 s of wall time is starvation (the flood lasts 6 s), not a
    # loaded machine's pause (up to 2.6 s seen with load average 20 on 2 cores).
    # FS_GCS_TIMEOUT 30: the flood makes the kernel drop this station's heartbeats with its own
    # datagrams (a true loss of the link, docs/ROBUSTNESS.md); every other failsafe must stay quiet.
    return Rig(RigOptions(params={"DH_DEPTH_M": HOLD_M, "DH_HEADING_DEG": 90.0, "FS_GCS_TIMEOUT": 30.0},
                          sitl_args=["--depth", str(HOLD_M), "--heading", "90", "--timeout", "5.0", "--json"],
                          autopilot_args=["--stats-json"], state_dir=tmp_path, **kw))


def _flood(rig, kinds, seconds):
    """One sender process per kind, all at once, at the autopilot's ground-station port."""
    senders = [start_sender(rig.gcs.peers[AUTOPILOT_COMPONENT], kind, seconds) for kind in kinds]
    while any(s.poll() is None for s in senders):
        rig.gcs.poll(0.02)
    return [json.loads(s.stdout.read().strip().splitlines()[-1]) for s in senders]


def test_a_flood_of_two_kinds_costs_no_cycle_no_failsafe_and_no_depth():
    with _hold_rig() as rig:
        gcs = rig.gcs
        rig.arm_when_ready(timeout_s=60)
        assert gcs.set_mode(ALT_HOLD) == mavlink.MAV_RESULT_ACCEPTED
        rig.run_until(3.0, wall_timeout_s=60)
        drop_rates = []
        gcs.handlers.append(lambda m: drop_rates.append(m.drop_rate_comm) if m.get_type() == "SYS_STATUS" else None)
        stats = StatsReader(rig)
        s0, sim0, mem0 = stats.snapshot(), rig.sim_time_s(), rss_mb(rig.autopilot.pid)
        sent = _flood(rig, ("param_set", "request_message"), 6.0)
        t_end = time.monotonic()
        s1, sim1 = stats.snapshot(), rig.sim_time_s()
        recovery_s = _recovery_s(gcs, t_end)
        mem1 = rss_mb(rig.autopilot.pid)
        rig.run_until(sim1 + 2.0, wall_timeout_s=60)
        sys_status = gcs.wait_message("SYS_STATUS", 10)
        texts = list(gcs.statustexts)
        hb = gcs.get("HEARTBEAT")
    sitl = json.loads(rig.sitl.stdout.read().strip().splitlines()[-1])
    assert all(s["sent"] > 5000 for s in sent), sent                 # a real flood reached the port
    cycles = s1["ticks"] - s0["ticks"]
    # Every frame the plant stepped got exactly one cycle, on time: none re-sent, none lost.
    assert s1["duplicate_frames"] == s0["duplicate_frames"] and sitl["lockstep_timeouts"] == 0
    assert abs(cycles - (sim1 - sim0) * 50) <= 6 and cycles > 100          # truth comes at 10 Hz: +/- 0.1 s
    assert not [t for t in texts if t.startswith(FAILSAFE_PREFIXES)], texts
    assert hb.custom_mode == ALT_HOLD and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    during = [d for t, d, _ in rig.truth if sim0 <= t <= sim1 + 2.0]
    assert max(abs(d - HOLD_M) for d in during) <= 0.1                      # on ground truth
    # What the budget did not take was dropped and counted, and a ground station is answered at once.
    dropped = s1["gcs_rx_dropped"] - s0["gcs_rx_dropped"]
    assert dropped > 1000 and sys_status.errors_comm > 0 and max(drop_rates) > 1000    # > 10 % dropped
    assert s1["gcs_requests_unanswered"] > s0["gcs_requests_unanswered"]  # REQUEST_MESSAGE rate-bounded
    assert recovery_s <= 1.0
    assert mem1 - mem0 <= 10.0


def test_kill_9_during_paced_parameter_sets_under_a_flood_loses_nothing_older_than_1_s(tmp_path):
    rng = random.Random(20)
    acked = []                               # (wall time of the PARAM_VALUE echo, value)
    with _hold_rig(tmp_path) as rig:
        gcs = rig.gcs
        gcs.wait_autopilot(60)
        flood = start_sender(gcs.peers[AUTOPILOT_COMPONENT], "param_set", 7.0)   # every save races a flood
        kill_at = time.monotonic() + rng.uniform(3.0, 5.0)
        value = 100.0
        try:
            while time.monotonic() < kill_at:
                value += 0.5                 # exact in REAL32
                t_sent = time.monotonic()
                gcs.send(gcs.mav.param_set_encode(1, 1, b"MIS_MAX_DEPTH", value, mavlink.MAV_PARAM_TYPE_REAL32))
                try:
                    echo = gcs.wait_message("PARAM_VALUE", 0.1, condition=lambda m, v=value: (
                        m.param_id.rstrip("\x00") == "MIS_MAX_DEPTH" and m.param_value == v))
                    acked.append((time.monotonic(), echo.param_value))
                except LinkTimeout:
                    pass                     # lost in the flood: the next set goes on
                time.sleep(max(0.0, t_sent + 0.02 - time.monotonic()))     # 50 sets a second
            rig.kill_autopilot()
            killed = time.monotonic()
        finally:
            flood.kill()
            flood.wait()
        rig.restart_autopilot()
        gcs.wait(lambda: gcs.get("HEARTBEAT") if time.monotonic() - killed > 1.0 else None, 60, "a heartbeat")
        back = None
        for _ in range(20):
            gcs.send(gcs.mav.param_request_read_encode(1, 1, b"MIS_MAX_DEPTH", -1))
            try:
                back = gcs.wait_message("PARAM_VALUE", 1.0, condition=lambda m: (
                    m.param_id.rstrip("\x00") == "MIS_MAX_DEPTH" and time.monotonic() - killed > 1.0)).param_value
                break
            except LinkTimeout:
                continue
    old_enough = [v for t, v in acked if t <= killed - 1.0]
    assert len(acked) >= 10 and old_enough, acked[:5]      # the flood drops some sets: they are not acked
    assert back is not None
    assert back >= old_enough[-1]            # every change acknowledged 1 s before the kill is on disk
    assert back <= value and (back - 100.0) % 0.5 == 0                  # and it is one that was set


def test_flood_datagrams_are_what_they_say():
    expect = {"param_set": "PARAM_SET", "param_request_list": "PARAM_REQUEST_LIST",
              "request_message": "COMMAND_LONG", "mission_request_list": "MISSION_REQUEST_LIST",
              "heartbeats": "HEARTBEAT"}
    for kind, msg_type in expect.items():
        msgs = []
        for data in datagrams(kind, 100):
            parser = mavlink.MAVLink(None)
            msgs += parser.parse_buffer(data) or []
        assert len(msgs) == 100 and {m.get_type() for m in msgs} == {msg_type}, kind
        if kind == "heartbeats":
            assert len({m.get_srcSystem() for m in msgs}) == 50
    for kind in ("garbage_gcs", "garbage_sim"):
        for data in datagrams(kind, 300):
            parser = mavlink.MAVLink(None)
            parser.robust_parsing = True
            try:
                types = {m.get_type() for m in parser.parse_buffer(data) or []}
            except Exception:            # pymavlink can raise on such bytes: garbage indeed
                continue
            assert all(t == "BAD_DATA" or t.startswith("UNKNOWN") for t in types), types
