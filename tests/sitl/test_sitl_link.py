"""The real `python -m sitl` on loopback: SIM_* parameters over MAVLink on the
monitor link change the sensor stream within one sensor period; a fault
schedule does the same at its times; refused sets echo the old value."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

REPO = Path(__file__).resolve().parents[2]
HIL_BARO = 1 << 9
HIL_GYRO = 0x7 << 3


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Endpoint:
    def __init__(self, srcComponent: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(5.0)
        self.mav = mavlink.MAVLink(None, srcSystem=255 if srcComponent == 190 else 1, srcComponent=srcComponent)

    def recv(self):
        data, addr = self.sock.recvfrom(65535)
        return [m for m in (self.mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"], addr

    def send(self, msg, addr):
        self.sock.sendto(msg.pack(self.mav), addr)


def test_sim_params_and_fault_schedule_over_mavlink(tmp_path):
    faults = tmp_path / "faults.yaml"
    faults.write_text("- {time_s: 4.0, param: SIM_GYR_DROP, value: 1}\n")
    gcs = Endpoint(190)
    ap = Endpoint(1)
    sim_port = free_port()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--sim", f"127.0.0.1:{sim_port}", "--monitor",
         f"127.0.0.1:{gcs.sock.getsockname()[1]}", "--duration", "6", "--faults", str(faults), "--json",
         "--speed", "max"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sim_addr = ("127.0.0.1", sim_port)
        # Wait for sitl's heartbeat on the monitor link: it tells us its monitor address.
        deadline = time.monotonic() + 20
        monitor_addr = None
        while monitor_addr is None and time.monotonic() < deadline:
            ap.send(ap.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0),
                    sim_addr)
            gcs.sock.settimeout(0.5)
            try:
                msgs, addr = gcs.recv()
                if any(m.get_type() == "HEARTBEAT" for m in msgs):
                    monitor_addr = addr
            except TimeoutError:
                pass
        assert monitor_addr, "no heartbeat from sitl"
        gcs.sock.settimeout(5.0)
        # Parameter list over the monitor link.
        gcs.send(gcs.mav.param_request_list_encode(1, 200), monitor_addr)
        values = {}
        while True:
            msgs, _ = gcs.recv()
            for m in msgs:
                if m.get_type() == "PARAM_VALUE":
                    values[m.param_id] = m
            if values and len(values) == next(iter(values.values())).param_count:
                break
        assert {"SIM_BARO_DROP", "SIM_GYR_DROP", "SIM_THR1_EFF", "SIM_CUR_N"} <= set(values)
        assert all(v.param_type == mavlink.MAV_PARAM_TYPE_REAL32 for v in values.values())

        frames = []           # (time_s, fields_updated)
        set_at = None
        refused_echo = None
        statustexts = []
        while True:
            msgs, _ = ap.recv()
            sensor = [m for m in msgs if m.get_type() == "HIL_SENSOR"]
            assert len(sensor) == 1 and msgs[-1].get_type() == "HIL_SENSOR"     # one frame, HIL_SENSOR last
            t_us = sensor[0].time_usec
            frames.append((t_us / 1e6, sensor[0].fields_updated))
            if set_at is None and t_us >= 2_000_000:
                # Set a dropout and a refused value, and wait for both echoes before answering the frame.
                real32 = mavlink.MAV_PARAM_TYPE_REAL32
                gcs.send(gcs.mav.param_set_encode(1, 200, b"SIM_BARO_DROP", 1.0, real32), monitor_addr)
                gcs.send(gcs.mav.param_set_encode(1, 200, b"SIM_BARO_NOISE", 1000.0, real32), monitor_addr)
                echoes = {}
                while len(echoes) < 2:
                    for m in gcs.recv()[0]:
                        if m.get_type() == "PARAM_VALUE":
                            echoes[m.param_id] = m.param_value
                        elif m.get_type() == "STATUSTEXT":
                            statustexts.append(m.text)
                assert echoes["SIM_BARO_DROP"] == 1.0
                refused_echo = echoes["SIM_BARO_NOISE"]
                set_at = t_us / 1e6
            ap.send(ap.mav.hil_actuator_controls_encode(t_us, [0.0] * 16, 0, 0), sim_addr)
            if t_us >= 5_980_000:
                break
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    gcs.sock.settimeout(0.2)
    try:
        while True:
            statustexts += [m.text for m in gcs.recv()[0] if m.get_type() == "STATUSTEXT"]
    except TimeoutError:
        pass
    assert refused_echo == 1.0                                       # refused: the old value echoed
    assert any("refused" in s for s in statustexts)
    baro_period, baro_latency = 1 / 20, 0.02                        # arctic.yaml: 20 Hz, 20 ms
    before = [b for t, b in frames if t < set_at]
    after = [b for t, b in frames if t >= set_at + baro_period + baro_latency]
    assert sum(bool(b & HIL_BARO) for b in before) >= 30            # it was there (20 Hz over 2 s)
    assert after and not any(b & HIL_BARO for b in after)           # and stopped within one period
    # the fault schedule: the gyro drops out at 4 s
    assert all(b & HIL_GYRO for t, b in frames if t < 4.0)
    assert not any(b & HIL_GYRO for t, b in frames if t >= 4.0 + 0.02)
    assert any("SIM_GYR_DROP" in s for s in statustexts)
    assert "SIM_GYR_DROP 0 -> 1" in err and "SIM_BARO_DROP 0 -> 1" in err
