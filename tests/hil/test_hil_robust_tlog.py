"""Nothing lost: the ground station's .tlog stays readable when the autopilot dies by SIGKILL."""

import os
import shutil
import signal
import time

from pymavlink import mavutil

from tools.gcs import AUTOPILOT_COMPONENT
from tools.harness import Rig, RigOptions


def _read(path):
    log = mavutil.mavlink_connection(str(path))
    msgs = []
    while True:
        m = log.recv_match()
        if m is None:
            return msgs
        msgs.append(m)


def test_tlog_readable_up_to_an_autopilot_sigkill(tmp_path):
    tlog = tmp_path / "kill.tlog"
    with Rig(RigOptions(tlog=tlog, params={"DH_DEPTH_M": 3.0})) as rig:
        rig.arm_when_ready(timeout_s=60)
        rig.gcs.set_mode(2)
        rig.run_until(20.0, wall_timeout_s=60)
        before_kill = rig.gcs.wait_message("HEARTBEAT", 5)
        os.kill(rig.autopilot.pid, signal.SIGKILL)
        rig.autopilot.wait(timeout=10)
        killed_at = time.time()
        # The ground station goes on polling (and logging whatever comes) after the vehicle died.
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            rig.gcs.poll(0.05)
        # Mid-write: a copy of the log as it is on disk while still open parses cleanly.
        snapshot = tmp_path / "snapshot.tlog"
        shutil.copy(tlog, snapshot)
        partial = _read(snapshot)
    assert rig.autopilot.returncode == -signal.SIGKILL
    msgs = _read(tlog)
    assert len(msgs) >= len(partial) > 0
    assert not [m for m in msgs if m.get_type() == "BAD_DATA"]
    from_ap = [m for m in msgs if m.get_srcComponent() == AUTOPILOT_COMPONENT]
    kinds = {m.get_type() for m in from_ap}
    assert {"HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS"} <= kinds
    # Everything up to the kill is there: the last heartbeat seen live is in the file ...
    beats = [m for m in from_ap if m.get_type() == "HEARTBEAT"]
    assert any(m.get_msgbuf() == before_kill.get_msgbuf() for m in beats)
    # ... and nothing from the autopilot is stamped after it died.
    assert max(m._timestamp for m in from_ap) <= killed_at + 0.01
    stamps = [m._timestamp for m in msgs]
    assert stamps == sorted(stamps)
