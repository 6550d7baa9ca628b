"""Link impairment: tools/udpproxy.py on its own, then between the processes."""

import json
import socket
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools.harness import REPO, ProxiedRig, RigOptions
from tools.mavclient import Refused, waypoints
from tools.udpproxy import Impairment, UdpProxy


def _sock():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    return s


def _collect(sock, until_quiet_s=0.3):
    got = []
    sock.settimeout(until_quiet_s)
    while True:
        try:
            got.append(sock.recvfrom(65535)[0])
        except TimeoutError:
            return got


def _send_through(imp: Impairment, n: int, seed: int, down: Impairment | None = None):
    """n numbered datagrams client -> proxy -> server; returns (what arrived in order, stats)."""
    server, client = _sock(), _sock()
    with UdpProxy(("127.0.0.1", 0), server.getsockname(), imp, down, seed=seed, max_wall_s=30) as proxy:
        got = []
        for i in range(n):
            client.sendto(i.to_bytes(4, "big"), proxy.address)
            if i % 100 == 99:                # drain as we go: a full receive buffer would lose datagrams too
                got += _collect(server, 0.05)
        got = [int.from_bytes(d, "big") for d in got + _collect(server)]
        stats = proxy.stats()
    server.close()
    client.close()
    return got, stats


def test_loss_is_seeded_and_near_its_rate():
    got1, s1 = _send_through(Impairment(loss=0.2), 2000, seed=7)
    got2, _ = _send_through(Impairment(loss=0.2), 2000, seed=7)
    got3, _ = _send_through(Impairment(loss=0.2), 2000, seed=8)
    assert got1 == got2                      # same seed, same datagrams dropped
    assert got1 != got3
    assert s1["up"]["received"] == 2000 and s1["up"]["dropped"] == 2000 - len(got1)
    assert 0.16 < s1["up"]["dropped"] / 2000 < 0.24


def test_duplicate_and_reorder_are_counted_and_visible():
    got, s = _send_through(Impairment(dup=0.1, reorder=0.1), 1000, seed=3)
    assert s["up"]["dropped"] == 0
    assert len(got) == 1000 + s["up"]["duplicated"] and s["up"]["duplicated"] > 50
    assert set(got) == set(range(1000))
    inversions = sum(1 for a, b in zip(got, got[1:], strict=False) if b < a)
    assert s["up"]["reordered"] > 50 and inversions >= s["up"]["reordered"] // 2


def test_replies_come_back_to_their_client_with_the_down_impairment():
    server, a, b = _sock(), _sock(), _sock()
    with UdpProxy(("127.0.0.1", 0), server.getsockname(), Impairment(), Impairment(loss=1.0), seed=1) as proxy:
        a.sendto(b"from a", proxy.address)
        b.sendto(b"from b", proxy.address)
        seen = {}
        for _ in range(2):
            data, addr = server.recvfrom(100)
            seen[data] = addr
        assert seen[b"from a"] != seen[b"from b"]          # one upstream socket per client
        server.sendto(b"reply", seen[b"from a"])
        assert _collect(a, 0.2) == []                       # the down direction loses everything
        assert proxy.stats()["down"]["dropped"] == 1
    with UdpProxy(("127.0.0.1", 0), server.getsockname(), seed=1) as proxy:
        a.sendto(b"again", proxy.address)
        data, addr = server.recvfrom(100)
        server.sendto(b"reply", addr)
        assert _collect(a, 0.5) == [b"reply"]
    for s in (server, a, b):
        s.close()


def test_the_proxy_stops_by_itself():
    server, client = _sock(), _sock()
    proxy = UdpProxy(("127.0.0.1", 0), server.getsockname(), max_datagrams=5, max_wall_s=20).start()
    for _i in range(20):
        client.sendto(b"x", proxy.address)
    proxy._thread.join(timeout=10)
    assert not proxy._thread.is_alive() and proxy.stop_reason == "max_datagrams"
    assert proxy.stats()["up"]["received"] == 5
    proxy.close()
    proxy = UdpProxy(("127.0.0.1", 0), server.getsockname(), max_wall_s=0.2).start()
    proxy._thread.join(timeout=10)
    assert proxy.stop_reason == "max_wall_s"
    proxy.close()
    server.close()
    client.close()


def test_command_line_forwards_and_prints_counts():
    server, client = _sock(), _sock()
    listen = _sock()
    port = listen.getsockname()[1]
    listen.close()
    p = subprocess.Popen([sys.executable, "-m", "tools.udpproxy", "--listen", f"127.0.0.1:{port}",
                          "--target", f"127.0.0.1:{server.getsockname()[1]}", "--loss", "0,0", "--delay-ms", "5",
                          "--seed", "4", "--idle-s", "1.0", "--json"], cwd=REPO, stdout=subprocess.PIPE, text=True)
    got = []
    for _ in range(50):
        client.sendto(b"hello", ("127.0.0.1", port))
        try:
            got.append(server.recvfrom(100)[0])
            break
        except TimeoutError:
            continue
    out, _ = p.communicate(timeout=20)
    import json
    stats = json.loads(out.strip().splitlines()[-1])
    assert got == [b"hello"] and stats["up"]["forwarded"] >= 1 and stats["up"]["delayed"] >= 1
    assert stats["stop_reason"] == "idle_s"
    server.close()
    client.close()


