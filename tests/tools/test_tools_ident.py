"""tools/ident.py: arrays in, and a .tlog written with pymavlink read back (seed 001 Tables 2-5)."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
from loop_plants import DEPTH, HEADING, heading_record, pd_control, simulate_loop
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.adaptive.telemetry import U_DEP, U_HDG
from tools import ident


def rel(a, b):
    return abs(a - b) / abs(b)


def test_identify_arrays_heading_tables():
    rec = heading_record(400.0, seed=11)
    rep = ident.identify_arrays(rec.t, rec.y, rec.rate, rec.u, loop="heading", sample_s=0.5)
    assert set(rep.scans) == {"angle_arx", "rate_arx", "output_error"}
    assert all(len(s.fits) == 10 for s in rep.scans.values())
    assert rep.scans["rate_arx"].best.delay_steps == 6
    assert rep.chosen.delay_steps == 6 and rep.chosen.method == "output_error"
    assert rel(rep.chosen.tau_s, 3.35) < 0.03 and rel(rep.chosen.K, 0.0286) < 0.03
    text = ident.format_report(rep)
    assert "Residual variance V(n)" in text and "least variance at d = 6 (3 s)" in text


def test_identify_arrays_depth_takes_out_the_buoyancy():
    acc = {"i": 0.0}

    def pid(k, t, ref, y, r):
        acc["i"] += 6.0 * (ref - y) * 0.5
        dither = 80.0 * math.sin(0.9 * t) if 60.0 < t < 160.0 else 0.0
        return 60.0 * (ref - y) - 40.0 * r + acc["i"] + dither
    def ref(t):
        return 2.0 if t < 60 else (3.0 if (t // 20) % 2 == 0 else 2.0) if t < 160 else 2.0

    rec = simulate_loop(pid, ref, 220.0, y_noise=0.005, rate_noise=0.002, disturbance=lambda t: -55.062, seed=3,
                        **DEPTH)
    rep = ident.identify_arrays(rec.t, rec.y, rec.rate, rec.u, loop="depth", sample_s=0.5)
    assert rep.buoyancy is not None and rep.buoyancy.u_hold == pytest.approx(55.062, rel=0.03)
    assert rep.chosen.delay_steps == 0
    assert rel(rep.chosen.tau_s, 0.4965) < 0.05 and rel(rep.chosen.K, 0.0042) < 0.05
    assert "angle_arx2b" in rep.scans


def test_identify_arrays_refuses_bad_input():
    t = np.arange(100) * 0.5
    with pytest.raises(ValueError):
        ident.identify_arrays(t, np.zeros(100), np.zeros(100), np.zeros(99))
    with pytest.raises(ValueError):
        ident.identify_arrays(t * 1.1, np.zeros(100), np.zeros(100), np.zeros(100))
    with pytest.raises(ValueError):
        ident.identify_arrays(t, np.zeros(100), np.zeros(100), np.zeros(100), loop="roll")


def test_resample_holds_and_averages_the_control():
    t_u = np.array([0.0, 0.25, 0.5, 0.75])
    u = np.array([10.0, 30.0, 50.0, 70.0])
    tm = np.linspace(0.0, 1.0, 11)
    t, y, r, us = ident.resample(tm, tm * 2.0, tm, t_u, u, 0.5)
    assert np.allclose(t, [0.0, 0.5, 1.0])
    assert np.allclose(us[:2], [20.0, 60.0])                 # the means over [0, .5) and [.5, 1)
    assert np.allclose(y, [0.0, 1.0, 2.0])
    # angles are unwrapped before interpolation
    _, ya, _, _ = ident.resample([0.0, 1.0], [math.pi - 0.1, -math.pi + 0.1], [0.0, 0.0], [0.0], [0.0], 0.5,
                                 angular=True)
    assert ya[1] == pytest.approx(math.pi)


def write_tlog(path, t_ctl, u_hdg, hdg_deg, rate_deg_s, t_dep=None, u_dep=None, depth_m=None, w_m_s=None):
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    t_epoch = 1.7e9
    with open(path, "wb") as f:
        def put(t, msg):
            f.write(struct.pack(">Q", int((t_epoch + t) * 1e6)) + msg.pack(mav))
        for k, t in enumerate(t_ctl):
            ms = int(round(t * 1000))
            yaw = math.remainder(math.radians(hdg_deg[k] + 170.0), 2 * math.pi)   # crosses +-180 deg
            put(t, mav.attitude_encode(ms, 0.0, 0.0, yaw, 0.0, 0.0, math.radians(rate_deg_s[k])))
            put(t, mav.named_value_float_encode(ms, U_HDG.encode(), float(u_hdg[k])))
            if t_dep is not None:
                put(t, mav.global_position_int_encode(ms, 0, 0, 0, int(round(-depth_m[k] * 1000)), 0, 0,
                                                      int(round(w_m_s[k] * 100)), 0))
                put(t, mav.named_value_float_encode(ms, U_DEP.encode(), float(u_dep[k])))


def test_ident_main_reads_a_tlog(tmp_path, capsys):
    # control at 10 Hz (the autopilot's loop), identification resampled at 0.5 s
    h = simulate_loop(pd_control(10.0, 20.0), lambda t: 20.0 if (t // 40) % 2 == 0 else -20.0, 400.0,
                      control_dt_s=0.1, y_noise=0.3, rate_noise=0.05, seed=12, u_limit=1000.0, **HEADING)
    d = simulate_loop(pd_control(60.0, 40.0, dither=100.0, seed=5), lambda t: 3.0 if (t // 20) % 2 == 0 else 2.0,
                      400.0, control_dt_s=0.1, y_noise=0.005, seed=13, y0=3.0, **DEPTH)
    path = tmp_path / "run.tlog"
    write_tlog(path, h.t, h.u, h.y, h.rate, d.t, d.u, d.y, d.rate)
    assert ident.main([str(path), "--loop", "both", "--sample", "0.5", "--json"]) == 0
    out = capsys.readouterr().out
    summary = json.loads(out.strip().splitlines()[-1])
    hd, dp = summary["loops"]
    assert hd["loop"] == "heading" and hd["delay_steps"] == 6
    assert rel(hd["tau_s"], 3.35) < 0.1 and rel(hd["K"], 0.0286) < 0.1
    assert dp["loop"] == "depth" and dp["delay_steps"] == 0
    assert rel(dp["tau_s"], 0.4965) < 0.1 and rel(dp["K"], 0.0042) < 0.1
    assert "Rate ARX" in out and "Delay time d" in out


def test_ident_main_reports_errors(tmp_path, capsys):
    assert ident.main([str(tmp_path / "missing.tlog")]) == 1
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    assert ident.main([str(empty), "--loop", "heading"]) == 1
    assert "no heading data" in capsys.readouterr().err
