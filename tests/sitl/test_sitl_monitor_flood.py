"""The real `python -m sitl` in lockstep with a flood on its monitor port: the physics keeps stepping
(the monitor is served after the sim link, within a budget), list requests are coalesced, and the
parameter list still arrives whole."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools.bench.flood import start_sender

# Under pytest-xdist this module runs with no other test beside it: the flood sender's rate is wall-clock.
pytestmark = pytest.mark.alone

REPO = Path(__file__).resolve().parents[2]
SITL_COMPONENT = 200


def _socket():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.5)
    return s


def test_a_monitor_flood_does_not_stop_the_physics():
    gcs, ap = _socket(), _socket()
    sim_port = _socket()
    sim_addr = sim_port.getsockname()
    sim_port.close()
    mav_ap = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav_gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--sim", f"127.0.0.1:{sim_addr[1]}", "--monitor",
         f"127.0.0.1:{gcs.getsockname()[1]}", "--duration", "60", "--json", "--speed", "max"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        monitor_addr = None
        deadline = time.monotonic() + 30
        while monitor_addr is None:          # sitl's monitor address: its heartbeat's source
            assert time.monotonic() < deadline, "no heartbeat from sitl"
            ap.sendto(mav_ap.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, 0, 0, 0, 0).pack(mav_ap), sim_addr)
            try:
                data, addr = gcs.recvfrom(65535)
                if any(m.get_type() == "HEARTBEAT" for m in mav_gcs.parse_buffer(data) or []):
                    monitor_addr = addr
            except TimeoutError:
                pass
        request_list = mav_gcs.param_request_list_encode(1, SITL_COMPONENT).pack(mav_gcs)

        def answer_frames(seconds, flood):
            """Answer every frame as the autopilot would; ask for the parameter list between frames."""
            frames = 0
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                if flood:
                    for _ in range(10):
                        flooder.sendto(request_list, monitor_addr)
                try:
                    data, _ = ap.recvfrom(65535)
                except TimeoutError:
                    continue
                sensor = [m for m in mav_ap.parse_buffer(data) or [] if m.get_type() == "HIL_SENSOR"]
                if sensor:
                    frames += 1
                    ap.sendto(mav_ap.hil_actuator_controls_encode(sensor[0].time_usec, [0.0] * 16, 0, 0)
                              .pack(mav_ap), sim_addr)
            return frames

        garbage = start_sender(monitor_addr, "garbage_gcs", 3.0)     # at full rate, its own process
        flooded = answer_frames(3.0, flood=True)
        garbage.wait(timeout=30)
        # Every value of the list arrives, once per list (coalesced requests never restart it).
        values, counts = {}, set()
        gcs.settimeout(0.05)
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            answer_frames(0.05, flood=False)
            try:
                while True:
                    data, _ = gcs.recvfrom(65535)
                    for m in mav_gcs.parse_buffer(data) or []:
                        if m.get_type() == "PARAM_VALUE":
                            values[m.param_id] = values.get(m.param_id, 0) + 1
                            counts.add(m.param_count)
            except TimeoutError:
                pass
        proc.terminate()
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        for s in (gcs, ap, flooder):
            s.close()
    stats = json.loads(out.strip().splitlines()[-1])
    # 3 s of garbage at full rate and list requests: the physics went on (an unbounded monitor read
    # steps almost none), and the budget is what held the flood back.
    assert flooded >= 100, flooded
    assert len(counts) == 1 and len(values) == counts.pop()          # the whole list arrived
    assert max(values.values()) <= min(values.values()) + 1          # whole lists, one at a time
    assert stats["param_lists_coalesced"] > 100 and stats["monitor_deferred"] > 0, json.dumps(stats)
