"""HIL-style fault tests with the real processes (tools/harness.py, lockstep, loopback), judged from
sitl's ground truth: all thrusters cut, the autopilot killed and restarted mid-mission, and the
autopilot killed while it saves its parameters and mission."""

import json
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from autopilot.app import all_param_defs
from autopilot.coordination.modes import ALT_HOLD, AUTO, MANUAL
from autopilot.mission.store import read_wpl
from autopilot.params import ParamRegistry, read_param_file
from tools.gcs import AUTOPILOT_COMPONENT, GroundStation
from tools.harness import REPO, Rig, RigOptions, free_udp_port
from tools.mavclient import NoVehicle, Refused, waypoints

# Under pytest-xdist this module runs with no other test beside it:
# kills and restarts are timed in wall clock.
pytestmark = pytest.mark.alone


def _schedule(tmp: Path, entries) -> str:
    path = tmp / "faults.yaml"
    path.write_text(yaml.safe_dump([{"time_s": t, "param": p, "value": float(v)} for t, p, v in entries]))
    return str(path)


def _armed(hb) -> bool:
    return bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def test_all_thrusters_cut_the_vehicle_floats_up(tmp_path):
    # Held at 0.7 m (shallow: the rise is slow, 2.7 N of buoyancy against the calibrated heave
    # damping, ~2.3 mm/s), every thruster lost at 3 s: it must come up to its float depth (CG
    # 0.35 m down, hull awash, GPS antenna out) on its buoyancy, never going deeper.
    faults = _schedule(tmp_path, [(3.0, f"SIM_THR{i}_EFF", 0.0) for i in range(1, 7)])
    opts = RigOptions(params={"DH_DEPTH_M": 0.7, "FS_DEPTH_MAX": 2.0},
                      sitl_args=["--depth", "0.7", "--faults", faults])
    with Rig(opts) as rig:
        rig.arm_when_ready(timeout_s=60)
        assert rig.gcs.set_mode(ALT_HOLD) == mavlink.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 60
        while not (rig.truth and rig.truth[-1][0] > 10.0 and rig.truth[-1][1] <= 0.37):
            assert time.monotonic() < deadline and rig.sim_time_s() < 250.0, rig.truth[-1]
            rig.gcs.poll(0.05)
        texts = list(rig.gcs.statustexts)
    assert sum("EFF 1 -> 0" in t for t in texts) == 6                  # every thruster was cut
    after = [(t, d) for t, d, _ in rig.truth if t >= 3.0]
    assert after[-1][1] <= 0.37                                         # at its float depth
    assert max(d for _, d in after) <= 0.7 + 0.02                       # never pushed down
    assert all(b <= a + 0.005 for (_, a), (_, b) in zip(after, after[1:], strict=False))   # rising all the way
    assert max(d for _, d, _ in rig.truth) <= 2.0                       # the depth limit, from truth


def test_autopilot_killed_and_restarted_mid_mission(tmp_path):
    # A mission and a parameter change are saved; the autopilot dies by SIGKILL in AUTO. While it is
    # gone sitl holds the plant (lockstep counts its reply timeouts, the simulated time stands).
    # Restarted with the same state directory, it comes back as ArduSub does: disarmed, in its default
    # mode (MANUAL), with the saved mission and parameters; armed again it holds depth.
    opts = RigOptions(params={"DH_DEPTH_M": 2.0, "DH_HEADING_DEG": 0.0}, state_dir=tmp_path / "state")
    with Rig(opts) as rig:
        gcs = rig.gcs
        rig.arm_when_ready(timeout_s=60)
        with gcs.client() as client:
            client.mission_upload(waypoints(4, depth_m=2.0))          # Refused unless MAV_MISSION_ACCEPTED
            assert client.param_set("FS_DEPTH_MAX", 8.0) == 8.0
        assert gcs.set_mode(AUTO) == mavlink.MAV_RESULT_ACCEPTED
        t_auto = rig.sim_time_s()                       # (the plant runs on while the commands go through)
        rig.run_until(t_auto + 25.0, wall_timeout_s=120)
        saved = tmp_path / "state" / "params.param"
        gcs.wait(lambda: saved.exists() and "FS_DEPTH_MAX" in saved.read_text(), 10, "the parameter saved")
        assert rig.kill_autopilot() == -signal.SIGKILL
        t_kill = rig.sim_time_s()
        assert rig.truth[-1][1] >= 1.0                  # killed underway, at depth
        end = time.monotonic() + 2.0                    # four of sitl's 0.5 s lockstep timeouts
        while time.monotonic() < end:
            gcs.poll(0.05)
        assert rig.sitl.poll() is None                  # sitl waits for its autopilot, it does not die
        assert rig.sim_time_s() <= t_kill + 0.2         # ... nor run the plant on without one
        rig.restart_autopilot()
        hb = gcs.wait_message("HEARTBEAT", 60)          # a new one: the old process is dead
        assert not _armed(hb) and hb.custom_mode == MANUAL
        with gcs.client() as client:
            assert client.param_get("FS_DEPTH_MAX") == 8.0
            assert client.mission_count() == 4
        rig.arm_when_ready(timeout_s=60)
        # Navigation has just initialised on a moving vehicle (it was flying AUTO when it died): the
        # first seconds may still refuse a depth mode while the estimate settles. Ask as an operator would.
        deadline = time.monotonic() + 30
        while gcs.set_mode(ALT_HOLD) != mavlink.MAV_RESULT_ACCEPTED:
            assert time.monotonic() < deadline, gcs.statustexts[-8:]
            rig.run_until(rig.sim_time_s() + 0.5, wall_timeout_s=30)
        t_back = rig.sim_time_s()
        rig.run_until(t_back + 30.0, wall_timeout_s=120)
        texts = list(gcs.statustexts)
        rig.stop()
        stats = rig.sitl.stdout.read().strip().splitlines()
    sitl_stats = json.loads(stats[-1])
    assert sitl_stats["lockstep_timeouts"] >= 2
    late = [d for t, d, _ in rig.truth if t >= t_back + 25.0]
    assert late and max(abs(d - 2.0) for d in late) <= 0.3, (texts, rig.truth[::50])   # under control again
    assert max(d for _, d, _ in rig.truth) <= 8.0                        # never below the depth limit


