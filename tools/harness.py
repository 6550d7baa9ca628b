"""Start sitl and autopilot as two OS processes on free loopback ports, with a
ground station listening to both: the HIL-style rig that `auv run`, the
benchmarks and the integration tests share.

In lockstep both processes are pinned to one core: only one of them runs at
a time, and a UDP wake-up on the same core is an order of magnitude cheaper
than one across cores (figures: docs/REFERENCES.md, docs/EXPERIMENTS.md).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from sitl.dynamics import quat_to_euler

from .gcs import AUTOPILOT_COMPONENT, SITL_COMPONENT, GroundStation
from .udpproxy import UdpProxy

REPO = Path(__file__).resolve().parent.parent


def rig_slot() -> int:
    """Which of several rigs running at once this process starts (0 when it is the only one).

    pytest-xdist names its workers gw0, gw1, ...: each worker's rigs take their own core, else every
    pair would be pinned to the same last core while the others idle."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@dataclass
class RigOptions:
    vehicle: str = "arctic"                           # sitl's plant: a name under params/vehicles/ or a YAML path
    frame: str | None = None                          # the autopilot's description; None: frame_for(vehicle)
    duration_s: float | None = None
    seed: int = 0
    realtime: bool = False
    speed: str | None = "max"                         # --speed of both in lockstep; None: their default (1)
    params: dict = field(default_factory=dict)        # autopilot --param overrides
    sitl_args: list = field(default_factory=list)
    autopilot_args: list = field(default_factory=list)
    tlog: str | Path | None = None
    pin_core: bool = True
    state_dir: str | Path | None = None               # autopilot --state-dir; None: a fresh temporary one


def frame_for(vehicle: str) -> str:
    """The autopilot's vehicle description for a plant: the same name under params/frames/; for a
    plant file (a variant), the frame named by its ``name:`` - the autopilot never reads the plant."""
    if not str(vehicle).endswith((".yaml", ".yml")):
        return str(vehicle)
    import yaml

    doc = yaml.safe_load(Path(vehicle).read_text())
    return str(doc.get("name", "arctic")) if isinstance(doc, dict) else "arctic"


def quat_yaw_rad(q) -> float:
    """The yaw of sitl's truth quaternion (w, x, y, z), by sitl's own conversion."""
    return quat_to_euler(q)[2]


class ChildExited(RuntimeError):
    """sitl or the autopilot exited while the rig was starting: its exit status and last lines of stderr."""

    def __init__(self, name: str, status: int, stderr_tail: list[str]):
        self.name, self.status, self.stderr_tail = name, status, stderr_tail
        tail = "".join(f"\n  {line}" for line in stderr_tail) or " (nothing on stderr)"
        super().__init__(f"{name} exited during start-up with status {status}; its last lines of stderr:{tail}")


STDERR_TAIL_LINES = 10


