"""MAVProxy 1.8.x against the real autopilot and sitl (tools.harness.Rig), on loopback.

MAVProxy runs as a subprocess with its own HOME, `--master=udpin:127.0.0.1:PORT`
where one of the autopilot's --gcs outputs goes, and its commands fed on
stdin one at a time, each waited for by what MAVProxy prints
(docs/REFERENCES.md). The Rig's own ground station watches the
vehicle's side: heartbeats, MISSION_ITEM_REACHED, and a pymavlink client
reads parameters and missions back.
"""

import os
import re
import shutil
import subprocess
import sys
import threading
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools.harness import Rig, RigOptions, free_udp_port
from tools.mavclient import RigLink, VehicleClient, load_mission_file

MAVPROXY = shutil.which("mavproxy.py", path=os.path.dirname(sys.executable)) or shutil.which("mavproxy.py")
pytestmark = pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy is not installed (pip install MAVProxy)")

# Home on seq 0 (ArduPilot/MAVProxy convention), then two waypoints at 3 m depth.
WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t63.44\t10.4\t0\t1
1\t0\t3\t16\t0\t2\t0\t0\t63.4401\t10.4\t-3\t1
2\t0\t3\t16\t0\t2\t0\t0\t63.4401\t10.4002\t-3\t1
"""

# MAVProxy is a wall-clock program: at the pair's full lockstep speed (about 18x real time) the
# vehicle's telemetry reaches it at some 700 datagrams a wall second, and on a loaded machine its
# socket overflowed and lost the replies it waited for (a PARAM_VALUE, a COMMAND_ACK). Paced at 5x
# real time, a stall of a second or two still fits its receive buffer.
SPEED = "5"


class MavProxy:
    def __init__(self, port: int, home, rig):
        self.rig = rig
        self.out: list[str] = []
        env = dict(os.environ, HOME=str(home))
        self.proc = subprocess.Popen(
            [MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--no-state",
             "--default-modules=param,wp,mode,arm,ftp,misc,cmdlong,rc"],
            cwd=home, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._mark = 0

    def _read(self):
        for line in self.proc.stdout:
            self.out.append(line)

    def text(self) -> str:
        return "".join(self.out)

    def send(self, command: str) -> None:
        self._mark = len(self.text())
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 10.0):
        """The first match of ``pattern`` in what MAVProxy printed since the last command."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = re.search(pattern, self.text()[self._mark:])
            if m:
                return m
            self.rig.gcs.poll(0.05)
        raise AssertionError(f"MAVProxy did not print {pattern!r}; it printed:\n{self.text()[-3000:]}")

    def close(self):
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        self.proc.terminate()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    home = tmp_path_factory.mktemp("mavproxy-home")
    port = free_udp_port()
    reached = []
    rig = Rig(RigOptions(autopilot_args=["--gcs", f"127.0.0.1:{port}"], speed=SPEED))
    rig.gcs.handlers.append(lambda m: reached.append(m.seq) if m.get_type() == "MISSION_ITEM_REACHED" else None)
    rig.start()
    mp = None
    try:
        rig.gcs.wait_autopilot(60)
        mp = MavProxy(port, home, rig)
        mp.expect(r"Detected vehicle 1:1", 20)
        client = VehicleClient(RigLink(rig.gcs), target_system=1)
        yield {"rig": rig, "mp": mp, "client": client, "home": home, "reached": reached}
    finally:
        if mp is not None:
            mp.close()
        rig.stop()


def test_mavproxy_names_the_vehicle_and_mode(session):
    # MAV_TYPE_SUBMARINE: MAVProxy uses ArduSub's names, so the start-up mode is MANUAL.
    session["mp"].expect(r"Mode MANUAL|MANUAL>", 20)      # printed after the first heartbeats; wait for it


def test_param_fetch_set_and_show(session):
    mp, client = session["mp"], session["client"]
    count = len(client.param_list())
    mp.send("param fetch")
    m = mp.expect(r"Received (\d+) parameters", 15)
    assert int(m.group(1)) == count
    mp.send("param set WPNAV_SPEED 0.6")
    deadline = time.monotonic() + 10                         # MAVProxy reads stdin in its own time
    while client.param_get("WPNAV_SPEED") != pytest.approx(0.6, abs=1e-6) and time.monotonic() < deadline:
        session["rig"].gcs.poll(0.2)
    assert client.param_get("WPNAV_SPEED") == pytest.approx(0.6, abs=1e-6)
    # MAVProxy's cache follows the PARAM_VALUE echo; a list still being paced out may land after it.
    for attempt in range(5):
        mp.send("param show WPNAV_SPEED")
        try:
            mp.expect(r"WPNAV_SPEED\s+0\.6", 1.0)
            break
        except AssertionError:
            if attempt == 4:
                raise
    # Out of range: the vehicle refuses, says why, and MAVProxy is told the unchanged value.
    mp.send("param set WPNAV_SPEED 55")
    mp.expect(r"set refused: WPNAV_SPEED")
    assert client.param_get("WPNAV_SPEED") == pytest.approx(0.6, abs=1e-6)


