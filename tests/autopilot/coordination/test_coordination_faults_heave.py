"""The heave thruster check under the paper's hard depth PD (seed 001 7.1.2, Kp 60 / Kd 40 per cm).

With the calibrated heave damping (1167 N s/m) the residual is sensitive to the navigation's
vertical-velocity error: 4 mm/s (one EKF sigma) is 5 N, and near the smallest judged demand
(FS_THR_MIN x 120 N) that is a 30 % "fault". params/scenarios/ident-depth.yaml tripped it at
135 s (heave -38 %); the same schedule in process trips it at the same time when the bound
leaves the navigation error out, and stays quiet with it (faults._NAV_SIGMAS)."""

from __future__ import annotations

import math

import pytest
from test_coordination_faults import closed_loop

from autopilot.coordination import faults
from autopilot.coordination.modes import Setpoints

REFS_M = [0.0, 0.3, -0.3, 0.0, 0.3, 0.0]


def depth_steps(duration_s: float = 140.0, seed: int = 0):
    """ident-depth's former schedule (5.0 -> 5.3 -> 4.7 -> 5.0 -> 5.3 -> 5.0 m, every 25 s) under the paper's
    PD: its 0.6 m step saturates the vertical pair, the hard case for the check (the scenario now steps 0.3 m)."""
    def setpoints(t):
        return Setpoints(depth_m=5.0 + REFS_M[min(len(REFS_M) - 1, max(0, int((t - 5.0) // 25)))],
                         heading_rad=math.radians(100.0))
    return closed_loop(duration_s, setpoints=setpoints, start_depth_m=5.0, arm_after_s=-1.0, seed=seed,
                       defaults={"DEP_KP": 294.2, "DEP_KD": 196.1, "DEP_KI": 0.0})


# The four-beam DVL (sitl/dvl.py) measures the vertical velocity 2.4 x tighter than the single-axis
# model ident-depth tripped with, so the trip without the navigation term is rarer: of sensor seeds
# 0-10 only 9 trips (at 134 s, heave +37 %); the single-axis model tripped seeds 0 and 2 of 0-2.
TRIP_SEED = 9


@pytest.mark.parametrize("seed", [0, TRIP_SEED])
def test_hard_depth_steps_do_not_trip_the_heave_check(seed):
    onsets, mon = depth_steps(seed=seed)
    assert not onsets, [(t, e.text) for t, e in onsets]
    assert "heave" in mon.ratio                       # judged all along, not asleep


def test_without_the_navigation_error_in_the_bound_it_trips(monkeypatch):
    monkeypatch.setattr(faults, "_NAV_SIGMAS", 0.0)
    onsets, _ = depth_steps(seed=TRIP_SEED)
    assert [e.fault for _, e in onsets] == ["thruster"] and "heave" in onsets[0][1].text
    assert onsets[0][0] == pytest.approx(135.2, abs=1.0)   # as in flight (ident-depth, 135.2 s)
