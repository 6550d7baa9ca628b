"""Plant error as a sitl option (sitl/perturb.py): drawn, reproducible, refused when not physical, logged."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from pymavlink import mavutil

from sitl.perturb import PerturbError, parse_perturb, perturb_vehicle
from sitl.vehicle import load_vehicle
from tools.harness import REPO
from tools.scenario import ScenarioError, load_scenario, run_scenario


def test_the_same_seed_draws_the_same_plant_and_another_seed_another():
    v = load_vehicle("arctic")
    a, da = perturb_vehicle(v, 7)
    b, db = perturb_vehicle(v, 7)
    c, dc = perturb_vehicle(v, 8)
    assert da.values == db.values
    assert da.values != dc.values
    assert np.array_equal(a.M, b.M) and not np.array_equal(a.M, c.M)


def test_draws_stay_inside_the_documented_spreads_and_fill_them():
    v = load_vehicle("arctic")
    rel = {"mass": [], "DL_r": [], "thr1_gain": [], "delay_s": [], "buoy_res": []}
    for seed in range(200):
        _, d = perturb_vehicle(v, seed)
        for k in ("mass", "DL_r"):
            rel[k].append(d.values[k] / d.nominal[k] - 1.0)
        rel["thr1_gain"].append(d.values["thr1_gain"] - 1.0)
        rel["delay_s"].append(d.values["delay_s"] - 3.0)
        rel["buoy_res"].append(d.values["buoy_res"] - 2.7)
    for k, spread in (("mass", 0.05), ("DL_r", 0.20), ("thr1_gain", 0.10), ("delay_s", 0.5), ("buoy_res", 1.5)):
        xs = np.array(rel[k])
        assert xs.max() <= spread + 1e-9 and xs.min() >= -spread - 1e-9, k
        assert xs.max() > 0.8 * spread and xs.min() < -0.8 * spread, k     # uniform over the whole range


def test_the_drawn_plant_is_what_sitl_flies():
    v = load_vehicle("arctic")
    p, d = perturb_vehicle(v, 3, 2.0)
    assert p.mass_kg == pytest.approx(d.values["mass"])
    assert p.buoyancy_n - p.weight_n == pytest.approx(d.values["buoy_res"])
    assert p.linear_damping[5] == pytest.approx(d.values["DL_r"])
    assert p.M[5, 5] == pytest.approx(d.values["Iz"] + d.values["MA_r"])
    assert p.thrusters[0].max_forward_n == pytest.approx(80.0 * d.values["thr1_gain"])
    assert p.thrusters[0].delay_s == pytest.approx(d.values["delay_s"]) and p.thrusters[4].delay_s == 0.0
    assert np.allclose(p.M_inv @ p.M, np.eye(6))


def test_a_fins_drawn_gain_scales_its_lift():
    v = load_vehicle("torpedo-fins")
    p, d = perturb_vehicle(v, 4)
    assert d.values["thr2_gain"] != 1.0
    assert p.thrusters[1].lift_n_s2_m2_rad == pytest.approx(v.thrusters[1].lift_n_s2_m2_rad * d.values["thr2_gain"])


def test_scale_zero_is_the_vehicle_file():
    v = load_vehicle("arctic")
    p, _ = perturb_vehicle(v, 5, 0.0)
    assert np.array_equal(p.M, v.M) and np.array_equal(p.linear_damping, v.linear_damping)
    assert p.thrusters == v.thrusters


def test_perturb_values():
    assert parse_perturb("3") == (3, 1.0) and parse_perturb("3:0.5") == (3, 0.5)


@pytest.mark.parametrize("text", ["x", "-1", "3:abc", "3:-0.5", "3:nan", "3:inf"])
def test_a_bad_perturb_value_is_refused(text):
    with pytest.raises(PerturbError):
        parse_perturb(text)


def test_a_draw_that_is_not_physical_is_refused_naming_it():
    with pytest.raises(PerturbError, match="not physical"):
        perturb_vehicle(load_vehicle("arctic"), 3, 6.0)


@pytest.mark.parametrize("value,why", [("3:x", "SCALE must be a number"), ("3:6", "not physical")])
def test_sitl_refuses_a_bad_perturb_with_status_2(value, why):
    r = subprocess.run([sys.executable, "-m", "sitl", "--perturb", value, "--duration", "0.1"],
                       cwd=REPO, capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2 and why in r.stderr


def test_scenario_perturb_key_reads_seed_colon_scale_as_text(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("duration_s: 5\nperturb: 3:1\n")
    assert load_scenario(p).perturb == "3:1"                 # not YAML 1.1's base-60 181
    p.write_text("duration_s: 5\nperturb: none\n")
    assert load_scenario(p).perturb is None
    p.write_text("duration_s: 5\nseed: 1\nperturb: 3:-2\n")
    with pytest.raises(ScenarioError, match="s.yaml:3:.*SCALE"):
        load_scenario(p)


def _named_values(tlog) -> dict:
    log = mavutil.mavlink_connection(str(tlog))
    out = {}
    while (m := log.recv_match(type="NAMED_VALUE_FLOAT")) is not None:
        out[m.name] = m.value
    return out


def test_run_scenario_seed_and_perturb_override_the_file_and_the_draw_is_in_the_tlog(tmp_path):
    s = tmp_path / "short.yaml"
    s.write_text(textwrap.dedent("""
        duration_s: 4
        seed: 1
        perturb: 2:1
        actions:
          - {at_s: 0, arm: true}
        pass:
          - sim_time_s: {min: 3.9}
    """).lstrip())
    tlog = tmp_path / "run.tlog"
    result = run_scenario(s, tlog=tlog, seed=5, perturb="9:0.5")
    assert result["ok"], result["failures"]
    assert result["seed"] == 5 and result["perturb"] == "9:0.5"
    _, want = perturb_vehicle(load_vehicle("arctic"), 9, 0.5)
    got = _named_values(tlog)
    assert got["mass"] == pytest.approx(want.values["mass"], rel=1e-6)
    assert got["delay_s"] == pytest.approx(want.values["delay_s"], rel=1e-6)
    with pytest.raises(ScenarioError, match="perturb"):
        run_scenario(s, seed=5, perturb="9:x")


def test_auv_run_refuses_an_option_that_does_not_apply_to_a_scenario_file():
    r = subprocess.run([sys.executable, "-m", "tools", "run", "--scenario", "dive-hold", "--law", "1"],
                       cwd=REPO, capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2 and "do not apply" in r.stderr