# --------------------------------------------------------------------------- SIGKILL while saving

PARAM_VALUES = ((100.0, 7.0), (101.0, 8.0))     # (DEP_KP, DH_DEPTH_M): the client alternates
MISSION_SIZES = (3, 40)


def _client(gcs: GroundStation, stop: threading.Event) -> None:
    """Change two parameters and force a save (MAV_CMD_PREFLIGHT_STORAGE), upload a mission, again."""
    k = 0
    while not stop.is_set():
        kp, depth = PARAM_VALUES[k % 2]
        gcs.send(gcs.mav.param_set_encode(1, AUTOPILOT_COMPONENT, b"DEP_KP", kp, mavlink.MAV_PARAM_TYPE_REAL32))
        gcs.send(gcs.mav.param_set_encode(1, AUTOPILOT_COMPONENT, b"DH_DEPTH_M", depth, mavlink.MAV_PARAM_TYPE_REAL32))
        gcs.send(gcs.mav.command_long_encode(1, AUTOPILOT_COMPONENT, mavlink.MAV_CMD_PREFLIGHT_STORAGE, 0,
                                             1, -1, 0, 0, 0, 0, 0))     # write the parameters, leave the mission
        try:
            with gcs.client() as client:
                client.mission_upload(waypoints(MISSION_SIZES[k % 2], depth_m=3.0), timeout_s=0.2, retries=4)
        except (OSError, NoVehicle, Refused):
            pass
        k += 1


def _check_state(state: Path) -> tuple:
    params = state / "params.param"
    pair = None
    if params.exists():
        values = read_param_file(ParamRegistry(all_param_defs()), params, unknown_ok=False).applied
        pair = (values.get("DEP_KP"), values.get("DH_DEPTH_M"))
        assert pair[0] in (None, 100.0, 101.0) and pair[1] in (None, 7.0, 8.0), pair
    mission = state / "mission.waypoints"
    n = None
    if mission.exists():
        items = read_wpl(mission)
        n = len(items)
        assert n in MISSION_SIZES and [i.seq for i in items] == list(range(n))
    leftovers = [p.name for p in state.iterdir() if p.name not in ("params.param", "mission.waypoints")]
    assert all(".tmp" in name for name in leftovers), leftovers      # at most dead temporary files
    return pair, n


def _inode(path: Path):
    """Which file this is (inode numbers are reused, so with its modification time), None if none."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


def _read_tlog(path: Path) -> list:
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


def test_sigkill_of_the_autopilot_while_it_saves_leaves_old_or_new_files(tmp_path):
    # The real autopilot process (no sitl: its ground-station services run from the idle loop), a
    # client flooding it with parameter saves and mission uploads, SIGKILL at a random moment.
    # Every time: each file is the old or the new one, whole; the next start loads both; the
    # ground station's telemetry log parses up to the kill.
    state = tmp_path / "state"
    rng = random.Random(7)
    mission_rewritten = 0
    for round_ in range(4):
        tlog = tmp_path / f"round{round_}.tlog"
        with GroundStation(tlog=tlog) as gcs:
            args = [sys.executable, "-m", "autopilot", "--sim", f"127.0.0.1:{free_udp_port()}",
                    "--gcs", f"127.0.0.1:{gcs.port}", "--state-dir", str(state), "--speed", "max"]
            ap = subprocess.Popen(args, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                gcs.wait_autopilot(30)
                if round_:
                    # what the last round left is what this start loaded
                    pair, n = _check_state(state)
                    with gcs.client() as c:
                        if pair is not None and pair[0] is not None:
                            assert c.param_get("DEP_KP", timeout_s=3.0, retries=5) == pair[0]
                        if n is not None:
                            assert c.mission_count() == n
                before = {name: _inode(state / name) for name in ("params.param", "mission.waypoints")}
                stop = threading.Event()
                client = threading.Thread(target=_client, args=(gcs, stop), daemon=True)
                client.start()
                time.sleep(rng.uniform(0.2, 1.0))
                ap.send_signal(signal.SIGKILL)
                assert ap.wait(timeout=10) == -signal.SIGKILL
                killed_at = time.time()
                stop.set()
                client.join(timeout=5)
            finally:
                if ap.poll() is None:
                    ap.kill()
                    ap.wait()
            err = ap.stderr.read()
        assert "not loaded" not in err, err                        # the files of the round before loaded
        _check_state(state)
        # the saves really ran during the flood (an atomic replace makes a new file)
        assert _inode(state / "params.param") not in (None, before["params.param"])
        mission_rewritten += _inode(state / "mission.waypoints") not in (None, before["mission.waypoints"])
        msgs = _read_tlog(tlog)
        assert msgs and not [m for m in msgs if m.get_type() == "BAD_DATA"]
        from_ap = [m for m in msgs if m.get_srcComponent() == AUTOPILOT_COMPONENT]
        assert any(m.get_type() == "PARAM_VALUE" for m in from_ap)          # the flood was answered, logged
        assert max(m._timestamp for m in from_ap) <= killed_at + 0.5      # (what was queued at the kill)
    assert mission_rewritten >= 2
