"""The `auv` tools for people (tools/mavtools.py) against the real autopilot and sitl.

The tools connect as a person's would: `--connect udpin:127.0.0.1:PORT`, where
one of the autopilot's --gcs outputs goes. Most run in-process through
tools.cli.main (the same argument parsing and exit codes); the ones about
exit codes and messages run as `python -m tools` subprocesses.
"""

import json
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools import cli
from tools.harness import REPO, Rig, RigOptions, free_udp_port
from tools.mavclient import load_mission_file, mission_item, save_mission_file

WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t63.4400000\t10.4000000\t0\t1
1\t0\t2\t178\t0\t0.7\t-1\t0\t0\t0\t0\t1
2\t0\t3\t16\t0\t2\t0\t0\t63.4401234\t10.4001234\t-4.5\t1
3\t0\t3\t16\t5\t0\t0\t0\t63.4402345\t10.4002345\t-6\t1
"""


@pytest.fixture(scope="module")
def vehicle():
    port = free_udp_port()
    with Rig(RigOptions(autopilot_args=["--gcs", f"127.0.0.1:{port}"])) as rig:
        rig.gcs.wait_autopilot(60)
        yield {"rig": rig, "connect": f"udpin:127.0.0.1:{port}"}


def auv(vehicle, capsys, *argv):
    code = cli.main([*argv, "--connect", vehicle["connect"], "--timeout", "5"])
    out = capsys.readouterr()
    vehicle["rig"].gcs.poll(0.0)
    return code, out.out, out.err


def test_nothing_answering_is_exit_2_with_a_message():
    port = free_udp_port()
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "tools", "param", "list", "--connect", f"udpin:127.0.0.1:{port}",
                          "--timeout", "0.5"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "no autopilot heartbeat within 0.5 s" in out.stderr and "Traceback" not in out.stderr
    assert time.monotonic() - t0 < 30


def test_param_get_set_refusal_save_and_load(vehicle, capsys, tmp_path):
    code, out, _ = auv(vehicle, capsys, "param", "get", "WPNAV_SPEED")
    assert code == 0 and out.split() == ["WPNAV_SPEED", "0.5"]
    code, out, _ = auv(vehicle, capsys, "param", "set", "wpnav_speed", "0.7")
    assert code == 0 and out.split() == ["WPNAV_SPEED", "0.7"]
    code, _, err = auv(vehicle, capsys, "param", "set", "WPNAV_SPEED", "70")
    assert code == 1 and "refused" in err and "outside" in err             # the vehicle's STATUSTEXT
    code, out, _ = auv(vehicle, capsys, "param", "list", "WPNAV_*")
    assert code == 0 and "WPNAV_SPEED      0.7" in out and "DEP_KP" not in out
    saved = tmp_path / "all.param"
    code, out, _ = auv(vehicle, capsys, "param", "save", str(saved))
    lines = [ln.split() for ln in saved.read_text().splitlines() if ln and not ln.startswith("#")]
    assert code == 0 and ["WPNAV_SPEED", "0.7"] in lines and len(lines) > 50
    # Edit one value and add a name this vehicle lacks (a file saved from ArduSub has hundreds).
    edited = tmp_path / "edited.param"
    edited.write_text(saved.read_text().replace("WPNAV_SPEED      0.7", "WPNAV_SPEED 0.6") + "ARMING_CHECK 1\n")
    code, out, _ = auv(vehicle, capsys, "param", "load", str(edited))
    assert code == 0 and "1 changed" in out and "1 unknown (ARMING_CHECK)" in out
    code, out, _ = auv(vehicle, capsys, "param", "get", "WPNAV_SPEED")
    assert out.split() == ["WPNAV_SPEED", "0.6"]
    code, _, err = auv(vehicle, capsys, "param", "get", "NO_SUCH_PARAM")
    assert code == 1 and "no parameter NO_SUCH_PARAM" in err


def test_mission_upload_download_clear_round_trip(vehicle, capsys, tmp_path):
    src = tmp_path / "survey.waypoints"
    src.write_text(WPL)
    code, out, _ = auv(vehicle, capsys, "mission", "upload", str(src))
    assert code == 0 and "uploaded 4 items" in out
    # The vehicle took seq 0 as home: the first item to fly is 1, and 3 are to fly.
    current = vehicle["rig"].gcs.wait_message("MISSION_CURRENT", 5)
    assert current.seq == 1 and current.total == 3
    dst = tmp_path / "back.waypoints"
    code, out, _ = auv(vehicle, capsys, "mission", "download", str(dst))
    assert code == 0 and "downloaded 4 items" in out
    sent, back = load_mission_file(src), load_mission_file(dst)
    fields = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "z", "autocontinue")
    assert [[getattr(w, f) for f in fields] for w in back] == [[getattr(w, f) for f in fields] for w in sent]
    # Degrees in the degree columns (mavwp would write the raw 1e7 integers), exact to 1e-7.
    assert [(round(w.x, 7), round(w.y, 7)) for w in back] == [(w.x, w.y) for w in sent]
    assert "\t63.4401234\t10.4001234\t" in dst.read_text()
    bad = tmp_path / "deep.waypoints"
    bad.write_text(WPL.replace("-6\t1", "-6000\t1"))                       # deeper than MIS_MAX_DEPTH
    code, _, err = auv(vehicle, capsys, "mission", "upload", str(bad))
    assert code == 1 and "INVALID_PARAM7" in err
    code, out, _ = auv(vehicle, capsys, "mission", "download", str(dst))
    assert "downloaded 4 items" in out                                      # the old mission stayed
    code, out, _ = auv(vehicle, capsys, "mission", "clear")
    assert code == 0 and "cleared" in out
    code, out, _ = auv(vehicle, capsys, "mission", "download", str(dst))
    assert "downloaded 0 items" in out
    broken = tmp_path / "broken.waypoints"
    broken.write_text("QGC WPL 110\n0\t1\t0\t16\n")
    code, _, err = auv(vehicle, capsys, "mission", "upload", str(broken))
    assert code == 2 and "broken.waypoints" in err


def test_mode_arm_disarm(vehicle, capsys):
    rig = vehicle["rig"]
    code, _, err = auv(vehicle, capsys, "mode", "WARP_DRIVE")
    assert code == 2 and "unknown mode" in err
    # Nothing to fly yet: the vehicle refuses AUTO and says why.
    auv(vehicle, capsys, "mission", "clear")
    code, _, err = auv(vehicle, capsys, "mode", "AUTO")
    assert code == 1 and "DENIED" in err
    deadline = time.monotonic() + 60
    while True:
        code, out, err = auv(vehicle, capsys, "arm")
        if code == 0 or time.monotonic() > deadline:
            break
        rig.gcs.poll(0.2)                                  # until the navigation is ready
    assert code == 0 and out.strip() == "armed"
    code, out, _ = auv(vehicle, capsys, "mode", "alt_hold")
    assert code == 0
    hb = rig.gcs.wait_message("HEARTBEAT", 5)
    assert hb.custom_mode == 2 and hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    code, out, _ = auv(vehicle, capsys, "disarm")
    assert code == 0
    hb = rig.gcs.wait_message("HEARTBEAT", 5)
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def test_watch_shows_state_and_faults(vehicle):
    rig = vehicle["rig"]
    proc = subprocess.Popen([sys.executable, "-m", "tools", "watch", "--seconds", "3", "--rate", "4", "--json",
                             "--connect", vehicle["connect"]], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()                    # watching (python has started, heartbeat seen)
        # A refused mode change is a WARNING STATUSTEXT: a fault on the screen.
        assert rig.gcs.set_mode(99) == mavlink.MAV_RESULT_DENIED
        out, err = proc.communicate(timeout=30)
        out = first + out
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    screens = [json.loads(line) for line in out.splitlines()]
    assert len(screens) >= 6
    last = screens[-1]
    assert last["mode"] in ("MANUAL", "ALT_HOLD") and last["armed"] is False
    assert last["lat_deg"] == pytest.approx(63.44, abs=1e-3) and last["depth_m"] is not None
    assert 0.0 <= last["heading_deg"] < 360.0 and "U_DEP" in last["named_values"]
    assert any("mode 99 is not supported" in f for f in last["faults"])
    # The text form is one screen of lines per refresh.
    text = subprocess.run([sys.executable, "-m", "tools", "watch", "--count", "2", "--connect", vehicle["connect"]],
                          cwd=REPO, capture_output=True, text=True, timeout=30)
    assert text.returncode == 0 and text.stdout.count("mode ") == 2 and "controller" in text.stdout


def test_mission_file_helpers_keep_every_digit(tmp_path):
    items = [mission_item(0, 16, 63.44, 10.4, 0.0, frame=0, current=1),
             mission_item(1, 16, 63.123456789, -170.987654321, -7.25)]
    path = tmp_path / "m.waypoints"
    save_mission_file(path, items)
    back = load_mission_file(path)
    assert [(w.x, w.y, w.z) for w in back] == [(w.x, w.y, w.z) for w in items]


def test_unused_command_parameters_may_be_nan(vehicle):
    """MAVSDK fills the parameters a command does not read with NaN; NaN where a command reads is refused."""
    nan, inf = float("nan"), float("inf")
    gcs = vehicle["rig"].gcs
    rig = vehicle["rig"]
    deadline = time.monotonic() + 60
    while gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, nan, nan, nan, nan, nan, nan) != \
            mavlink.MAV_RESULT_ACCEPTED:
        assert time.monotonic() < deadline, gcs.statustexts[-3:]
        rig.gcs.poll(0.2)                                  # until the navigation is ready
    assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 2, nan, nan, nan, nan, nan) == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, 1, nan) == mavlink.MAV_RESULT_DENIED      # which mode?
    assert gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0.5, nan, nan) == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, nan) == mavlink.MAV_RESULT_DENIED
    assert gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0.5, inf) == mavlink.MAV_RESULT_DENIED
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, nan, nan, nan, nan, nan, nan) == \
        mavlink.MAV_RESULT_ACCEPTED
    hb = gcs.wait_message("HEARTBEAT", 5)
    assert hb.custom_mode == 2 and not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def test_mission_plan_files_mean_the_same_as_wpl_to_the_vehicle(vehicle, capsys, tmp_path):
    """Upload WPL, download as .plan, upload that .plan, download as WPL: the vehicle holds the same items;
    a plan it cannot fly is refused naming the item, and the mission on board stays."""
    src = tmp_path / "survey.waypoints"
    src.write_text(WPL)
    assert auv(vehicle, capsys, "mission", "upload", str(src))[0] == 0
    plan = tmp_path / "survey.plan"
    code, out, _ = auv(vehicle, capsys, "mission", "download", str(plan))
    assert code == 0 and "downloaded 4 items" in out
    doc = json.loads(plan.read_text())
    assert doc["fileType"] == "Plan" and len(doc["mission"]["items"]) == 3
    assert auv(vehicle, capsys, "mission", "clear")[0] == 0
    code, out, _ = auv(vehicle, capsys, "mission", "upload", str(plan))
    assert code == 0 and "uploaded 4 items" in out
    back = tmp_path / "back.waypoints"
    assert auv(vehicle, capsys, "mission", "download", str(back))[0] == 0
    fields = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "z", "autocontinue")
    sent, got = load_mission_file(src), load_mission_file(back)
    assert [[getattr(w, f) for f in fields] for w in got] == [[getattr(w, f) for f in fields] for w in sent]
    assert [(round(w.x, 7), round(w.y, 7)) for w in got] == [(w.x, w.y) for w in sent]
    # A complex item (a QGC survey) is refused here, by name, before anything is sent.
    doc["mission"]["items"].insert(1, {"type": "ComplexItem", "complexItemType": "survey"})
    bad = tmp_path / "survey-pattern.plan"
    bad.write_text(json.dumps(doc))
    code, _, err = auv(vehicle, capsys, "mission", "upload", str(bad))
    assert code == 2 and "mission.items[1]" in err and "survey" in err
    # An item the vehicle cannot fly (NAV_TAKEOFF) is refused by the vehicle, naming result and item.
    doc["mission"]["items"][1] = dict(doc["mission"]["items"][0], command=22, doJumpId=2)
    bad.write_text(json.dumps(doc))
    code, _, err = auv(vehicle, capsys, "mission", "upload", str(bad))
    assert code == 1 and "MAV_MISSION_UNSUPPORTED at item 2" in err, err
    code, out, _ = auv(vehicle, capsys, "mission", "download", str(back))
    assert "downloaded 4 items" in out and load_mission_file(back)[2].command == sent[2].command   # untouched
