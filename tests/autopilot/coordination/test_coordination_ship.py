"""The surface vessel's own modes (autopilot/coordination/ship.py): HOLD stops the motors, GUIDED
loiters until a destination, runs the virtual ship along a leg to it and loiters on it; in process on
sitl's ship plant with the true state as the navigation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from autopilot.app import all_param_defs
from autopilot.control.allocation import load_frame
from autopilot.coordination.faults import load_nominal_model
from autopilot.coordination.modes import AUTO, GUIDED, MANUAL, POSHOLD
from autopilot.coordination.ship import pilot_for
from sitl.dynamics import initial_state, quat_to_euler
from sitl.thrusters import ThrusterBank
from tools.harness import REPO
from tools.ship_table1 import TAU_R_MAX_NM, TAU_U_MAX_N, ship_plant

DT_S = 0.02                                    # the autopilot's 50 Hz cycle


def _pilot(**params):
    frame = REPO / "params" / "frames" / "ship-seed003.yaml"
    values = {d.name: d.default for d in all_param_defs()} | params
    return pilot_for(values, load_frame(frame), load_nominal_model(frame))


def _nav(n=0.0, e=0.0, yaw=0.0, u=0.0, v=0.0, r=0.0):
    return SimpleNamespace(position_ned_m=(n, e, 0.0), velocity_body_m_s=(u, v, 0.0), yaw_rad=yaw,
                           body_rate_rad_s=(0.0, 0.0, r))


def test_hold_stops_the_motors_even_when_a_failsafe_entered_it():
    pilot = _pilot()
    assert pilot.start([(0.0, 0.0), (0.0, 5000.0)], 0.0) is None
    assert pilot.update(AUTO, _nav(u=6.0), DT_S) != (0.0, 0.0)
    assert pilot.update(POSHOLD, _nav(u=6.0), DT_S) == (0.0, 0.0)    # not told: set up on the mode it sees
    assert not pilot.active and pilot.update(MANUAL, _nav(), DT_S) is None
    assert pilot.update(AUTO, _nav(), DT_S) is None                  # AUTO is started by the command only


def test_guided_loiters_where_entered_then_runs_a_leg_to_its_destination():
    pilot = _pilot()
    pilot.enter(GUIDED, _nav(100.0, 50.0, yaw=1.0))
    t = pilot.target()
    assert (t.x_m, t.y_m, t.speed_m_s) == (100.0, 50.0, 0.0)
    assert pilot.go_to((700.0, 50.0), _nav(100.0, 50.0)) is None
    pilot.update(GUIDED, _nav(100.0, 50.0), DT_S)
    assert pilot.target().speed_m_s == pytest.approx(6.0)             # SHIP_SPEED along the leg
    assert pilot.virtual.path.length_m == pytest.approx(600.0)
    assert pilot.go_to((100.5, 50.0), _nav(100.0, 50.0)) is None and pilot.virtual is None   # no leg: loiter on it
    assert (pilot.target().x_m, pilot.target().y_m) == (100.5, 50.0)
    pilot.params["SHIP_SPEED"] = 29.0
    assert "beyond the ship's" in pilot.go_to((900.0, 0.0), _nav(100.0, 50.0))


def _fly(pilot, modes, seconds: float, x=None):
    """The pilot on sitl's ship (seed 003's actuators, calm) with the true state as its navigation."""
    plant = ship_plant("none")
    bank = ThrusterBank(plant.vehicle, DT_S)
    if x is None:
        x = plant.constrain(initial_state((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).tolist())
    rows = []
    for k in range(round(seconds / DT_S)):
        psi = quat_to_euler(np.array(x[3:7]))[2]
        nav = _nav(x[0], x[1], psi, x[7], x[8], x[12])
        tau = pilot.update(modes(k * DT_S), nav, DT_S)
        assert tau is not None
        wrench = bank.step([tau[0] / TAU_U_MAX_N, tau[1] / TAU_R_MAX_NM])
        x = plant.step(x, list(wrench), DT_S)
        rows.append((k * DT_S, x[0], x[1], math.hypot(x[7], x[8])))
    return np.array(rows), x


def test_guided_reaches_its_destination_and_loiters_on_it_and_hold_lets_the_ship_coast_to_rest():
    pilot = _pilot()
    pilot.enter(GUIDED, _nav())
    pilot.go_to((0.0, 500.0), _nav())                 # 500 m east, the ship heading north at rest: it turns
    rec, x = _fly(pilot, lambda t: GUIDED, 200.0)
    dist = np.hypot(rec[:, 1], rec[:, 2] - 500.0)
    arrived = np.argmax(dist < 25.0)
    assert dist[arrived] < 25.0 and rec[arrived, 0] < 120.0
    assert dist[arrived:].max() < 30.0                 # loiters: stays, SHIP_STANDOFF (20 m) off it
    assert rec[-1, 3] < 0.1                            # at rest
    pilot.go_to((0.0, 2000.0), _nav(x[0], x[1], quat_to_euler(np.array(x[3:7]))[2]))
    rec, x = _fly(pilot, lambda t: GUIDED if t < 60.0 else POSHOLD, 120.0, x)
    at_hold = rec[rec[:, 0] < 60.0][-1]
    assert at_hold[3] > 5.0                            # under way
    assert rec[-1, 3] < 0.05                           # HOLD: zero thrust, the drag stops it
    assert math.hypot(rec[-1, 1] - at_hold[1], rec[-1, 2] - at_hold[2]) < 60.0
