"""auv plot: each figure is drawn from a real run's tlog, and its data series are the log's values
(read here straight from the log with pymavlink); a truncated log plots up to its last whole message."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from pymavlink import mavutil

pytest.importorskip("matplotlib")

from autopilot.guidance.geo import LocalFrame  # noqa: E402
from tools import plot  # noqa: E402
from tools.harness import REPO, quat_yaw_rad  # noqa: E402
from tools.mavclient import mission_item  # noqa: E402
from tools.scenario import run_scenario  # noqa: E402


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """The baro-dropout scenario: a dive to 5 m at 90 deg, the pressure sensor silent from 60 to 70 s."""
    tlog = tmp_path_factory.mktemp("plot") / "baro.tlog"
    result = run_scenario("baro-dropout", tlog=str(tlog))
    assert result["sim_time_s"] > 79.0, result["failures"]
    return tlog


@pytest.fixture(scope="module")
def drawn(flown):
    run = plot.read_run(flown)
    return run, plot.figures(run)


def log_rows(tlog, kind, component, fields):
    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    out = []
    while (m := log.recv_match(blocking=False)) is not None:
        if m.get_type() == kind and m.get_srcComponent() == component:
            out.append(fields(m))
    return np.array(out, dtype=float)


def named(tlog, name):
    return log_rows(tlog, "NAMED_VALUE_FLOAT", 1, lambda m: (m.time_boot_ms / 1000.0, m.value)
                    if m.name == name else (math.nan, math.nan))


def line(fig, label, axis=0):
    (ln,) = [ln for ln in fig.axes[axis].get_lines() if ln.get_label() == label]
    x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
    keep = ~np.isnan(y)                                    # heading lines break at the wrap through north
    return x[keep], y[keep]


def same(xy, rows):
    rows = rows[~np.isnan(rows[:, 0]) & ~np.isnan(rows[:, 1])]    # other names' rows; NaN: not identified yet
    np.testing.assert_allclose(xy[0], rows[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(xy[1], rows[:, 1], rtol=0, atol=1e-6)


def test_every_figure_carries_the_logs_series(flown, drawn):
    figs = drawn[1]
    assert set(figs) == set(plot.FIGURES)
    truth = log_rows(flown, "HIL_STATE_QUATERNION", 200, lambda m: (m.time_usec * 1e-6, -m.alt / 1000.0,
                     math.degrees(quat_yaw_rad(m.attitude_quaternion)) % 360.0, m.lat * 1e-7, m.lon * 1e-7))
    gpi = log_rows(flown, "GLOBAL_POSITION_INT", 1, lambda m: (m.time_boot_ms / 1e3, -m.relative_alt / 1e3,
                                                               m.lat * 1e-7, m.lon * 1e-7))
    att = log_rows(flown, "ATTITUDE", 1, lambda m: (m.time_boot_ms / 1e3, math.degrees(m.yaw) % 360.0))
    same(line(figs["depth"], "truth"), truth[:, :2])
    same(line(figs["depth"], "estimate"), gpi[:, :2])
    same(line(figs["depth"], "set-point"), named(flown, "SP_DEP"))
    assert np.all(line(figs["depth"], "set-point")[1] == pytest.approx(5.0))      # the scenario's DH_DEPTH_M
    same(line(figs["heading"], "truth"), truth[:, [0, 2]])
    same(line(figs["heading"], "estimate"), att)
    assert np.all(line(figs["heading"], "set-point")[1] == pytest.approx(90.0))   # DH_HEADING_DEG
    servo = log_rows(flown, "SERVO_OUTPUT_RAW", 1, lambda m: (m.time_usec * 1e-6, m.servo1_raw, m.servo5_raw))
    same(line(figs["thrusters"], "T1"), np.c_[servo[:, 0], (servo[:, 1] - 1500) / 400])
    same(line(figs["thrusters"], "T5"), np.c_[servo[:, 0], (servo[:, 2] - 1500) / 400])
    models = figs["models"]
    rows = [ax.get_ylabel() for ax in models.axes]
    assert rows == ["tau (s)", "K", "d", "validity", "law"]
    same(line(models, "heading", rows.index("tau (s)")), named(flown, "IDH_TAU"))
    same(line(models, "depth", rows.index("K")), named(flown, "IDD_K"))
    same(line(models, "heading", rows.index("law")), named(flown, "LAW_H"))
    home = log_rows(flown, "HOME_POSITION", 1, lambda m: (m.latitude * 1e-7, m.longitude * 1e-7))[-1]
    frame = LocalFrame(*home)
    ne = np.array([frame.to_ned(lat, lon) for lat, lon in truth[:, 3:5]])
    east, north = line(figs["track"], "truth")
    np.testing.assert_allclose(east, ne[:, 1], atol=1e-6)
    np.testing.assert_allclose(north, ne[:, 0], atol=1e-6)


def test_fault_onsets_are_marked(drawn):
    run, figs = drawn
    assert run.marks, "no fault marks"
    onset = [t for t, text in run.marks if any(w in text.lower() for w in ("baro", "depth", "pressure"))]
    assert onset and 59.0 <= onset[0] <= 62.0, run.marks                  # SIM_BARO_DROP at 60 s
    fig = figs["depth"]
    xs = {round(float(ln.get_xdata()[0]), 6) for ln in fig.axes[0].get_lines() if ln.get_linestyle() == ":"}
    assert {round(t, 6) for t, _ in run.marks} <= xs


def test_write_plots_and_the_mission_on_the_track(flown, tmp_path):
    items = [mission_item(0, 16, 63.44, 10.4, 0.0, frame=0, current=1),
             mission_item(1, 16, 63.4401, 10.4, -3.0, params=(0, 2.5, 0, 0)),
             mission_item(2, 16, 63.4401, 10.4002, -3.0)]
    written, warnings = plot.write_plots(flown, tmp_path, mission=items)
    assert [p.name for p in written] == [f"baro-{name}.png" for name in plot.FIGURES] and not warnings
    assert all(p.stat().st_size > 10_000 and p.read_bytes()[:4] == b"\x89PNG" for p in written)
    run = plot.read_run(flown)
    for it in items:
        run.add_waypoint(it)
    fig = plot.figures(run)["track"]
    circles = [p for p in fig.axes[0].patches]
    assert sorted(round(c.radius, 3) for c in circles) == [2.5, 3.0]        # param2, else WPNAV_RADIUS
    assert len(line(fig, "waypoints")[0]) == 2                             # home is not a waypoint


def test_a_truncated_log_is_plotted_to_its_last_whole_message(flown, drawn, tmp_path):
    cut = tmp_path / "cut.tlog"
    data = flown.read_bytes()
    cut.write_bytes(data[: len(data) // 2 + 7])
    run = plot.read_run(cut)
    assert len(run.warnings) == 1 and "not a whole message" in run.warnings[0]
    full = drawn[0].series("truth")
    part = run.series("truth")
    assert 0 < len(part) < len(full)
    np.testing.assert_array_equal(part, full[: len(part)])                 # a prefix, every sample whole
    written, warnings = plot.write_plots(cut, tmp_path)
    assert len(written) == len(plot.FIGURES) and warnings == run.warnings
    assert drawn[0].warnings == []


def test_auv_plot_and_auv_run_plot(tmp_path, flown):
    out = subprocess.run([sys.executable, "-m", "tools", "plot", str(flown), "--out", str(tmp_path / "p")],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == sorted(f"baro-{n}.png" for n in plot.FIGURES)
    tlog = tmp_path / "dive" / "dive.tlog"
    out = subprocess.run([sys.executable, "-m", "tools", "run", "--duration", "20", "--json", "--plot",
                          "--tlog", str(tlog)], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.stdout.strip().splitlines()[-1].startswith("{"), out.stdout      # --json's last line intact
    assert sorted(p.name for p in tlog.parent.glob("*.png")) == sorted(f"dive-{n}.png" for n in plot.FIGURES)
    shutil.rmtree(tlog.parent)
