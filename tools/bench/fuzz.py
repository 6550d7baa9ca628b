"""Fuzzing both of the autopilot's ports: does it survive, refuse, count, and change nothing?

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
"""

from __future__ import annotations

import math
import random
import socket
import time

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
    from tools.harness import ProxiedRig, RigOptions
    from tools.mavclient import NoVehicle, Refused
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
        params_before, mission_before = _vehicle_state(gcs)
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
            params_after, mission_after = _vehicle_state(gcs)
        except (NoVehicle, Refused) as exc:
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
        except NoVehicle:
            streaming = False
        truth = [s for s in rig.truth if s[0] >= t_start]
    sitl_stats, ap_stats = rig.child_json("sitl"), rig.child_json("autopilot")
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
        "gcs_dropped": ap_stats.get("gcs_rx_dropped"),           # by the kernel or the intake's budget, counted
        "sim_dropped": ap_stats.get("sim_rx_dropped"),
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
    out["failures"] = campaign_failures(out, frames_per_port)
    return out


def _vehicle_state(gcs) -> tuple[dict, int]:
    """The watched parameters and the mission's size, read through the ground-station client."""
    with gcs.client() as c:
        return ({n: c.param_get(n, timeout_s=3.0, retries=5) for n in WATCHED_PARAMS},
                c.mission_count(timeout_s=1.0, retries=4))


def campaign_failures(c: dict, frames_per_port: int) -> list[str]:
    """Every check the fuzz campaign must pass (the bench's ``ok`` and its test's alike)."""
    checks = {
        "the autopilot crashed": c["crashes"] == 0,
        f"no heartbeat after the fuzz ({c['after_error']})": c["heartbeat_after"],
        "the simulation stalled after the fuzz": not c["stalled_after"],
        "the telemetry streams stopped": c["streams_after"],
        f"a valid command was not accepted after the fuzz (ack {c['ack_after']})":
            c["ack_after"] == mavlink.MAV_RESULT_ACCEPTED,
        f"{c['task_errors']} task errors": c["task_errors"] == 0,
        "not holding depth armed before the fuzz": (c["mode_before"], c["armed_before"]) == (2, True),
        "the mode or the armed state changed": (c["mode_after"], c["armed_after"]) == (c["mode_before"],
                                                                                      c["armed_before"]),
        "a parameter changed": c["params_after"] == c["params_before"],
        "the mission changed": c["mission_count_after"] == c["mission_count_before"] == 0,
        f"sitl refused {c['sitl_bad_packets']} non-finite commands": c["sitl_bad_packets"] == 0,
        f"depth error {c['max_depth_error_during_fuzz_m']:.3f} m > 0.2 m during the fuzz":
            c["max_depth_error_during_fuzz_m"] <= 0.2,
        "not every datagram was sent": all(r["sent"] == frames_per_port for r in c["fuzz"].values()),
        # at least the bad-CRC and truncated frames (a third of them) are dropped and counted, on both ports:
        # refused by the parser, or dropped unread (a loaded machine's kernel drops part of the burst)
        f"too few bad packets counted (gcs {c['gcs_bad_packets']} + {c['gcs_dropped']} dropped, "
        f"sim {c['sim_bad_packets']} + {c['sim_dropped']} dropped)":
            min((c["gcs_bad_packets"] or 0) + (c["gcs_dropped"] or 0),
                (c["sim_bad_packets"] or 0) + (c["sim_dropped"] or 0)) >= frames_per_port // 10,
        "SYS_STATUS counts no dropped packet": (c["sys_status_drop_count"] or 0) > 0,
        # forged sensor frames stamped in the past or far in the future are refused, not flown
        f"only {c['refused_frames']} forged sensor frames refused": (c["refused_frames"] or 0) > 10,
    }
    return [what for what, ok in checks.items() if not ok]
