"""Seed 000's goal scenario's judge (tools/seed000_goal.py) on made-up series: what it measures."""

from __future__ import annotations

import math

import pytest

from autopilot.guidance.geo import LocalFrame
from tools.scenarios_lawnmower import ORIGIN
from tools.seed000_goal import judge, start_and_goal_ned_m, target_function


def series_along_the_leg(heading_offset_deg: float, pitch_deg: float, reach_goal: bool):
    """A vehicle that flies straight from the start to the goal at 5 m/s, pointing heading_offset off it."""
    frame = LocalFrame(*ORIGIN)
    start, goal = start_and_goal_ned_m()
    length = math.dist(start, goal)
    bearing = math.atan2(goal[1] - start[1], goal[0] - start[0])
    truth, attitude = [], []
    steps = int(length / 5.0 / 0.1)
    for k in range(steps + 1):
        f = min(k / steps, 1.0) if reach_goal else 0.5 * k / steps
        n, e, d = (s + f * (g - s) for s, g in zip(start, goal, strict=True))
        lat, lon = frame.to_geo(n, e)
        t = 100.0 + 0.1 * k
        truth.append((t, lat, lon, d))
        attitude.append((t, math.radians(pitch_deg), bearing + math.radians(heading_offset_deg)))
    reached = [(100.0, 2)] + ([(truth[-1][0], 3)] if reach_goal else [])
    setpoints = {"SP_HDG": [(90.0 + 0.5 * k, math.degrees(bearing)) for k in range(2 * int(length / 5.0) + 40)],
                 "SP_PIT": [(90.0 + 0.5 * k, 0.0) for k in range(2 * int(length / 5.0) + 40)]}
    return {"truth": truth, "attitude": attitude, "reached": reached}, setpoints


def test_the_judge_measures_the_controllers_error_against_their_set_points_on_truth():
    series, sp = series_along_the_leg(3.0, -2.0, reach_goal=True)
    row = judge(series, sp)
    assert row["leg_flown"] and row["goal_reached"] and row["goal_closest_true_m"] < 1.0
    assert row["heading_error_mae_deg"] == pytest.approx(3.0, abs=0.01)
    assert row["pitch_error_mae_deg"] == pytest.approx(2.0, abs=0.01)
    assert row["heading_vs_los_mae_deg"] == pytest.approx(3.0, abs=0.05)
    short, sp = series_along_the_leg(0.0, 0.0, reach_goal=False)
    row = judge(short, sp)
    assert not row["goal_reached"] and row["goal_closest_true_m"] > 500.0
    assert judge({"truth": [], "attitude": [], "reached": []}, sp) == {"leg_flown": False}


def test_eq_28_weighs_error_fin_and_rate():
    assert target_function([0.1, 0.1], [0.0, 0.0], [0.0, 0.0]) == pytest.approx(0.005)
    assert target_function([0.0], [0.2], [0.1], alpha1=1.0, beta1=2.0, gamma1=3.0) == pytest.approx(
        0.5 * (2.0 * 0.04 + 3.0 * 0.01))


def test_the_goal_counts_on_truth_and_the_heading_swing_off_the_leg_is_measured():
    series, sp = series_along_the_leg(3.0, 0.0, reach_goal=True)
    row = judge(series, sp)
    assert row["heading_off_leg_max_deg"] == pytest.approx(3.0, abs=0.01)
    frame = LocalFrame(*ORIGIN)
    # the same flight 50 m to the side: the autopilot said "reached", truth says not within 30 m
    shifted = []
    for t, lat, lon, d in series["truth"]:
        n, e = frame.to_ned(lat, lon)
        shifted.append((t, *frame.to_geo(n - 35.4, e + 35.4), d))
    row = judge({**series, "truth": shifted}, sp)
    assert row["goal_reported_reached"] and not row["goal_reached"]
    assert row["goal_closest_horizontal_true_m"] == pytest.approx(50.0, abs=0.5)
