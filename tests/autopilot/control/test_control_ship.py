"""Seed 003's laws: the RBF vector, lambda-hat, the kinematic step, the backlash inverse, and the
closed loop on sitl's ship plant in process (tools/ship_table1.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control.backlash import BacklashInverse, hysteresis_step
from autopilot.control.neural_damping import (
    NeuralDampingController,
    NeuralDampingGains,
    ShipState,
    ShipTarget,
    line_of_sight,
    map_half_pi,
    rbf,
)
from tools import ship_table1
from tools.ship_table1 import RunSpec, metrics, simulate

M_U, M_R = 121e3, 637e5


def test_rbf_is_one_at_a_centre_and_gaussian_in_the_distance():
    centres = np.linspace(-5, 5, 25)[:, None] * np.ones((1, 3))
    r = rbf(np.array([5.0, 5.0, 5.0]), centres, 5.0)
    assert r.shape == (25,) and r[-1] == pytest.approx(1.0)
    d2 = 3 * (5.0 - centres[0, 0]) ** 2
    assert r[0] == pytest.approx(math.exp(-d2 / 50.0))


def test_seed_003_network_sizes_and_centres():
    law = NeuralDampingController(M_U, M_R, 1e6, 1e8)
    assert law.centres_u.shape == (25, 3) and law.centres_r.shape == (25, 3)
    assert (law.centres_u.min(), law.centres_u.max()) == (-5.0, 5.0)
    assert (law.centres_r.min(), law.centres_r.max()) == (-1.0, 1.0)


def test_eq_25_maps_into_half_pi():
    assert map_half_pi(math.radians(100)) == pytest.approx(math.radians(-80))
    assert map_half_pi(math.radians(-100)) == pytest.approx(math.radians(80))
    assert map_half_pi(0.3) == pytest.approx(0.3)


def test_bearing_rate_matches_the_numerical_derivative():
    ship = ShipState(10.0, -20.0, 0.4, 5.0, 0.3, 0.01)
    target = ShipTarget(60.0, 15.0, 1.1, 6.0)
    dt = 1e-6
    _, psi_r, psi_r_dot, _, z_dot = line_of_sight(ship, target)
    c, s = math.cos(ship.psi_rad), math.sin(ship.psi_rad)
    ship2 = ShipState(ship.x_m + dt * (5.0 * c - 0.3 * s), ship.y_m + dt * (5.0 * s + 0.3 * c), ship.psi_rad,
                      5.0, 0.3, 0.01)
    vx, vy = target.velocity
    target2 = ShipTarget(target.x_m + dt * vx, target.y_m + dt * vy, target.psi_rad, 6.0)
    z2, psi_r2, *_ = line_of_sight(ship2, target2)
    assert (psi_r2 - psi_r) / dt == pytest.approx(psi_r_dot, rel=1e-4)
    z1 = line_of_sight(ship, target)[0]
    assert (z2 - z1) / dt == pytest.approx(z_dot, rel=1e-4)


def test_lambda_hat_follows_eq_32():
    g = NeuralDampingGains()
    law = NeuralDampingController(M_U, M_R, 1e9, 1e12, gains=g)
    # at rest, on the virtual ship's track: the surge error is the filtered virtual control
    ship = ShipState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    target = ShipTarget(50.0, 0.0, 0.0, 6.0)
    law.update(ship, target, 0.01)
    u_err = law.step1.beta_u - 0.0                 # beta_u after one step (the next update's error)
    lam0 = law.lambda_u
    cmd = law.update(ship, target, 0.01)
    chi = np.zeros(3)
    ru = rbf(chi, law.centres_u, g.width)
    phi = g.c / (2 * M_U) * float(ru @ ru)
    assert law.lambda_u - lam0 == pytest.approx(0.01 * g.gamma_u * (phi * u_err ** 6 - g.zeta_u * (lam0 - g.lambda_u0)))
    assert law.lambda_u > lam0 and cmd.tau_u_n > 0.0                # a surge error drives lambda-hat up
    frozen = NeuralDampingController(M_U, M_R, 1e9, 1e12, gains=g, adapt=False)
    for _ in range(3):
        frozen.update(ship, target, 0.01)
    assert frozen.lambda_u == g.lambda_u0                            # compensation off


def test_eq_31_feed_forward_with_the_mass_or_as_printed():
    """tau_i holds m_i beta_i' / c (ours) or beta_i' (eq. 31 as printed): the two differ by exactly that."""
    ship = ShipState(0.0, 0.0, 0.0, 5.0, 0.1, 0.0)
    targets = [ShipTarget(50.0, 5.0, 0.0, 6.0), ShipTarget(50.0, 8.0, 0.1, 6.0)]
    laws = [NeuralDampingController(M_U, M_R, 1e12, 1e14, gains=NeuralDampingGains(mass_feed_forward=m))
            for m in (True, False)]
    cmds = [[law.update(ship, t, 0.01) for t in targets][-1] for law in laws]
    probe = NeuralDampingController(M_U, M_R, 1e12, 1e14)
    probe.update(ship, targets[0], 0.01)
    _, _, _, _, bu_dot, br_dot, _, _ = probe.step1.update(ship, targets[1], 0.01)
    assert abs(br_dot) > 0.1 and abs(bu_dot) > 0.1
    assert cmds[0].tau_u_n - cmds[1].tau_u_n == pytest.approx((M_U - 1.0) * bu_dot, rel=1e-9)
    assert cmds[0].tau_r_nm - cmds[1].tau_r_nm == pytest.approx((M_R - 1.0) * br_dot, rel=1e-9)


def test_lambda_hat_relaxes_to_its_preliminary_estimate_without_error():
    g = NeuralDampingGains()
    law = NeuralDampingController(M_U, M_R, 1e9, 1e12, gains=g)
    law.lambda_r = 9.0
    ship = ShipState(0.0, 0.0, 0.0, 6.0, 0.0, 0.0)
    target = ShipTarget(1000.0, 0.0, 0.0, 6.0)      # far ahead on the ship's heading: r~ ~ 0
    for _ in range(100):
        law.update(ship, target, 0.01)
    # lambda' = -Gamma zeta (lambda - lambda0), Euler steps of 0.01 s: one second of decay at 2 / s
    assert law.lambda_r - g.lambda_r0 == pytest.approx(4.0 * (1.0 - 0.01 * g.gamma_r * g.zeta_r) ** 100, rel=1e-9)


def test_backlash_inverse_makes_the_model_output_what_is_asked():
    inv = BacklashInverse(1.0, 1.0, 0.346)
    v = w = 0.0
    for k in range(1, 1500):
        t = k * 0.01
        want = 0.3 * math.sin(0.5 * t) + 0.1 * math.sin(3.0 * t)
        cmd = inv.command(want)
        w = hysteresis_step(1.0, 1.0, 0.346, v, w, cmd)
        v = cmd
        assert w == pytest.approx(want, abs=1e-9)
        assert abs(cmd) <= 1.0


def test_backlash_inverse_saturates_on_what_it_cannot_reach():
    inv = BacklashInverse(1.0, 1.0, 0.346)
    assert inv.command(0.9) == 1.0                  # from rest, w(1) = 1 - 0.654 (1 - e^-1) = 0.587
    assert inv.w == pytest.approx(1.0 - 0.654 * (1.0 - math.exp(-1.0)))
    with pytest.raises(ValueError):
        BacklashInverse(0.3, 1.0, 0.346)            # c > B1 is required


def _late_errors(rec, after_s):
    k = rec["t"] >= after_s
    psi_e = np.degrees(np.abs(np.angle(np.exp(1j * (rec["psid"][k] - rec["psi"][k])))))
    return float(np.max(np.hypot(rec["xd"][k] - rec["x"][k], rec["yd"][k] - rec["y"][k]))), float(psi_e.max())


def test_seed_003_law_tracks_the_virtual_ship_on_the_plant():
    """In process on sitl's ship (seed 003 disturbance, the paper's backlash): from 73 m off, at rest,
    within 2 m of the virtual ship and 4 degrees of its heading after 100 s, at u_d."""
    rec = simulate(RunSpec("ours", "ndc"), duration_s=160.0)
    dist, psi = _late_errors(rec, 100.0)
    assert dist < 2.0 and psi < 4.0
    assert np.mean(rec["u"][rec["t"] > 100.0]) == pytest.approx(ship_table1.SPEED_M_S, abs=0.2)


def test_a_wide_backlash_breaks_the_loop_and_the_inverse_restores_it():
    """The vehicle file's backlash (65 % of the actuator's range) makes the law limit-cycle; sending
    through the backlash inverse makes it track as without backlash."""
    plain = metrics(simulate(RunSpec("ours, file backlash", "ndc", backlash="file"), duration_s=160.0))
    fixed = simulate(RunSpec("ours + inverse", "ndc", backlash="file", inverse=True), duration_s=160.0)
    dist, psi = _late_errors(fixed, 100.0)
    assert plain["mae_psie_deg"] > 20.0
    assert dist < 2.0 and psi < 4.0


def test_psi_e_is_the_heading_against_the_bearing_to_the_virtual_ship():
    """Seed 003's psi~ = psi_R - psi (eq. 18): a ship 20 m behind and 2 m to port of a virtual ship heading
    north, its bow on the virtual ship, has psi_e 0 and psi_d - psi = -atan(2/20); --from cuts the record."""
    t = np.arange(4) * 0.01
    ones = np.ones(4)
    bearing = math.atan2(2.0, 20.0)
    rec = {"t": t, "x": 0.0 * ones, "y": -2.0 * ones, "psi": bearing * ones, "xd": 20.0 * ones, "yd": 0.0 * ones,
           "psid": 0.0 * ones, "tau_u": np.array([1.0, 2.0, 4.0, 4.0]), "tau_r": -ones}
    m = metrics(rec)
    assert m["mae_psie_deg"] == pytest.approx(0.0, abs=1e-12)
    assert m["mae_psid_deg"] == pytest.approx(math.degrees(bearing))
    assert (m["mae_xe_m"], m["mae_ye_m"], m["mai_tau_u"], m["mtv_tau_u"]) == (20.0, 2.0, 2.75, 1.0)
    late = metrics(rec, from_s=0.015)
    assert (late["mai_tau_u"], late["mtv_tau_u"]) == (4.0, 0.0)


def test_plant_draws_are_reproducible_and_within_their_spreads():
    from sitl.environment import Environment
    from sitl.vehicle import load_vehicle
    base = load_vehicle("ship", Environment())
    assert ship_table1.drawn(base, 0) is base
    a, b = ship_table1.drawn(base, 3), ship_table1.drawn(base, 3)
    assert np.array_equal(a.M, b.M) and np.array_equal(a.linear_damping, b.linear_damping)
    ratio = np.diag(a.M)[[0, 1, 5]] / np.diag(base.M)[[0, 1, 5]]
    assert np.all(np.abs(ratio - 1.0) <= ship_table1.MASS_SPREAD) and np.any(np.abs(ratio - 1.0) > 1e-3)
    assert np.diag(a.M)[0] == pytest.approx(a.mass_kg + a.added_mass[0])       # M stays M_RB + M_A
    assert np.diag(a.M)[5] == pytest.approx(a.inertia_kg_m2[2] + a.added_mass[5])
    d = a.linear_damping[[0, 1, 5]] / base.linear_damping[[0, 1, 5]]
    assert np.all(np.abs(d - 1.0) <= ship_table1.DAMPING_SPREAD)


@pytest.mark.parametrize("argv", [["--duration", "0"], ["--duration", "nan"], ["--draws", "-1"],
                                  ["--draws", "2", "--plots", "x"], ["--from", "-1"], ["--from", "inf"],
                                  ["--sweep", "--draws", "2"]])
def test_runner_refuses_bad_options(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        ship_table1.main(argv)
    assert exc.value.code == 2


def test_ship_pilot_from_a_surface_frame_and_its_refusals():

    from autopilot.app import all_param_defs
    from autopilot.control.allocation import load_frame
    from autopilot.coordination.faults import load_nominal_model
    from autopilot.coordination.ship import is_surface_vessel, max_speed_m_s, pilot_for
    from tools.harness import REPO

    ship = REPO / "params" / "frames" / "ship-seed003.yaml"        # the autopilot's own descriptions
    arctic = REPO / "params" / "frames" / "arctic.yaml"
    params = {d.name: d.default for d in all_param_defs()}
    assert is_surface_vessel(load_frame(ship)) and not is_surface_vessel(load_frame(arctic))
    # seed 002's torpedo has no heave force either: it dives by pitch, it is no boat
    assert not is_surface_vessel(load_frame(REPO / "params" / "frames" / "torpedo.yaml"))
    assert pilot_for(params, load_frame(ship), None) is None               # no nominal model, no law to fly
    pilot = pilot_for(params, load_frame(ship), load_nominal_model(ship))
    assert (pilot.tau_u_max, pilot.tau_r_max) == (4.0e6, 4.0e7)
    assert pilot.max_speed == pytest.approx(max_speed_m_s(4.0e6, 2.15e4, 4.3e3))
    assert 4.3e3 * pilot.max_speed ** 2 + 2.15e4 * pilot.max_speed == pytest.approx(4.0e6)
    assert "does not fit" in pilot.start([(0, 0), (0, 100), (100, 100)], 0.0)       # R 1000 m on 100 m legs
    assert pilot.start([(0, 0)], 0.0).startswith("Ship path refused")
    params["SHIP_SPEED"] = 29.0
    assert "beyond the ship's" in pilot.start([(0, 0), (0, 5000)], 0.0)
    params["SHIP_SPEED"] = 6.0
    assert pilot.start([(0, 0), (0, 5000)], 0.0) is None and pilot.active


def test_the_gain_sweep_scales_the_kinetic_gains_of_both_laws_only():
    ndc = ship_table1.make_law(RunSpec("s", "ndc", gain_scale=2.0), M_U, M_R)
    pid = ship_table1.make_law(RunSpec("s", "pid", gain_scale=0.5), M_U, M_R)
    base = NeuralDampingGains()
    assert (ndc.g.k_u, ndc.g.k_r) == (2.0 * base.k_u, 2.0 * base.k_r)
    assert (ndc.g.k_z, ndc.g.k_psi, ndc.g.gamma_r) == (base.k_z, base.k_psi, base.gamma_r)   # the rest as printed
    assert (pid.yaw.gains.kp, pid.yaw.gains.ki) == (2.0e8, 2.0e7) and pid.surge.gains.kp == 2.0e5


def test_sitl_disturbance_option():
    from sitl.cli import parse_disturbance
    from sitl.disturbance import seed003_wrench
    assert parse_disturbance("seed003")(3.0) == seed003_wrench(3.0)
    assert parse_disturbance("seed003:0.5")(3.0)[0] == pytest.approx(0.5 * seed003_wrench(3.0)[0])
    for bad in ("seed004", "seed003:x", "seed003:-1", "seed003:nan"):
        assert parse_disturbance(bad) is None