def test_wp_load_and_list_keep_home_on_seq_0(session):
    mp, client, home = session["mp"], session["client"], session["home"]
    path = home / "survey.waypoints"
    path.write_text(WPL)
    mp.send(f"wp load {path}")
    mp.expect(r"Sent all 3 waypoints")
    mp.expect(r"MISSION_ACK: TYPE_MISSION: ACCEPTED")
    # Stored line for line: our own download gives the file back, home included.
    got = client.mission_download()
    want = load_mission_file(path)
    assert [(g.seq, g.frame, g.command) for g in got] == [(w.seq, w.frame, w.command) for w in want]
    assert [(round(g.x, 7), round(g.y, 7), g.z) for g in got] == [(w.x, w.y, w.z) for w in want]
    mp.send("wp list")
    mp.expect(r"16 3 63\.4401000000 10\.4002000000 -3\.0")
    mp.expect(r"16 0 63\.4400000000 10\.4000000000")            # home, frame GLOBAL


def test_mode_by_name_arm_and_fly_the_file(session):
    mp, rig, reached = session["mp"], session["rig"], session["reached"]
    rig.gcs.wait(lambda: any(t.startswith("Origin set") for t in rig.gcs.statustexts), 60, "the origin")
    mp.send("mode ALT_HOLD")
    mp.expect(r"DO_SET_MODE: ACCEPTED")
    rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 2, 5, "ALT_HOLD in the heartbeat")
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED")
    rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 5, "armed")
    mp.send("mode AUTO")
    mp.expect(r"DO_SET_MODE: ACCEPTED")
    t_auto = rig.sim_time_s()
    # About 40 s of simulated flight; 240 s is plenty, however slow the machine.
    rig.gcs.wait(lambda: len(reached) >= 2 or rig.sim_time_s() > t_auto + 240, 180, "both waypoints reached")
    # The file's seq 0 is home: never flown; the first item flown is the file's first waypoint.
    assert reached[:2] == [1, 2], (reached, rig.gcs.statustexts[-4:])
    mp.send("disarm")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 20)


def test_mavproxys_rc_command_flies_alt_hold(session):
    # MAVProxy's `rc CHANNEL PWM` sends RC_CHANNELS_OVERRIDE (and repeats it): ArduSub's channel 3 is
    # the vertical stick, 1100 us full down. MAVProxy arms, so its sticks are the pilot's.
    mp, rig = session["mp"], session["rig"]
    # The lockstep pair runs many times faster than MAVProxy's wall clock: a slow stick keeps the
    # depth the target runs ahead while MAVProxy's next command is on its way small.
    assert session["client"].param_set("PILOT_SPEED_Z", 0.1) == pytest.approx(0.1)
    mp.send("mode ALT_HOLD")
    mp.expect(r"DO_SET_MODE: ACCEPTED")
    mp.send("arm throttle")
    mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED")
    rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 5, "armed")
    t0, depth0 = rig.truth[-1][:2]
    mp.send("rc 3 1100")
    rig.gcs.wait(lambda: rig.truth[-1][1] > depth0 + 0.5, 60, "a dive on MAVProxy's throttle channel")
    mp.send("rc 3 1500")
    t1 = rig.sim_time_s()
    rig.run_until(t1 + 60.0, wall_timeout_s=60)
    held = [d for t, d, _ in rig.truth if t >= t1 + 45.0]
    assert held and max(held) - min(held) < 0.3, (min(held), max(held))     # released: the new depth is held
    mp.send("rc all 0")
    session["client"].param_set("PILOT_SPEED_Z", 0.5)
    mp.send("disarm")
    # Judged on the vehicle's heartbeat: in one loaded CI run MAVProxy showed DISARMED but never printed
    # the COMMAND_ACK line within 20 s.
    rig.gcs.wait(lambda: not rig.gcs.get("HEARTBEAT").base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 20,
                 "disarmed by MAVProxy")


def test_surftrak_by_number_and_by_name_where_pymavlink_knows_it(session):
    from pymavlink import mavutil

    mp, rig, client = session["mp"], session["rig"], session["client"]
    mp.send("param set SURFTRAK_HGT_M 3")
    # Judged on the vehicle: in one loaded CI run (at full lockstep speed) MAVProxy printed neither the
    # PARAM_VALUE nor the COMMAND_ACK line, though the mode changed.
    deadline = time.monotonic() + 10
    while client.param_get("SURFTRAK_HGT_M") != pytest.approx(3.0) and time.monotonic() < deadline:
        rig.gcs.poll(0.2)
    assert client.param_get("SURFTRAK_HGT_M") == pytest.approx(3.0)
    mp.send("mode 21")                               # SURFTRAK (ArduSub's number)
    rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 21, 10, "SURFTRAK in the heartbeat")
    mp.send("mode MANUAL")
    rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 19, 5, "MANUAL again")
    if "SURFTRAK" in mavutil.mode_mapping_sub.values():   # pymavlink 2.4.50's ArduSub table stops at 19
        mp.send("mode SURFTRAK")
        mp.expect(r"DO_SET_MODE: ACCEPTED")
        rig.gcs.wait(lambda: rig.gcs.get("HEARTBEAT").custom_mode == 21, 5, "SURFTRAK by name")
