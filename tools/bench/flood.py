"""Floods: a misbehaving ground station against the vehicle holding 5 m in ALT_HOLD.

One sender process on loopback sends valid MAVLink (or garbage) as fast as it
can, for a bounded time and count, at the autopilot's ground-station port or
at its sim-link socket. Kinds (``KINDS``):

- ``param_set``: PARAM_SET of MIS_TIMEOUT, two values in turn (every one accepted,
  echoed, and marks the parameter file for a save);
- ``param_request_list``: PARAM_REQUEST_LIST;
- ``request_message``: COMMAND_LONG MAV_CMD_REQUEST_MESSAGE (AUTOPILOT_VERSION);
- ``mission_request_list``: MISSION_REQUEST_LIST;
- ``none``: nothing (the baseline window, measured in the same run);
- ``heartbeats``: GCS heartbeats from 50 systems (ids 200-249);
- ``garbage_gcs`` / ``garbage_sim``: random bytes, truncated, bad-CRC and unknown-id
  frames (``tools.bench.fuzz.Fuzzer``) at the GCS port / the sim socket.

Per flood (``flood_campaign``): the autopilot's cycle count over the flood from its
``--stats-json`` figures (snapshots on SIGUSR1), false failsafes (any "Failsafe:" /
"Thrust cut" / "Sim link lost" STATUSTEXT), the depth deviation on ground truth,
the time from the flood's end until a PARAM_REQUEST_READ is answered, and the
autopilot's resident memory growth.

Cycle ratio: in real time, cycles / (flood wall time x loop rate). In lockstep
the plant waits for every reply, so a starved autopilot shows as frames sitl had
to send again (each after its lockstep timeout): cycles / (cycles + re-sent frames
the autopilot saw, ``duplicate_frames``); the lockstep rate (cycles per wall second)
is reported beside it.

    auv bench flood [--realtime] [--seconds S] [--kinds a,b] [--json]   (also in auv bench robustness)
    python -m tools.bench.flood send --kind KIND --to 127.0.0.1:PORT --seconds S [--max N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from tools.bench.faults import announces
from tools.udpproxy import parse_address

KINDS = ("none", "param_set", "param_request_list", "request_message", "mission_request_list", "heartbeats",
         "garbage_gcs", "garbage_sim")
FLOOD_PARAM = "MIS_TIMEOUT"          # harmless to the hold: the mission upload's re-request timeout
FLOOD_VALUES = (1.5, 2.0)
HOLD_DEPTH_M = 5.0
MAX_DATAGRAMS = 5_000_000            # the sender's bound besides its time
FAILSAFE_PREFIXES = ("Failsafe", "Thrust cut", "Sim link lost")   # any alarm at all
GCS_LOST = "GCS lost"                # its label, counted apart: see flood_campaign
TARGETS = {"cycle_ratio_realtime": 0.98, "cycle_ratio_lockstep": 1.0, "depth_dev_m": 0.1, "recovery_s": 0.5,
           "memory_mb": 10.0}


def datagrams(kind: str, n: int = 512, seed: int = 0) -> list[bytes]:
    """``n`` datagrams of one flood kind (sequence numbers run on, as a real sender's do)."""
    if kind.startswith("garbage_"):
        from tools.bench.fuzz import Fuzzer

        fz = Fuzzer(kind.split("_", 1)[1], seed)
        out = []
        while len(out) < n:
            k, data = fz.next()
            if k in ("random", "truncated", "bad_crc", "unknown_id"):    # nothing in them parses
                out.append(data)
        return out
    if kind == "heartbeats":
        senders = [mavlink.MAVLink(None, srcSystem=200 + i, srcComponent=190) for i in range(50)]
        return [senders[i % 50].heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                .pack(senders[i % 50]) for i in range(n)]
    m = mavlink.MAVLink(None, srcSystem=254, srcComponent=190)
    out = []
    for i in range(n):
        if kind == "param_set":
            msg = m.param_set_encode(1, 1, FLOOD_PARAM.encode(), FLOOD_VALUES[i % 2], mavlink.MAV_PARAM_TYPE_REAL32)
        elif kind == "param_request_list":
            msg = m.param_request_list_encode(1, 1)
        elif kind == "request_message":
            msg = m.command_long_encode(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                        mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
        elif kind == "mission_request_list":
            msg = m.mission_request_list_encode(1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
        else:
            raise ValueError(f"unknown flood kind {kind!r}; have {', '.join(KINDS)}")
        out.append(msg.pack(m))
    return out


def send_flood(addr: tuple[str, int], kind: str, seconds: float, max_datagrams: int = MAX_DATAGRAMS) -> dict:
    """Send ``kind`` to ``addr`` as fast as one socket can, for ``seconds`` or ``max_datagrams``."""
    if not addr[0].startswith("127."):
        raise ValueError("floods go to loopback addresses only")
    if kind == "none":
        time.sleep(seconds)
        return {"kind": kind, "sent": 0, "send_errors": 0, "wall_s": seconds, "rate_per_s": 0.0}
    pool = datagrams(kind)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    sent = errors = 0
    t0 = time.monotonic()
    end = t0 + seconds
    try:
        while sent < max_datagrams:
            for data in pool:
                try:
                    s.sendto(data, addr)
                except OSError:                   # ICMP unreachable from an earlier datagram, buffer full
                    errors += 1
            sent += len(pool)
            if time.monotonic() >= end:
                break
    finally:
        s.close()
    wall = time.monotonic() - t0
    return {"kind": kind, "sent": sent, "send_errors": errors, "wall_s": wall, "rate_per_s": sent / wall}


def start_sender(addr: tuple[str, int], kind: str, seconds: float) -> subprocess.Popen:
    """The sender in its own process (its own interpreter: the bench's ground station keeps polling)."""
    from tools.harness import REPO

    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.Popen([sys.executable, "-m", "tools.bench.flood", "send", "--kind", kind,
                             "--to", f"{addr[0]}:{addr[1]}", "--seconds", str(seconds)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, text=True)


def udp_ports_of(pid: int) -> list[int]:
    """The local UDP ports process ``pid`` has bound (Linux /proc): finds the autopilot's sim socket."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    ports = []
    with open("/proc/net/udp") as fh:
        next(fh)
        for line in fh:
            f = line.split()
            if f[9] in inodes:
                ports.append(int(f[1].split(":")[1], 16))
    return ports


def cpu_s(pid: int) -> float:
    """User + system CPU seconds the process has used (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


class StatsReader:
    """The autopilot's --stats-json figures on demand: SIGUSR1 makes it print one line."""

    def __init__(self, rig):
        self.rig = rig
        self.lines: list[dict] = []

    def snapshot(self, timeout_s: float = 30.0) -> dict:
        import select

        p = self.rig.autopilot
        os.kill(p.pid, signal.SIGUSR1)
        wall = time.monotonic()
        deadline = wall + timeout_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([p.stdout], [], [], 0.05)
            self.rig.gcs.poll(0.0)
            if ready:
                line = p.stdout.readline()
                try:
                    stats = json.loads(line)
                except ValueError:
                    continue
                stats["wall_s"] = wall
                self.lines.append(stats)
                return stats
        raise TimeoutError(f"the autopilot printed no statistics (exit status {p.poll()})")


def _recovery_s(gcs, t_end: float, limit_s: float = 10.0) -> float:
    """Seconds from the flood's end until a PARAM_REQUEST_READ is answered (each try waits 0.05 s)."""
    from tools.gcs import AUTOPILOT_COMPONENT, LinkTimeout

    while time.monotonic() - t_end < limit_s:
        gcs.send(gcs.mav.param_request_read_encode(1, AUTOPILOT_COMPONENT, b"DH_DEPTH_M", -1))
        try:
            gcs.wait_message("PARAM_VALUE", 0.05, condition=lambda m: m.param_id.rstrip("\x00") == "DH_DEPTH_M")
            return time.monotonic() - t_end
        except LinkTimeout:
            continue
    return math.inf


def flood_campaign(kinds=KINDS, seconds: float = 10.0, realtime: bool = False, gap_s: float = 3.0,
                   seed: int = 0) -> dict:
    """Hold 5 m in ALT_HOLD and flood once per kind, one after the other; figures per kind."""
    from tools.harness import Rig, RigOptions

    # sitl --timeout 5 (lockstep): a frame re-sent means the autopilot did not answer for 5 s of wall
    # time (the flood starving it did so for the whole flood), not that a shared machine paused it.
    opts = RigOptions(seed=seed, realtime=realtime, params={"DH_DEPTH_M": HOLD_DEPTH_M, "DH_HEADING_DEG": 90.0},
                      sitl_args=["--depth", str(HOLD_DEPTH_M), "--heading", "90", "--timeout", "5"],
                      autopilot_args=["--stats-json"])
    rows = []
    with Rig(opts) as rig:
        gcs = rig.gcs
        texts: list[tuple[float, str]] = []
        gcs.handlers.append(lambda m: texts.append((time.monotonic(), m.text))
                            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == 1 else None)
        rig.arm_when_ready(timeout_s=60)
        if gcs.set_mode(2) != mavlink.MAV_RESULT_ACCEPTED:
            raise RuntimeError("ALT_HOLD refused")
        rig.run_until(rig.sim_time_s() + 5.0, wall_timeout_s=60)
        stats = StatsReader(rig)
        gcs_addr = gcs.peers[1]
        sim_ports = [p for p in udp_ports_of(rig.autopilot.pid) if p != gcs_addr[1]]
        rate_hz = 50.0
        for kind in kinds:
            addr = ("127.0.0.1", sim_ports[0]) if kind == "garbage_sim" else gcs_addr
            mem0 = rss_mb(rig.autopilot.pid)
            s0 = stats.snapshot()
            cpu0 = cpu_s(rig.autopilot.pid)
            sim0 = rig.sim_time_s()
            n_texts = len(texts)
            sender = start_sender(addr, kind, seconds)
            while sender.poll() is None:
                gcs.poll(0.02)
            t_end = time.monotonic()
            s1 = stats.snapshot()
            cpu1 = cpu_s(rig.autopilot.pid)
            sim1 = rig.sim_time_s()
            sent = json.loads(sender.stdout.read().strip().splitlines()[-1])
            recovery = _recovery_s(gcs, t_end)
            mem1 = rss_mb(rig.autopilot.pid)
            truth = [d for t, d, _ in rig.truth if sim0 <= t <= sim1 + 1.0]
            cycles = s1["ticks"] - s0["ticks"]
            wall = s1["wall_s"] - s0["wall_s"]
            resent = s1["duplicate_frames"] - s0["duplicate_frames"]
            ratio = cycles / (wall * rate_hz) if realtime else cycles / max(1, cycles + resent)
            alarms = [t for w, t in texts[n_texts:] if t.startswith(FAILSAFE_PREFIXES)]
            # GCS lost is apart: the flood fills the socket, and the kernel drops the real station's
            # heartbeats with the flood's datagrams (a true loss of that station's link), and on a
            # loaded machine the bench's own heartbeat can be late by seconds (seen in "none" windows).
            false = [t for t in alarms if not announces(t, GCS_LOST)]
            row = {"kind": kind, "sent": sent["sent"], "send_rate_per_s": sent["rate_per_s"], "wall_s": wall,
                   "cycles": cycles, "resent_frames": resent, "cycle_ratio": ratio,
                   "lockstep_cycles_per_s": cycles / wall if not realtime else None,
                   "sim_s": sim1 - sim0, "false_failsafes": false,
                   "gcs_lost": len(alarms) - len(false),
                   "depth_dev_m": max((abs(d - HOLD_DEPTH_M) for d in truth), default=math.nan),
                   "recovery_s": recovery, "memory_growth_mb": mem1 - mem0,
                   "autopilot_cpu_pct": 100.0 * (cpu1 - cpu0) / wall,
                   "tasks_max_us": {n: t["max_us"] for n, t in s1["tasks"].items()},
                   # .get: the same bench measures builds from before these counters existed
                   "counters": {k: s1.get(k, 0) - s0.get(k, 0) for k in (
                       "gcs_bad_packets", "sim_bad_packets", "gcs_rx_dropped", "sim_rx_dropped",
                       "gcs_requests_unanswered", "gcs_texts_suppressed", "param_lists_coalesced")},
                   "gcs_rx": {k: s1.get("gcs_rx", {}).get(k, 0) - s0.get("gcs_rx", {}).get(k, 0)
                              for k in ("handled", "dropped", "kernel_drops", "exhausted_cycles")}}
            rows.append(row)
            t_gap = time.monotonic() + gap_s
            while time.monotonic() < t_gap:
                gcs.poll(0.05)
        hb = gcs.get("HEARTBEAT")
        armed = bool(hb and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    return {"realtime": realtime, "seconds": seconds, "floods": rows, "armed_at_end": armed,
            "flood_cycle_ratio_min": min(r["cycle_ratio"] for r in rows),
            "flood_false_failsafes": sum(len(r["false_failsafes"]) for r in rows),
            "flood_gcs_lost": sum(r["gcs_lost"] for r in rows),
            "flood_depth_dev_m": max(r["depth_dev_m"] for r in rows),
            "flood_recovery_s": max(r["recovery_s"] for r in rows),
            "flood_memory_growth_mb": max(r["memory_growth_mb"] for r in rows)}


def figures(lockstep: dict | None, realtime: dict | None) -> dict:
    """The issue's figures over both clocks (either may be None), and whether all meet their targets."""
    runs = [r for r in (lockstep, realtime) if r is not None]
    out = {"flood_cycle_ratio_min": lockstep["flood_cycle_ratio_min"] if lockstep else None,
           "flood_cycle_ratio_min_realtime": realtime["flood_cycle_ratio_min"] if realtime else None,
           "flood_false_failsafes": sum(r["flood_false_failsafes"] for r in runs),
           "flood_gcs_lost": sum(r["flood_gcs_lost"] for r in runs),
           "flood_depth_dev_m": max(r["flood_depth_dev_m"] for r in runs),
           "flood_recovery_s": max(r["flood_recovery_s"] for r in runs),
           "flood_memory_growth_mb": max(r["flood_memory_growth_mb"] for r in runs)}
    out["flood_ok"] = bool((lockstep is None or out["flood_cycle_ratio_min"] >= TARGETS["cycle_ratio_lockstep"])
                           and (realtime is None
                                or out["flood_cycle_ratio_min_realtime"] >= TARGETS["cycle_ratio_realtime"])
                           and out["flood_false_failsafes"] == 0 and out["flood_depth_dev_m"] <= TARGETS["depth_dev_m"]
                           and out["flood_recovery_s"] <= TARGETS["recovery_s"]
                           and out["flood_memory_growth_mb"] <= TARGETS["memory_mb"])
    return out


def print_campaign(result: dict, out=sys.stdout) -> None:
    clock = "real time" if result["realtime"] else "lockstep"
    print(f"floods ({clock}, {result['seconds']:g} s each, one sender on loopback):", file=out)
    for r in result["floods"]:
        extra = ("" if result["realtime"]
                 else f", {r['lockstep_cycles_per_s']:.0f} cycles/s, {r['resent_frames']} re-sent")
        print(f"  {r['kind']:<21} {r['send_rate_per_s']:>8.0f}/s sent: cycles {r['cycles']} ratio "
              f"{r['cycle_ratio']:.3f}{extra}; autopilot CPU {r['autopilot_cpu_pct']:.0f} %; failsafes "
              f"{len(r['false_failsafes'])} (+{r['gcs_lost']} GCS lost); depth dev "
              f"{r['depth_dev_m']:.3f} m; recovery {r['recovery_s']:.2f} s; memory +{r['memory_growth_mb']:.1f} MB",
              file=out)
    print(f"flood_cycle_ratio_min {result['flood_cycle_ratio_min']:.3f}, flood_false_failsafes "
          f"{result['flood_false_failsafes']} (GCS lost apart: {result['flood_gcs_lost']}), flood_depth_dev_m "
          f"{result['flood_depth_dev_m']:.3f}, flood_recovery_s "
          f"{result['flood_recovery_s']:.2f}, memory growth {result['flood_memory_growth_mb']:.1f} MB", file=out)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["send"]:
        p = argparse.ArgumentParser(prog="python -m tools.bench.flood send")
        p.add_argument("--kind", choices=KINDS, required=True)
        p.add_argument("--to", type=parse_address, required=True, help="HOST:PORT (loopback)")
        p.add_argument("--seconds", type=float, default=10.0)
        p.add_argument("--max", type=int, default=MAX_DATAGRAMS)
        a = p.parse_args(argv[1:])
        print(json.dumps(send_flood(a.to, a.kind, min(a.seconds, 60.0), a.max)), flush=True)
        return 0
    p = argparse.ArgumentParser(prog="python -m tools.bench.flood", description=__doc__.split("\n\n")[0])
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--kinds", default=",".join(KINDS))
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    result = flood_campaign(a.kinds.split(","), min(a.seconds, 60.0), a.realtime)
    print_campaign(result)
    fig = figures(None, result) if a.realtime else figures(result, None)
    if a.json:
        print(json.dumps(result))
    return 0 if fig["flood_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
