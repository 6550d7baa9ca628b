"""The ship over MAVLink (tools/ship_hil.py): sitl's seed-003 ship with the paper's disturbance, the
autopilot in AUTO on a NAV_WAYPOINT mission at the surface, judged on ground truth; and the refusals."""

from __future__ import annotations

import pytest

from tools import ship_hil
from tools.mavclient import Refused
from tools.ship_table1 import PAPER


def test_the_autopilot_flies_seed_003_path_following_over_mavlink():
    """300 s of AUTO from seed 003's start (73 m off, at rest): the MAE of x_e, y_e and psi_e within the
    paper's Table 1, the heading error against the virtual ship's heading within 2 deg, never more than
    30 m from the virtual ship once settled, the vehicle announces itself as a surface boat and refuses
    ALT_HOLD. (With the paper's standoff of ~1 m, SHIP_STANDOFF 0, the heading chases the navigation's
    noise: psi_d - psi 50 deg over 100 s.)"""
    res = ship_hil.run(300.0)
    assert res["heartbeat_surface_boat"] and res["heartbeat_types"] == [11]
    assert res["alt_hold_refused"]                                  # no depth loop on a surface vessel
    assert ship_hil.ROVER_AUTO in res["heartbeat_modes"] and 3 not in res["heartbeat_modes"]   # Rover's AUTO
    assert res["samples"] > 2900
    assert res["mae_xe_m"] <= PAPER["ours"]["mae_xe_m"]
    assert res["mae_ye_m"] <= PAPER["ours"]["mae_ye_m"]
    assert res["mae_psie_deg"] <= PAPER["ours"]["mae_psie_deg"]      # eq. 18's psi~ (docs/EXPERIMENTS.md)
    assert res["mae_psid_deg"] <= 2.0                                # against the virtual ship's heading
    assert res["late_max_distance_m"] <= 30.0


@pytest.mark.parametrize("param, value, why", [
    ("SHIP_ARC_R_M", 1001.0, "does not fit"),
    ("SHIP_SPEED", 29.0, "beyond the ship"),
])
def test_a_path_or_speed_the_ship_cannot_fly_is_refused(param, value, why):
    with pytest.raises(Refused, match="refused: MAV_RESULT_DENIED") as exc:
        ship_hil.run(5.0, extra_params={param: value})
    assert why in str(exc.value)                          # the STATUSTEXT the refusal came with


def test_the_built_in_scenario_takes_the_runners_options(monkeypatch):
    """`auv run --scenario seed003-table1` passes seed, tlog, perturb (and params, law) to it; a
    current does not apply to it and is refused."""
    from tools.scenarios_lawnmower import SCENARIOS
    seen = {}
    monkeypatch.setattr(ship_hil, "run", lambda *a, **k: seen.update(args=a, kwargs=k) or {
        "mae_xe_m": 1.0, "mae_ye_m": 1.0, "mae_psie_deg": 9.0})
    res = SCENARIOS["seed003-table1"](seed=3, tlog=None, perturb="3:1", params={"SHIP_LAW": 1})
    assert seen["kwargs"]["perturb"] == "3:1" and seen["kwargs"]["extra_params"] == {"SHIP_LAW": 1}
    assert seen["args"][0] == 2195.0 and seen["args"][2] == 3
    assert not res["ok"] and res["failed"] == ["mae_psie_deg"]
    with pytest.raises(ValueError, match="does not apply"):
        SCENARIOS["seed003-table1"](current_ned_m_s=(0.0, 0.3, 0.0))
