"""Robustness: fuzz both of the autopilot's ports, impair its links, check signing.

The fuzzer (``Fuzzer``) makes datagrams of these kinds, from a seeded
random stream, in equal shares:

- ``random``: random bytes, 0-300 long, sometimes starting with a MAVLink
  start byte (0xFD / 0xFE) so the parser gets past its first check;
- ``truncated``: a well-formed frame cut short;
- ``oversized``: a well-formed frame followed by garbage, or a frame whose
  length byte claims more payload than follows, up to 2 kB;
- ``bad_crc``: a well-formed frame with a checksum byte flipped;
- ``unknown_id``: a MAVLink 2 frame with a message id no dialect has;
- ``hostile``: a well-formed message with hostile values: NaN / inf /
  out-of-range COMMAND_LONG params (arm, set mode, others), SET_MODE with
  unknown modes, PARAM_SET with non-finite values, mission messages with huge
  sequence numbers, guided set-points with NaN (GCS port); HIL_SENSOR,
  ODOMETRY, DISTANCE_SENSOR and HIL_GPS with NaN / inf / absurd fields (sim
  port).

Every hostile message is one the autopilot must refuse: none is a valid
command, so the mode and the armed state must not change.

    python -m tools.bench.robustness [--json] [--frames N]     or     auv bench robustness [--json]

Faults (``fault_detection``): sitl's SIM_* faults on a schedule (``sitl
--faults``): pressure dropout, stuck compass, stuck gyro, accelerometer
dropout, a lost vertical thruster; a fault counts as detected when the
autopilot's fault diagnosis announces it ("Failsafe: ..." STATUSTEXT), with
every failsafe action set to warn so the dive goes on.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import random
import socket
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

KINDS = ("random", "truncated", "oversized", "bad_crc", "unknown_id", "hostile")
NASTY = (math.nan, math.inf, -math.inf, 1e30, -1e30, 3.4e38, -3.4e38)
BENCH_FRAMES_PER_PORT = 100_000
WATCHED_PARAMS = ("DH_DEPTH_M", "DEP_KP", "HDG_KP", "SCHED_LOOP_RATE")   # the fuzzer's PARAM_SET targets


def _hostile_float(rng: random.Random) -> float:
    return rng.choice(NASTY)


class Fuzzer:
    """Seeded datagram generator for one port (``target`` 'gcs' or 'sim')."""

    def __init__(self, target: str, seed: int = 0, system_id: int = 255, component_id: int = 190):
        if target not in ("gcs", "sim"):
            raise ValueError("target is 'gcs' or 'sim'")
        self.target = target
        self.rng = random.Random(f"{seed}:{target}")
        # Impersonate the ground station / sitl (their ids), so the packets reach the handlers.
        sysid, compid = (system_id, component_id) if target == "gcs" else (1, mavlink.MAV_COMP_ID_IMU)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.counts = {k: 0 for k in KINDS}

    # -- well-formed messages ------------------------------------------------
    def _gcs_message(self):
        r, m = self.rng, self.mav
        choice = r.randrange(9)
        nasty = _hostile_float
        if choice == 0:      # arm / disarm with a param1 that is neither 1 nor 0
            return m.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, r.randrange(256),
                                         r.choice([math.nan, math.inf, -math.inf, 2.0, -1.0, 0.5, 1e30]),
                                         *[nasty(r) for _ in range(6)])
        if choice == 1:      # set mode: non-finite flags, or an unknown custom mode
            if r.random() < 0.5:
                p1, p2 = nasty(r), r.choice([2.0, 0.0, 19.0, nasty(r)])
            else:
                p1 = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
                p2 = r.choice([math.nan, math.inf, -math.inf, -1.0, 5.0, 99.0, 1e9, 1e30, 4294967296.0])
            return m.command_long_encode(1, 1, mavlink.MAV_CMD_DO_SET_MODE, r.randrange(256), p1, p2,
                                         *[nasty(r) for _ in range(5)])
        if choice == 2:      # any other command, hostile params (never a real ARM / SET_MODE)
            cmd = r.randrange(65536)
            if cmd in (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_DO_SET_MODE):
                cmd = 65535
            return m.command_long_encode(r.choice([0, 1]), r.choice([0, 1]), cmd, 255,
                                         *[nasty(r) for _ in range(7)])
        if choice == 3:      # the same as COMMAND_INT (x, y are int32)
            cmd = r.randrange(65536)
            return m.command_int_encode(1, 1, r.randrange(256), cmd, 0, 0, *[nasty(r) for _ in range(4)],
                                        r.choice([2**31 - 1, -2**31]), r.choice([2**31 - 1, -2**31]), nasty(r))
        if choice == 4:      # legacy SET_MODE with an unknown custom mode
            return m.set_mode_encode(1, r.randrange(256), r.choice([5, 99, 2**31, 2**32 - 1]))
        if choice == 5:      # parameter set with a non-finite or absurd value
            name = r.choice([b"DH_DEPTH_M", b"DEP_KP", b"HDG_KP", b"SCHED_LOOP_RATE", b"X" * 16,
                             bytes(r.randrange(1, 256) for _ in range(16))])
            return m.param_set_encode(1, 1, name, r.choice(NASTY), r.randrange(256))
        if choice == 6:      # parameter reads with huge indices
            return m.param_request_read_encode(1, 1, b"", r.choice([32767, -32768, 30000]))
        if choice == 7:      # mission protocol with huge sequence numbers / counts
            k = r.randrange(3)
            if k == 0:
                return m.mission_count_encode(1, 1, 65535, r.randrange(256))
            if k == 1:
                return m.mission_item_int_encode(1, 1, 65535, r.randrange(256), r.randrange(65536), 0, 1,
                                                 *[nasty(r) for _ in range(4)], 2**31 - 1, -2**31, nasty(r),
                                                 r.randrange(256))
            return m.mission_set_current_encode(1, 1, 65535)
        # guided set-points with NaN / inf
        return m.set_position_target_local_ned_encode(0, 1, 1, r.randrange(256), r.randrange(65536),
                                                      *[nasty(r) for _ in range(11)])

    def _sim_message(self):
        r, m = self.rng, self.mav
        choice = r.randrange(4)
        nasty = _hostile_float

        def maybe(good: float) -> float:
            return nasty(r) if r.random() < 0.5 else good

        if choice == 0:
            # A sensor frame with hostile fields, stamped in the past or far in the future: it must not
            # fly the vehicle nor stop its clock.
            stamp = r.choice([0, 1, 10**15, 2**64 - 1])
            return m.hil_sensor_encode(stamp, maybe(0.0), maybe(0.0), maybe(-9.81), maybe(0.0), maybe(0.0),
                                       maybe(0.0), maybe(0.2), maybe(0.0), maybe(0.4), nasty(r), nasty(r), nasty(r),
                                       nasty(r), r.choice([0x1FFF, 0xFFFFFFFF, 1 << 9, 0x7]), r.randrange(256))
        if choice == 1:
            nan = math.nan
            return m.odometry_encode(0, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD, nan, nan, nan,
                                     [nan] * 4, nasty(r), maybe(0.0), maybe(0.0), nan, nan, nan, [nan] * 21,
                                     [nasty(r)] + [nan] * 20, r.randrange(256), 0, r.choice([100, -1, 1]))
        if choice == 2:
            return m.distance_sensor_encode(0, 0, 65535, r.choice([0, 65535]), 0, 0,
                                            mavlink.MAV_SENSOR_ROTATION_PITCH_270, 255)
        return m.hil_gps_encode(0, 3, r.choice([2**31 - 1, -2**31, 900000001]), r.choice([2**31 - 1, -2**31]),
                                -2**31, r.choice([0, 1, 65535]), 65535, 65535, -32768, 32767, -32768, 65535, 255, 0, 0)

    def well_formed(self) -> bytes:
        msg = self._gcs_message() if self.target == "gcs" else self._sim_message()
        return msg.pack(self.mav)

    # -- datagrams -------------------------------------------------------------
    def next(self) -> tuple[str, bytes]:
        r = self.rng
        kind = KINDS[r.randrange(len(KINDS))]
        self.counts[kind] += 1
        if kind == "random":
            data = bytearray(r.randbytes(r.randrange(301)))
            if data and r.random() < 0.5:
                data[0] = r.choice([0xFD, 0xFE])
            return kind, bytes(data)
        frame = bytearray(self.well_formed())
        if kind == "truncated":
            return kind, bytes(frame[: r.randrange(1, len(frame))])
        if kind == "oversized":
            if r.random() < 0.5:
                return kind, bytes(frame + r.randbytes(r.randrange(1, 2000)))
            frame[1] = 255                                    # claims 255 payload bytes
            return kind, bytes(frame + r.randbytes(r.randrange(0, 300)))
        if kind == "bad_crc":
            i = len(frame) - 1 - r.randrange(2)
            frame[i] ^= 1 << r.randrange(8)
            return kind, bytes(frame)
        if kind == "unknown_id":
            payload = r.randbytes(r.randrange(1, 64))
            msgid = r.choice([0xFFFFFF, 0xABCDE, 60000, 42424])
            header = bytes([0xFD, len(payload), 0, 0, r.randrange(256), self.mav.srcSystem, self.mav.srcComponent,
                            msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16])
            return kind, header + payload + r.randbytes(2)
        return kind, bytes(frame)


def fuzz(addr: tuple[str, int], fuzzer: Fuzzer, frames: int, max_wall_s: float, pace_every: int = 200,
         on_pause=None, sock: socket.socket | None = None) -> dict:
    """Send up to ``frames`` fuzz datagrams to ``addr`` within ``max_wall_s``; returns what was sent.
    ``on_pause`` is called every ``pace_every`` datagrams (drain telemetry, let the target read).
    ``sock``: send from this socket (another's: it is neither read nor closed), e.g. the sim proxy's
    own, to reach a socket that takes datagrams from its peer only."""
    if not addr[0].startswith("127."):
        raise ValueError("fuzz only loopback addresses")
    borrowed = sock is not None
    if not borrowed:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sock.setblocking(False)
    s = sock
    sent = 0
    t0 = time.monotonic()
    try:
        while sent < frames and time.monotonic() - t0 < max_wall_s:
            _, data = fuzzer.next()
            try:
                s.sendto(data, addr)
            except BlockingIOError:
                time.sleep(0.001)
                continue
            except OSError:
                pass
            sent += 1
            if sent % pace_every == 0:
                if on_pause is not None:
                    on_pause()
                else:
                    time.sleep(0.001)
            # drain whatever the target sends back to us (it learns us as a peer)
            if sent % 64 == 0 and not borrowed:
                try:
                    while s.recv(65535):
                        pass
                except OSError:
                    pass
    finally:
        if not borrowed:
            s.close()
    return {"sent": sent, "wall_s": time.monotonic() - t0, "kinds": dict(fuzzer.counts)}


# -- the campaign -------------------------------------------------------------------
def fuzz_campaign(frames_per_port: int = 3000, seed: int = 0, max_wall_s: float = 60.0) -> dict:
    """Arm, hold depth, fuzz the GCS port then the sim port, and judge the autopilot.

    The autopilot's sim socket takes datagrams from sitl's address only, so the sim-port
    fuzz goes through a transparent UdpProxy on the sim link: the proxy knows its client,
    and the fuzzer sends from the proxy's own socket, as a bad sitl would.
    """
    from tools.gcs import LinkTimeout
    from tools.harness import RigOptions
    from tools.scenario import ProxiedRig, mission_count, param_get
    from tools.udpproxy import Impairment

    opts = RigOptions(params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0}, autopilot_args=["--stats-json"])
    rig = ProxiedRig(opts, sim_link=(Impairment(), Impairment()))
    out: dict = {"frames_per_port": frames_per_port}
    with rig:
        gcs = rig.gcs
        rig.arm_when_ready(timeout_s=60)
        if gcs.set_mode(2) != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError("ALT_HOLD refused")
        rig.run_until(60.0, wall_timeout_s=120)               # settled at 5 m: the fuzz starts from a hold
        before = gcs.wait_message("HEARTBEAT", 5)
        params_before = {n: param_get(gcs, n) for n in WATCHED_PARAMS}
        mission_before = mission_count(gcs)
        gcs_addr = gcs.peers[1]
        sim_addr = rig.sim_proxy.clients()[0]
        t_start = rig.sim_time_s()
        results = {}
        for port, addr, sock in (("gcs", gcs_addr, None), ("sim", sim_addr, rig.sim_proxy.sock)):
            results[port] = fuzz(addr, Fuzzer(port, seed), frames_per_port, max_wall_s,
                                 on_pause=lambda: gcs.poll(0.0), sock=sock)
        t_end = rig.sim_time_s()
        after_error = ""
        try:
            after = gcs.wait_message("HEARTBEAT", 30)          # generous: a loaded CI machine is slow, not dead
            ack = gcs.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2,
                              timeout_s=15, retries=5)
            params_after = {n: param_get(gcs, n) for n in WATCHED_PARAMS}
            mission_after = mission_count(gcs)
        except LinkTimeout as exc:
            after, ack = None, None
            after_error = str(exc)
            params_after, mission_after = {}, None
        try:
            rig.run_until(t_end + 10.0, wall_timeout_s=30)       # the dive goes on after the fuzz
            stalled = False
        except TimeoutError:
            stalled = True
        sys_status = gcs.get("SYS_STATUS")
        alive = rig.autopilot.poll() is None                     # before the rig stops it
        try:
            streaming = gcs.wait_message("ATTITUDE", 3) is not None  # the streams still run
        except LinkTimeout:
            streaming = False
        truth = [s for s in rig.truth if s[0] >= t_start]
    sitl_out = rig.sitl.stdout.read().strip().splitlines()
    try:
        sitl_stats = json.loads(sitl_out[-1]) if sitl_out else {}
    except ValueError:
        sitl_stats = {}
    ap_out = rig.autopilot.stdout.read().strip().splitlines()
    try:
        ap_stats = json.loads(ap_out[-1]) if ap_out else {}
    except ValueError:
        ap_stats = {}
    task_errors = sum(t["errors"] for t in ap_stats.get("tasks", {}).values()) if ap_stats else -1
    out.update({
        "fuzz": results,
        "fuzz_frames": sum(r["sent"] for r in results.values()),
        "crashes": 0 if alive else 1,
        "autopilot_exit_code": rig.autopilot.returncode,
        "stalled_after": stalled,
        "after_error": after_error,
        "heartbeat_after": after is not None,
        "streams_after": streaming,
        "ack_after": ack,
        "mode_before": before.custom_mode, "armed_before": bool(before.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
        "mode_after": after.custom_mode if after else None,
        "armed_after": bool(after.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) if after else None,
        "params_before": params_before, "params_after": params_after,
        "mission_count_before": mission_before, "mission_count_after": mission_after,
        "sim_bad_packets": ap_stats.get("sim_bad_packets"),
        "gcs_bad_packets": ap_stats.get("gcs_bad_packets"),
        "task_errors": task_errors,
        "refused_frames": ap_stats.get("refused_frames"),
        "sys_status_drop_count": sys_status.errors_comm if sys_status else None,
        "max_depth_error_during_fuzz_m": max((abs(d - 5.0) for _, d, _ in truth), default=math.nan),
        "sim_time_during_fuzz_s": t_end - t_start,
        "sitl_bad_packets": sitl_stats.get("bad_packets"),        # non-finite commands sitl refused
        "sitl_stats": sitl_stats,
        "autopilot_stats": ap_stats,
        "stderr_tail": rig.stderr()[-3000:],
    })
    return out


def loss_survival(rates=(0.1, 0.2, 0.3), hold_s: float = 45.0, seed: int = 0) -> list[dict]:
    """Depth hold through loss on both links, both directions: commands retried through the GCS link,
    lockstep timeouts on the sim link; judged over the last 10 s of ``hold_s`` in ALT_HOLD. The
    vehicle starts at the held depth (the calibrated plant takes ~40 s to dive there)."""
    from tools.harness import RigOptions
    from tools.scenario import ProxiedRig, param_set
    from tools.udpproxy import Impairment

    rows = []
    for rate in rates:
        imp = Impairment(loss=rate)
        opts = RigOptions(seed=seed, params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0},
                          sitl_args=["--timeout", "0.005", "--depth", "5.0", "--heading", "90"])
        rig = ProxiedRig(opts, (imp, imp), (imp, imp), proxy_seed=seed)
        row = {"loss": rate}
        try:
            with rig:
                rig.gcs.wait_autopilot(60)
                deadline = time.monotonic() + 60
                while rig.gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=10, retries=20) != 0:
                    if time.monotonic() > deadline:
                        raise TimeoutError("never armed")
                    rig.gcs.poll(0.05)
                mode = rig.gcs.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2,
                                       timeout_s=10, retries=20)
                t_mode = rig.sim_time_s()
                param_ok, _ = param_set(rig.gcs, "DH_HEADING_DEG", 90.0, timeout_s=10, retries=20)
                rig.run_until(t_mode + hold_s, wall_timeout_s=300)
                rig.stop()
                lines = rig.sitl.stdout.read().strip().splitlines()
                stats = json.loads(lines[-1]) if lines else {}
            late = [abs(d - 5.0) for t, d, _ in rig.truth if t >= t_mode + hold_s - 10.0]
            row.update(mode_ack=mode, param_set_ok=param_ok, lockstep_timeouts=stats.get("lockstep_timeouts"),
                       depth_error_max_m=max(late) if late else math.nan)
            row["ok"] = bool(mode == 0 and param_ok and late and row["depth_error_max_m"] <= 0.2)
        except Exception as exc:                                  # a rate that fails is a figure, not a crash
            row.update(ok=False, error=f"{type(exc).__name__}: {exc}")
        rows.append(row)
    return rows


def unsigned_refusal(attempts: int = 20) -> dict:
    """Signing on: unsigned and wrongly signed commands from other stations are refused and counted."""
    from tools.gcs import GroundStation, LinkTimeout
    from tools.harness import Rig, RigOptions

    key = hashlib.sha256(b"auvpilot bench").digest()
    with tempfile.TemporaryDirectory() as tmp:
        keyfile = Path(tmp) / "key"
        keyfile.write_bytes(key)
        rig = Rig(RigOptions(autopilot_args=["--signing-key", str(keyfile), "--stats-json"]))
        acked = 0
        with rig, GroundStation() as intruder:
            m = rig.gcs.mav.signing
            m.secret_key, m.sign_outgoing = key, True
            m.timestamp = int((time.time() - 1420070400) * 100_000)
            m.allow_unsigned_callback = lambda mav, msg_id: True
            rig.gcs.wait_autopilot(60)
            intruder.peers[1] = rig.gcs.peers[1]
            for _ in range(attempts):
                try:
                    intruder.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=0.1, retries=1)
                    acked += 1
                except LinkTimeout:
                    pass
            signed_ok = rig.gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 0) is not None
        lines = rig.autopilot.stdout.read().strip().splitlines()
    signing = json.loads(lines[-1]).get("gcs_signing", {}) if lines else {}
    return {"unsigned_sent": attempts, "unsigned_acked": acked, "unsigned_refused": signing.get("refused", 0),
            "signed_command_answered": signed_ok}


@dataclass(frozen=True)
class Fault:
    """One fault of the campaign: sitl SIM_* changes, undone ``length_s`` later."""

    name: str                 # what the report calls it
    changes: tuple            # ((SIM_* parameter, value while on, value after), ...)
    label: str                # the autopilot's STATUSTEXT label: "Failsafe: <label>" is the detection
    length_s: float = 5.0
    bit: int = 0              # the SYS_STATUS health bit that must clear while it lasts (0: none)


_P = mavlink
# Sensors as in the vehicle file: pressure 20 Hz, compass 30 Hz, IMU 50 Hz, DVL 4 Hz.
FAULTS = (
    Fault("depth sensor stuck", (("SIM_BARO_STUCK", 1, 0),), "depth sensor",
          bit=_P.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    Fault("depth sensor dropout", (("SIM_BARO_DROP", 1, 0),), "depth sensor",
          bit=_P.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    Fault("compass dropout", (("SIM_MAG_DROP", 1, 0),), "compass", bit=_P.MAV_SYS_STATUS_SENSOR_3D_MAG),
    Fault("compass stuck", (("SIM_MAG_STUCK", 1, 0),), "compass", bit=_P.MAV_SYS_STATUS_SENSOR_3D_MAG),
    # The seafloor drops away out of the DVL's 75 m bottom-track range: no bottom lock.
    Fault("DVL loss of lock", (("SIM_FLOOR_M", 200.0, 60.0),), "DVL lost"),
    Fault("DVL dropout", (("SIM_DVL_DROP", 1, 0),), "DVL lost"),
    # Two IMU samples 3 rad/s off (a glitch on the bus): refused by preprocessing, reported.
    Fault("IMU spike", (("SIM_GYR_BIASX", 3.0, 0.0),), "IMU spike", length_s=0.04),
    Fault("gyro stuck", (("SIM_GYR_STUCK", 1, 0),), "IMU", bit=_P.MAV_SYS_STATUS_SENSOR_3D_GYRO),
    Fault("accelerometer dropout", (("SIM_ACC_DROP", 1, 0),), "IMU", bit=_P.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
    # vert_fwd (5th, 1-based) lost: half the heave. The thruster check cannot judge while little
    # force is asked (docs/FAULTS.md): a depth step (to THRUSTER_STEP_M, 0.2 s before) makes it large.
    Fault("one thruster lost", (("SIM_THR5_EFF", 0.0, 1.0),), "thruster", length_s=10.0),
)
THRUSTER_STEP_M = 10.0
HOLD_DEPTH_M = 5.0             # the campaign starts at this depth, holding it in ALT_HOLD
FIRST_FAULT_S = 10.0
GAP_S = 5.0                    # between one fault's end and the next: FS_CLEAR_S (2 s) + margin


def schedule_faults(faults=FAULTS, start_s: float = FIRST_FAULT_S, gap_s: float = GAP_S) -> list[tuple]:
    """[(time_s, Fault)]: one fault at a time, each cleared before the next."""
    out, t = [], start_s
    for f in faults:
        out.append((round(t, 6), f))
        t += f.length_s + gap_s
    return out


# Every failsafe action set to warn, so that the dive goes on and each fault can be timed in turn
# (the defaults cut thrust or surface: docs/FAULTS.md).
WARN_ONLY = {"FS_DEPTH_ACTION": 1, "FS_IMU_ACTION": 1, "FS_COMPASS_ACT": 1, "FS_THR_ACTION": 1, "FS_EKF_ACTION": 1,
             "FS_DVL_ACTION": 1, "FS_GCS_ENABLE": 1, "FS_SIM_ACTION": 1, "FS_SPIKE_ACT": 1, "FS_DMAX_ACTION": 1}
TRUTH_RATE_HZ = 50.0           # ground truth every frame: STATUSTEXTs timed to 0.02 s of simulated time


def _wait_quiet(gcs, predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        gcs.poll(0.01)
    return True


def _link_faults(rig, texts: list, gcs_timeout_s: float, stall_s: float = 1.5) -> list[dict]:
    """The faults the test itself causes, on the wall clock: the ground station stops its heartbeat;
    then sitl stops answering (SIGSTOP for ``stall_s``). Latency: GCS, from the moment the last
    heartbeat was FS_GCS_TIMEOUT old; sim link, from the stop. Both wall seconds (in lockstep the
    simulated time stands still while sitl is stopped)."""
    import os
    import signal

    gcs = rig.gcs
    rows = []
    # -- GCS heartbeat lost
    beat = gcs._heartbeat
    gcs._heartbeat = lambda: None
    gcs.poll(0.0)
    last_beat = gcs._last_heartbeat
    n0 = len(texts)
    deadline = time.monotonic() + gcs_timeout_s + 5.0
    onset = None
    while time.monotonic() < deadline and onset is None:
        gcs.poll(0.01)
        onset = next((w for w, _, text in texts[n0:] if text.startswith("Failsafe: GCS lost")), None)
    gcs._heartbeat = beat
    cleared = onset is not None and _wait_quiet(
        gcs, lambda: any(t.startswith("Cleared: GCS lost") for _, _, t in texts[n0:]), 10.0)
    rows.append({"name": "GCS heartbeat lost", "label": "GCS lost", "clock": "wall", "detected": onset is not None,
                 "latency_s": (onset - last_beat - gcs_timeout_s) if onset is not None else None,
                 "since_last_heartbeat_s": (onset - last_beat) if onset is not None else None,
                 "cleared": bool(cleared), "false_alarms_before": []})
    # -- sim link lost: sitl stops answering
    n0 = len(texts)
    os.kill(rig.sitl.pid, signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        while time.monotonic() - stopped < stall_s:
            gcs.poll(0.01)
    finally:
        os.kill(rig.sitl.pid, signal.SIGCONT)
    onset = next((w for w, _, text in texts[n0:] if text == "Sim link lost"), None)
    restored = _wait_quiet(gcs, lambda: any(t == "Sim link restored" for _, _, t in texts[n0:]), 10.0)
    rows.append({"name": "sim link lost", "label": "Sim link lost", "clock": "wall", "detected": onset is not None,
                 "latency_s": (onset - stopped) if onset is not None else None, "cleared": bool(restored),
                 "false_alarms_before": []})
    return rows


def fault_detection(faults=FAULTS, seed: int = 0, link_faults: bool = True, gcs_timeout_s: float = 5.0) -> dict:
    """Inject sitl SIM_* faults on a schedule (sitl --faults) and time the autopilot's fault diagnosis:
    detection latency = the autopilot's "Failsafe: <label>" STATUSTEXT (arrival, in simulated time from
    ground truth sent every frame) minus the fault's time; also whether the SYS_STATUS health bit of
    that sensor cleared, and whether the diagnosis cleared after the fault ended. Then (``link_faults``)
    the GCS heartbeat and the sim link are cut by the test itself (``_link_faults``, wall clock).
    The depth limit (FS_DEPTH_MAX) is checked from ground truth over the whole run."""
    import yaml

    from tools.harness import Rig, RigOptions
    from tools.scenario import param_set

    timed = schedule_faults(faults)
    schedule = []
    for t, f in timed:
        for name, on, off in f.changes:
            schedule += [{"time_s": t, "param": name, "value": float(on)},
                         {"time_s": round(t + f.length_s, 6), "param": name, "value": float(off)}]
    duration = max(t + f.length_s for t, f in timed) + 6.0
    depth_max_m = 20.0
    step_at = next((t - 0.2 for t, f in timed if f.label == "thruster"), None)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "faults.yaml"
        path.write_text(yaml.safe_dump(schedule))
        rig = Rig(RigOptions(seed=seed,
                             params={"DH_DEPTH_M": HOLD_DEPTH_M, "DH_HEADING_DEG": 90.0, "FS_DEPTH_MAX": depth_max_m,
                                     "FS_GCS_TIMEOUT": gcs_timeout_s, **WARN_ONLY},
                             sitl_args=["--faults", str(path), "--truth-rate", str(TRUTH_RATE_HZ),
                                        "--depth", str(HOLD_DEPTH_M), "--heading", "90"]))
        health: list[tuple[float, int]] = []
        texts: list[tuple[float, float, str]] = []          # (wall, sim, text)
        sim_changes: list[str] = []                         # sitl's own notices of the schedule's changes

        def record(m):
            if m.get_srcComponent() != mavlink.MAV_COMP_ID_AUTOPILOT1:
                if m.get_type() == "STATUSTEXT" and "(fault schedule)" in m.text:
                    sim_changes.append(m.text)
                return
            if m.get_type() == "SYS_STATUS":
                health.append((rig.sim_time_s(), m.onboard_control_sensors_health))
            elif m.get_type() == "STATUSTEXT":
                texts.append((time.monotonic(), rig.sim_time_s(), m.text))

        rig.gcs.handlers.append(record)
        link_rows = []
        with rig:
            rig.arm_when_ready(timeout_s=60)
            rig.gcs.set_mode(2)
            if step_at is not None:
                rig.run_until(step_at, wall_timeout_s=300)
                param_set(rig.gcs, "DH_DEPTH_M", THRUSTER_STEP_M)
            rig.run_until(duration, wall_timeout_s=300)
            if link_faults:
                link_rows = _link_faults(rig, texts, gcs_timeout_s)
            rig.run_until(rig.sim_time_s() + 2.0, wall_timeout_s=60)
            rig.stop()
            out = rig.sitl.stdout.read().strip().splitlines()
    try:
        stats = json.loads(out[-1]) if out else {}
    except ValueError:
        stats = {}
    rows = []
    for i, (t, f) in enumerate(timed):
        end = t + f.length_s
        prev_end = timed[i - 1][0] + timed[i - 1][1].length_s if i else 0.0
        onset = [ts for _, ts, text in texts if t - 0.02 <= ts <= end + 3.0 and text.startswith(f"Failsafe: {f.label}")]
        # any diagnosis between the previous fault's aftermath (its clearing, FS_CLEAR_S + 2 s) and this fault
        false_alarm = [text for _, ts, text in texts if max(prev_end + GAP_S - 2.0, 3.0) <= ts < t - 0.02
                       and text.startswith("Failsafe:")]
        cleared = [ts for _, ts, text in texts if ts > end and text.startswith(f"Cleared: {f.label}")]
        row = {"name": f.name, "time_s": t, "params": [c[0] for c in f.changes], "label": f.label, "clock": "sim",
               "detected": bool(onset), "latency_s": (onset[0] - t) if onset else None, "cleared": bool(cleared),
               "clear_after_s": (cleared[0] - end) if cleared else None, "false_alarms_before": false_alarm}
        if f.bit:
            row["health_bit_cleared"] = any(t <= ts <= end and not h & f.bit for ts, h in health)
        rows.append(row)
    rows += link_rows
    hold = [(ts, d) for ts, d, _ in rig.truth if 3.0 <= ts < (step_at if step_at is not None else duration)]
    detected = [r for r in rows if r["detected"]]
    return {"faults": rows, "faults_injected": len(rows), "faults_detected": len(detected),
            "max_detection_latency_s": max((r["latency_s"] for r in detected), default=0.0),
            "latency_by_fault_s": {r["name"]: (round(r["latency_s"], 3) if r["latency_s"] is not None else None)
                                   for r in rows},
            "max_depth_error_with_faults_m": max((abs(d - HOLD_DEPTH_M) for _, d in hold), default=math.nan),
            "max_depth_m": max((d for _, d, _ in rig.truth), default=math.nan), "depth_limit_m": depth_max_m,
            "statustexts": [f"{ts:.2f} {text}" for _, ts, text in texts],
            "sitl_param_changes": len(sim_changes),
            "lockstep_timeouts": stats.get("lockstep_timeouts"),
            "schedule_changes": len(schedule)}


def no_fault_dive(duration_s: float = 900.0, seed: int = 1) -> dict:
    """A long dive with no fault injected and the default failsafe actions: any "Failsafe:" is a false alarm."""
    from tools.harness import Rig, RigOptions

    rig = Rig(RigOptions(seed=seed, duration_s=duration_s, params={"DH_DEPTH_M": 5.0, "DH_HEADING_DEG": 90.0}))
    with rig:
        rig.arm_when_ready(timeout_s=60)
        rig.gcs.set_mode(2)
        rig.run_until(duration_s, wall_timeout_s=900)
        hb = rig.gcs.get("HEARTBEAT")
    alarms = [t for t in rig.gcs.statustexts if t.startswith(("Failsafe", "Thrust cut", "Sim link lost"))]
    return {"sim_time_s": rig.sim_time_s(), "false_alarms": alarms,
            "armed_at_end": bool(hb and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
            "mode_at_end": hb.custom_mode if hb else None}


def run(frames_per_port: int = BENCH_FRAMES_PER_PORT, loss_rates=(0.1, 0.2, 0.3), seed: int = 0,
        duration_s: float | None = None) -> dict:
    camp = fuzz_campaign(frames_per_port, seed, max_wall_s=max(60.0, frames_per_port / 500.0))
    loss = loss_survival(loss_rates, hold_s=duration_s or 45.0, seed=seed)
    sig = unsigned_refusal()
    faults = fault_detection(seed=seed)
    quiet = no_fault_dive(seed=seed + 1)
    from tools.bench.flood import figures, flood_campaign

    floods = {"lockstep": flood_campaign(seed=seed), "realtime": flood_campaign(realtime=True, seed=seed)}
    flood = figures(floods["lockstep"], floods["realtime"])
    ok = (camp["crashes"] == 0 and camp["heartbeat_after"] and camp["ack_after"] == 0 and camp["task_errors"] == 0
          and camp["mode_after"] == camp["mode_before"] and camp["armed_after"] == camp["armed_before"]
          and camp["params_after"] == camp["params_before"]
          and sig["unsigned_acked"] == 0 and sig["unsigned_refused"] >= sig["unsigned_sent"]
          and faults["faults_detected"] == faults["faults_injected"] and faults["max_detection_latency_s"] <= 1.0
          and faults["max_depth_m"] <= faults["depth_limit_m"] and not quiet["false_alarms"]
          and all(r.get("ok") for r in loss if r["loss"] <= 0.2)                 # the bar: 20 % each way
          and flood["flood_ok"])
    return {
        "fuzz_frames": camp["fuzz_frames"],
        "fuzz_frames_gcs": camp["fuzz"]["gcs"]["sent"],
        "fuzz_frames_sim": camp["fuzz"]["sim"]["sent"],
        "fuzz_rate_frames_s": camp["fuzz_frames"] / max(1e-9, sum(r["wall_s"] for r in camp["fuzz"].values())),
        "crashes": camp["crashes"],
        "task_errors": camp["task_errors"],
        "gcs_bad_packets": camp["gcs_bad_packets"],
        "sim_bad_packets": camp["sim_bad_packets"],
        "sim_refused_frames": camp["refused_frames"],
        "state_unchanged": bool(camp["mode_after"] == camp["mode_before"] and camp["armed_after"] == camp["armed_before"]
                                and camp["params_after"] == camp["params_before"]
                                and camp["mission_count_after"] == camp["mission_count_before"]),
        "max_depth_error_during_fuzz_m": camp["max_depth_error_during_fuzz_m"],
        "faults_injected": faults["faults_injected"],
        "faults_detected": faults["faults_detected"],
        "max_detection_latency_s": faults["max_detection_latency_s"],
        "faults_note": "sitl SIM_* fault schedule, failsafe actions set to warn; detected = the autopilot's "
                       "'Failsafe: <fault>' STATUSTEXT, latency in simulated time (0.02 s resolution); GCS heartbeat "
                       "and sim link cut by the bench, latency in wall time (GCS: past FS_GCS_TIMEOUT)",
        "latency_by_fault_s": faults["latency_by_fault_s"],
        "faults": faults["faults"],
        "max_depth_m_with_faults": faults["max_depth_m"],
        "depth_limit_m": faults["depth_limit_m"],
        "no_fault_dive_s": quiet["sim_time_s"],
        "no_fault_false_alarms": quiet["false_alarms"],
        "max_depth_error_with_faults_m": faults["max_depth_error_with_faults_m"],
        "loss_rates_survived": [r["loss"] for r in loss if r.get("ok")],
        "loss": loss,
        "unsigned_refused": sig["unsigned_refused"],
        "unsigned_acked": sig["unsigned_acked"],
        **flood,
        "floods": floods,
        "ok": bool(ok),
    }


def print_human(result: dict, out=sys.stdout) -> None:
    print(f"fuzz: {result['fuzz_frames']} frames (gcs {result['fuzz_frames_gcs']}, sim {result['fuzz_frames_sim']}) "
          f"at {result['fuzz_rate_frames_s']:.0f} frames/s; crashes {result['crashes']}, task errors "
          f"{result['task_errors']}; dropped and counted: gcs {result['gcs_bad_packets']}, sim "
          f"{result['sim_bad_packets']}; mode/armed unchanged: {result['state_unchanged']}; worst depth error "
          f"while fuzzed {result['max_depth_error_during_fuzz_m']:.3f} m", file=out)
    print(f"faults: injected {result['faults_injected']}, detected {result['faults_detected']}, max detection "
          f"latency {result['max_detection_latency_s']:.2f} s; worst depth error with faults "
          f"{result['max_depth_error_with_faults_m']:.3f} m ({result['faults_note']})", file=out)
    for f in result["faults"]:
        lat = f"detected after {f['latency_s']:.2f} s ({f['clock']})" if f["latency_s"] is not None else "NOT detected"
        rec = "cleared" if f["cleared"] else "not cleared"
        print(f"  {f['name']} ({f['label']}): {lat}, {rec}", file=out)
    print(f"no-fault dive of {result['no_fault_dive_s']:.0f} s: {len(result['no_fault_false_alarms'])} false alarms",
          file=out)
    for r in result["loss"]:
        extra = r.get("error") or (f"depth error {r['depth_error_max_m']:.3f} m, {r['lockstep_timeouts']} "
                                   f"lockstep timeouts, mode ack {r['mode_ack']}")
        print(f"loss {r['loss']:.0%} each way on both links: {'survived' if r.get('ok') else 'FAILED'} ({extra})",
              file=out)
    print(f"signing: {result['unsigned_refused']} unsigned refused, {result['unsigned_acked']} answered", file=out)
    from tools.bench.flood import print_campaign as print_floods

    for clock in ("lockstep", "realtime"):
        print_floods(result["floods"][clock], out)
    print("PASS" if result["ok"] else "FAIL", file=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.bench.robustness", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--frames", type=int, default=BENCH_FRAMES_PER_PORT, help="fuzz datagrams per port")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    result = run(frames_per_port=args.frames, seed=args.seed)
    print_human(result, sys.stdout)
    if args.json:
        print(json.dumps(result))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