class Rig:
    """Context manager: ``with Rig(RigOptions(...)) as rig: rig.gcs.arm() ...``."""

    def __init__(self, options: RigOptions):
        self.options = options
        self.gcs = GroundStation(tlog=options.tlog)
        self.sim_port = free_udp_port()
        self.truth: list[tuple[float, float, float]] = []   # (time_s, depth_m, yaw_rad)
        self.gcs.handlers.append(self._record_truth)
        self.gcs.watchdogs.append(self._check_start_up)
        self.sitl: subprocess.Popen | None = None
        self.autopilot: subprocess.Popen | None = None
        self.sitl_stats: dict = {}
        self._own_affinity: set | None = None
        self._stderr_text: dict[int, str] = {}
        self._stdout_text: dict[int, str] = {}
        self._tmp = None
        if options.state_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="auv-state-")
            self.state_dir = Path(self._tmp.name)
        else:
            self.state_dir = Path(options.state_dir)

    def _record_truth(self, msg) -> None:
        if msg.get_type() == "HIL_STATE_QUATERNION" and msg.get_srcComponent() == SITL_COMPONENT:
            self.truth.append((msg.time_usec * 1e-6, -msg.alt / 1000.0, quat_yaw_rad(msg.attitude_quaternion)))

    def _check_start_up(self) -> None:
        """Fail fast: a child that fails before both programs are heard from is reported at once, not
        as a timeout a minute later. A clean exit or one asked for (SIGTERM, SIGINT) is not a failure;
        once both are up, exits are the run's business."""
        if SITL_COMPONENT in self.gcs.peers and AUTOPILOT_COMPONENT in self.gcs.peers:
            self.gcs.watchdogs.remove(self._check_start_up)
            return
        for name, p in (("auv-sitl", self.sitl), ("auv-autopilot", self.autopilot)):
            if p is not None and p.poll() not in (None, 0, -signal.SIGTERM, -signal.SIGINT):
                raise ChildExited(name, p.returncode, self._read_stderr(p).strip().splitlines()[-STDERR_TAIL_LINES:])

    def _python(self, module: str, args: list[str]) -> subprocess.Popen:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
        # The user's working directory: their relative paths (--vehicle my.yaml) mean what they typed.
        return subprocess.Popen([sys.executable, "-m", module, *args], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def start(self) -> Rig:
        o = self.options
        sitl_args = ["--vehicle", o.vehicle, "--sim", f"127.0.0.1:{self.sim_port}",
                     "--monitor", f"127.0.0.1:{self.gcs.port}", "--seed", str(o.seed), "--json", *o.sitl_args]
        if o.duration_s is not None:
            sitl_args += ["--duration", str(o.duration_s)]
        ap_args = ["--vehicle", o.frame or frame_for(o.vehicle), "--sim", f"127.0.0.1:{self.sim_port}",
                   "--gcs", f"127.0.0.1:{self.gcs.port}", "--state-dir", str(self.state_dir), *o.autopilot_args]
        for name, value in o.params.items():
            ap_args += ["--param", f"{name}={value}"]
        if o.realtime:
            sitl_args.append("--realtime")
            ap_args.append("--realtime")
        elif o.speed is not None:                     # a --speed among the caller's own options wins
            sitl_args += [] if "--speed" in o.sitl_args else ["--speed", o.speed]
            ap_args += [] if "--speed" in o.autopilot_args else ["--speed", o.speed]
        self._ap_args = ap_args
        self.sitl = self._python("sitl", sitl_args)
        self.autopilot = self._python("autopilot", ap_args)
        self._core = None
        if o.pin_core and not o.realtime and hasattr(os, "sched_setaffinity"):
            cores = sorted(os.sched_getaffinity(0))
            slot = rig_slot()
            if len(cores) > 1:
                core = cores[-1 - slot % len(cores)]
                try:
                    for p in (self.sitl, self.autopilot):
                        os.sched_setaffinity(p.pid, {core})
                    self._core = core
                    if slot == 0:
                        # The ground station (this process) parses telemetry on the other cores. With
                        # several rigs at once (slots), each pair has a core and nobody is confined.
                        self._own_affinity = set(cores)
                        os.sched_setaffinity(0, set(cores) - {core})
                except OSError:
                    pass
        return self

    def kill_autopilot(self) -> int:
        """SIGKILL the autopilot (a crash, a power cut of the computer); returns its exit status."""
        os.kill(self.autopilot.pid, signal.SIGKILL)
        return self.autopilot.wait(timeout=10)

    def restart_autopilot(self) -> subprocess.Popen:
        """Start the autopilot again with the same arguments and state directory (as a board reboots)."""
        if self.autopilot is not None and self.autopilot.poll() is None:
            raise RuntimeError("the autopilot is still running")
        self.autopilot = self._python("autopilot", self._ap_args)
        if self._core is not None:
            try:
                os.sched_setaffinity(self.autopilot.pid, {self._core})
            except OSError:
                pass
        return self.autopilot

    def __enter__(self) -> Rig:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def sim_time_s(self) -> float:
        return self.truth[-1][0] if self.truth else 0.0

    def run_until(self, sim_time_s: float, wall_timeout_s: float = 300.0, progress=None) -> None:
        """Poll telemetry until ground truth reaches ``sim_time_s`` or sitl exits."""
        deadline = time.monotonic() + wall_timeout_s
        last = 0.0
        while self.sim_time_s() < sim_time_s - 1e-6:
            if time.monotonic() > deadline:
                raise TimeoutError(f"simulation stalled at {self.sim_time_s():.1f} s")
            if self.sitl.poll() is not None:
                self.gcs.poll(0.05)
                self.gcs.poll(0.0)
                break
            self.gcs.poll(0.05)
            if progress is not None and self.sim_time_s() - last >= 1.0:
                progress(self.sim_time_s() - last)
                last = self.sim_time_s()

    def wait_sitl(self, timeout_s: float = 300.0) -> dict:
        """Let sitl finish its --duration; returns its JSON statistics."""
        deadline = time.monotonic() + timeout_s
        while self.sitl.poll() is None:
            if time.monotonic() > deadline:
                raise TimeoutError("sitl did not finish")
            self.gcs.poll(0.05)
        self.gcs.poll(0.1)
        self.sitl_stats = self.child_json("sitl")
        return self.sitl_stats

    def child_json(self, name: str) -> dict:
        """The last JSON line an exited child printed (sitl --json, autopilot --stats-json); {} if none."""
        p = self.sitl if name == "sitl" else self.autopilot
        if p is None or p.stdout is None or p.poll() is None:
            return {}
        if p.pid not in self._stdout_text:
            self._stdout_text[p.pid] = p.stdout.read()
        for line in reversed(self._stdout_text[p.pid].strip().splitlines()):
            try:
                out = json.loads(line)
            except ValueError:
                continue
            if isinstance(out, dict):
                return out
        return {}

    def stop(self) -> None:
        for p in (self.autopilot, self.sitl):
            if p is not None and p.poll() is None:
                p.terminate()
        for p in (self.autopilot, self.sitl):
            if p is None:
                continue
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        if self._own_affinity:
            os.sched_setaffinity(0, self._own_affinity)
            self._own_affinity = None
        self.gcs.close()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def stderr(self) -> str:
        """Both processes' standard error (call after stop)."""
        out = []
        for name, p in (("sitl", self.sitl), ("autopilot", self.autopilot)):
            if p is not None and p.stderr is not None and p.poll() is not None:
                out.append(f"--- {name} ---\n{self._read_stderr(p)}")
        return "\n".join(out)

    def _read_stderr(self, p: subprocess.Popen) -> str:
        """An exited child's whole stderr, read once (a pipe reads empty the second time)."""
        if p.pid not in self._stderr_text:
            self._stderr_text[p.pid] = p.stderr.read()
        return self._stderr_text[p.pid]

    def arm_when_ready(self, timeout_s: float = 60.0) -> None:
        """Arm as soon as the autopilot's pre-arm checks pass (navigation initialised)."""
        from pymavlink.dialects.v20 import common as mavlink

        self.gcs.wait_autopilot(timeout_s)
        deadline = time.monotonic() + timeout_s
        while True:
            if self.gcs.arm() == mavlink.MAV_RESULT_ACCEPTED:
                return
            if time.monotonic() > deadline:
                raise TimeoutError("the autopilot refused to arm: " + "; ".join(self.gcs.statustexts[-3:]))
            self.gcs.poll(0.05)


class ProxiedRig(Rig):
    """A Rig whose autopilot reaches sitl and/or the ground station through UdpProxy impairments."""

    def __init__(self, options: RigOptions, sim_link: tuple | None = None, gcs_link: tuple | None = None,
                 proxy_seed: int = 0, max_wall_s: float = 600.0):
        super().__init__(options)
        self.sim_proxy = self.gcs_proxy = None
        if sim_link is not None:
            self.sim_proxy = UdpProxy(("127.0.0.1", 0), ("127.0.0.1", self.sim_port), sim_link[0], sim_link[1],
                                      seed=proxy_seed, max_wall_s=max_wall_s)
        if gcs_link is not None:
            # up: autopilot -> ground station (telemetry, acks); down: ground station -> autopilot (commands)
            self.gcs_proxy = UdpProxy(("127.0.0.1", 0), ("127.0.0.1", self.gcs.port), gcs_link[0], gcs_link[1],
                                      seed=proxy_seed + 1, max_wall_s=max_wall_s)

    def _python(self, module: str, args: list[str]):
        if module == "autopilot":
            args = list(args)
            for flag, proxy in (("--sim", self.sim_proxy), ("--gcs", self.gcs_proxy)):
                if proxy is not None:
                    i = args.index(flag)
                    args[i + 1] = f"127.0.0.1:{proxy.port}"
        return super()._python(module, args)

    def start(self) -> ProxiedRig:
        for p in (self.sim_proxy, self.gcs_proxy):
            if p is not None:
                p.start()
        return super().start()

    def stop(self) -> None:
        super().stop()
        for p in (self.sim_proxy, self.gcs_proxy):
            if p is not None:
                p.close()

    def link_stats(self) -> dict:
        return {name: p.stats() for name, p in (("sim", self.sim_proxy), ("gcs", self.gcs_proxy)) if p is not None}