def test_refuses_non_loopback_and_bad_rates():
    with pytest.raises(ValueError):
        UdpProxy(("0.0.0.0", 0), ("127.0.0.1", 9))
    with pytest.raises(ValueError):
        Impairment(loss=1.5)


# -- between the processes ------------------------------------------------------
DIVE = {"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0}


def _sitl_stats(rig) -> dict:
    rig.stop()                                   # sitl prints its JSON statistics on SIGTERM
    lines = rig.sitl.stdout.read().strip().splitlines()
    return json.loads(lines[-1])


def test_depth_hold_survives_20_percent_loss_on_the_sim_link():
    loss = Impairment(loss=0.2)
    # A short sitl reply timeout: each lost datagram costs 5 ms of wall time, not 0.5 s.
    opts = RigOptions(params=DIVE, sitl_args=["--timeout", "0.005"])
    rig = ProxiedRig(opts, (loss, loss), None, proxy_seed=11)
    with rig:
        rig.arm_when_ready(timeout_s=60)
        mode = rig.gcs.set_mode(2, timeout_s=5)
        # Judged from the moment ALT_HOLD began (the sim runs on while the ground station works).
        t_mode = rig.sim_time_s()
        rig.run_until(t_mode + 75.0, wall_timeout_s=180)      # the calibrated heave dives at ~0.14 m/s
        stats = _sitl_stats(rig)
    assert mode == mavlink.MAV_RESULT_ACCEPTED
    assert stats["sim_time_s"] >= t_mode + 75.0 - 0.1                                 # the run went on
    assert stats["lockstep_timeouts"] > 100                                           # counted, not stalled
    link = rig.link_stats()["sim"]
    assert link["up"]["dropped"] > 100 and link["down"]["dropped"] > 100
    late = [d for t, d, _ in rig.truth if t >= t_mode + 60.0]
    assert len(late) >= 140 and max(abs(d - 5.0) for d in late) <= 0.2
    assert stats["bad_packets"] == 0


def test_commands_params_and_missions_get_through_20_percent_loss_on_the_gcs_link():
    loss = Impairment(loss=0.2)
    rig = ProxiedRig(RigOptions(duration_s=30.0, params=DIVE), None, (loss, loss), proxy_seed=5)
    with rig:
        gcs = rig.gcs
        gcs.wait_autopilot(60)
        deadline = time.monotonic() + 30
        while gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=5, retries=10) != 0:
            assert time.monotonic() < deadline, "never armed"
            gcs.poll(0.05)
        mode = gcs.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2,
                           timeout_s=5, retries=10)
        with gcs.client() as client:
            stored = client.param_set("DH_DEPTH_M", 4.0, timeout_s=5, retries=10)
            with pytest.raises(Refused, match="refused"):
                client.param_set("DH_DEPTH_M", -3.0, timeout_s=5, retries=10)            # out of range
            value = client.param_get("DH_DEPTH_M", timeout_s=5, retries=10)
            client.mission_upload(waypoints(8), timeout_s=0.5, retries=40)    # Refused unless ACCEPTED
            count = client.mission_count(timeout_s=0.5, retries=10)
        rig.run_until(30.0, wall_timeout_s=120)
        stats = rig.wait_sitl(timeout_s=120)
        hb = gcs.wait_message("HEARTBEAT", 15)                   # generous: a loaded machine is slow
    assert mode == mavlink.MAV_RESULT_ACCEPTED
    assert hb.custom_mode == 2 and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert stored == value == pytest.approx(4.0)
    assert count == 8
    link = rig.link_stats()["gcs"]
    assert link["up"]["dropped"] > 10 and link["down"]["dropped"] >= 1
    assert stats["lockstep_timeouts"] == 0


def test_a_send_nobody_can_take_is_counted_not_raised():
    """Both processes' sockets (and the proxy's) keep going when a peer cannot take a datagram."""
    from autopilot.links.udp import MavlinkUdp
    from sitl.server import UdpPeerSocket
    bad = ("127.0.0.1", 0)                                  # port 0: every sendto fails
    link = MavlinkUdp(("127.0.0.1", 0), [bad])
    for _ in range(3):
        link.send(link.mav.heartbeat_encode(0, 0, 0, 0, 0))
    sim = UdpPeerSocket(("127.0.0.1", 0), [bad])
    sim.send_bytes(b"\xfd")
    assert link.send_errors == 3 and sim.send_errors == 1
    link.sock.close()
    sim.sock.close()
