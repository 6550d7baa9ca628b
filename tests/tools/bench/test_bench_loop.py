"""auv bench loop: its options (refused when they do not apply), the baseline tree it builds from
git, and the stage table's bookkeeping (every stage there, each optimised one beside its reference).
Speed itself is judged in the benchmark, never here."""

from __future__ import annotations

import subprocess

import pytest

from tools.bench import inprocess, loop
from tools.harness import REPO


def test_options():
    assert loop.parse_args([]) == {"duration_s": 60.0, "repeats": 2, "baseline": loop.BASELINE_COMMIT}
    assert loop.parse_args(["--baseline", "none", "--duration", "30"])["baseline"] is None
    assert loop.parse_args(["--realtime"]) == {"realtime": True, "duration_s": 600.0}
    assert loop.parse_args(["--stages", "--duration", "2"]) == {"stages": True, "duration_s": 2.0}
    for bad in (["--realtime", "--stages"], ["--realtime", "--repeats", "3"], ["--stages", "--baseline", "x"],
                ["--duration", "0"], ["--repeats", "0"]):
        with pytest.raises(SystemExit):
            loop.parse_args(bad)


def test_the_baseline_is_that_commits_tree(tmp_path):
    tree = loop.export_commit(loop.BASELINE_COMMIT, tmp_path)
    shown = subprocess.run(["git", "-C", str(REPO), "show", f"{loop.BASELINE_COMMIT}:tools/bench/loop.py"],
                           capture_output=True, text=True, check=True).stdout
    assert (tree / "tools" / "bench" / "loop.py").read_text() == shown
    assert "def lockstep(duration_s" in shown                       # what tree_lockstep calls there
    assert not (tree / "simwire").exists()                          # the codec came later


def test_stage_table_has_every_stage_and_the_references():
    r = inprocess.stages(frames=100)
    us = r["us_per_frame"]
    for stage in ("sitl: sensors", "sitl: plant (sea, thrusters, RK4 x2)", "sitl: encode frame",
                  "sitl: decode reply", "autopilot: decode frame", "autopilot: encode reply",
                  "autopilot: EKF predict", "autopilot: EKF updates", "autopilot: fault monitor",
                  "autopilot: control task", "autopilot: adaptive task", "autopilot: telemetry task",
                  "autopilot: scheduler (tick less its tasks)"):
        assert stage in us, stage
    for optimised, reference in (("sitl: encode frame", " [pymavlink]"), ("sitl: decode reply", " [pymavlink]"),
                                 ("autopilot: decode frame", " [pymavlink]"),
                                 ("autopilot: encode reply", " [pymavlink]"),
                                 ("autopilot: EKF predict", " [reference]")):
        assert us[optimised] > 0.0 and us[optimised + reference] > 0.0
    assert r["adaptive_run_us"] > 0.0


def test_long_run_cpu_less_the_short_run_per_frame():
    runs = [{"cpu_s": 9.0}, {"cpu_s": 8.0}]
    # (least long run - short run) / frames between them: (8 - 3) s over 50 s of 50 Hz frames
    assert loop.cpu_us_per_frame(runs, {"cpu_s": 3.0}, 60.0) == pytest.approx(1e6 * 5.0 / 2500)
