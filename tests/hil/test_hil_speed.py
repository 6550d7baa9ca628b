"""--speed N|max: lockstep stays the clock, paced at N times real time; the bare programs
default to 1 (a vehicle's pace), the rig and the tools pass max. Only lower bounds on wall
time are asserted: pacing guarantees them, and a loaded machine can only make runs slower."""

from __future__ import annotations

import subprocess
import sys

from tools.gcs import AUTOPILOT_COMPONENT
from tools.harness import REPO, Rig, RigOptions


def fly(duration_s: float, **options) -> tuple[dict, int, list]:
    """Hold depth for ``duration_s`` simulated seconds; sitl's statistics, the autopilot's heartbeats, truth."""
    heartbeats = []
    rig = Rig(RigOptions(duration_s=duration_s, params={"DH_DEPTH_M": 2.0}, **options))
    rig.gcs.handlers.append(lambda m: heartbeats.append(1) if m.get_type() == "HEARTBEAT"
                            and m.get_srcComponent() == AUTOPILOT_COMPONENT else None)
    with rig:
        rig.arm_when_ready(timeout_s=120)
        rig.gcs.set_mode(2)
        rig.run_until(duration_s, wall_timeout_s=300)
        stats = rig.wait_sitl(timeout_s=300)
    return stats, len(heartbeats), rig.truth


def test_bare_programs_run_at_real_time():
    stats, heartbeats, _ = fly(3.0, speed=None)            # neither program is given --speed
    assert stats["sim_time_s"] >= 3.0 - 1e-6
    assert stats["wall_time_s"] >= 2.9, stats                 # at 20-30x this would be ~0.15 s
    assert heartbeats <= 1.5 * stats["wall_time_s"] + 2       # 1 Hz in wall time, not 20


def test_speed_factor_paces_sitl():
    stats, _, truth = fly(4.0, speed="4")
    assert stats["wall_time_s"] >= 0.95, stats
    assert stats["lockstep_timeouts"] == 0 and truth[-1][0] >= 4.0 - 1e-6     # still lockstep, every frame


def test_the_autopilot_paces_on_its_own():
    stats, _, _ = fly(4.0, speed="max", autopilot_args=["--speed", "2"])   # sitl at max, the autopilot at 2x
    assert stats["wall_time_s"] >= 1.9, stats


def test_speed_does_not_apply_to_realtime():
    for module in ("sitl", "autopilot"):
        out = subprocess.run([sys.executable, "-m", module, "--realtime", "--speed", "2"], cwd=REPO,
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and "--speed paces lockstep" in out.stderr, out.stderr
        out = subprocess.run([sys.executable, "-m", module, "--speed", "0"], cwd=REPO, capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 2 and "positive number or max" in out.stderr
