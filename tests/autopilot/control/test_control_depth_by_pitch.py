"""Depth by pitch on a frame with no heave force (seed 002's torpedo, issue 17 item 1)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer, depth_by_pitch
from autopilot.coordination.modes import Setpoints
from autopilot.vehicle import load_nominal_model
from tests.autopilot_stubs import nav_state, registry
from tools.harness import REPO

FRAMES = REPO / "params" / "frames"


def layer(frame: str, **params) -> ControlLayer:
    return ControlLayer(registry(**params), Allocator(load_frame(FRAMES / f"{frame}.yaml")))


def test_only_a_frame_without_heave_force_but_with_a_pitch_moment_dives_by_pitch():
    assert layer("torpedo").by_pitch is not None and layer("arctic").by_pitch is None
    assert not depth_by_pitch(Allocator(load_frame(FRAMES / "ship.yaml")).capability)      # no pitch moment


def test_deeper_noses_down_shallower_noses_up_with_no_heave_and_headway_held():
    ctl = layer("torpedo")
    nav = nav_state(depth_m=2.0, u_m_s=1.0)
    ctl.update(Setpoints(depth_m=6.0, heading_rad=0.0), nav, 0.05)
    surge, _, heave, _, pitch, _ = ctl.wrench
    assert heave == 0.0 and pitch < 0.0 and ctl.by_pitch.pitch_d_rad < 0.0      # nose down to go deeper
    assert surge > 0.0                       # the mode set no speed: DPP_SPEED keeps the headway
    ctl = layer("torpedo")                  # (a reset is bumpless: its next output is the preset, 0)
    ctl.update(Setpoints(depth_m=0.5, heading_rad=0.0), nav, 0.05)
    assert ctl.wrench[4] > 0.0 and ctl.by_pitch.pitch_d_rad > 0.0


def test_the_pitch_asked_is_the_flight_path_for_the_vertical_speed_and_is_bounded():
    ctl = layer("torpedo", DPP_W_KI=0.0)
    # 1 m short at 1.5 m/s: w_d = 0.3 m/s, theta_d = -atan(0.3 / 1.5)
    ctl.update(Setpoints(depth_m=3.0, heading_rad=0.0), nav_state(depth_m=2.0, u_m_s=1.5), 0.05)
    assert ctl.by_pitch.pitch_d_rad == pytest.approx(-math.atan2(0.3, 1.5))
    # slow: the speed floor DPP_MIN_SPEED, and the pitch stays within DPP_PITCH_MAX
    ctl.update(Setpoints(depth_m=30.0, heading_rad=0.0), nav_state(depth_m=2.0, u_m_s=0.0), 0.05)
    assert ctl.by_pitch.pitch_d_rad == pytest.approx(-math.radians(20.0))
    # the pitch loop damps the measured pitch rate
    still = dataclasses.replace(nav_state(depth_m=2.0, u_m_s=1.5), pitch_rad=-0.2)
    turning = dataclasses.replace(still, body_rate_rad_s=(0.0, -0.3, 0.0))
    ctl = layer("torpedo", DPP_W_KI=0.0)
    m_still = ctl.by_pitch.update(3.0, 0.0, still, 0.0, False)
    m_turning = ctl.by_pitch.update(3.0, 0.0, turning, 0.0, False)
    assert m_turning - m_still == pytest.approx(0.3 * 150.0)


def test_a_heave_frame_keeps_its_depth_loop_and_no_pitch_moment():
    ctl = layer("arctic")
    ctl.update(Setpoints(depth_m=6.0, heading_rad=0.0), nav_state(depth_m=2.0, u_m_s=1.0), 0.05)
    assert ctl.wrench[2] > 0.0 and ctl.wrench[4] == 0.0


def test_a_finned_vehicle_holds_its_speed_through_the_water_whatever_the_current_makes_over_the_ground():
    """Seed 000's current pushes the finned torpedo at 7 m/s over the ground: a speed loop on that speed
    cut the propeller, and the fins, whose lift needs the speed through the water, lost their authority.
    The thrust for 1.5 m/s is the same at 0 and at 7 m/s over the ground; the pitch for a dive too."""
    fins = FRAMES / "torpedo-fins.yaml"
    model = load_nominal_model(fins)
    runs = {}
    for ground_m_s in (1.5, 7.0, -3.0):
        ctl = ControlLayer(registry(SPD_FF_LIN=49.0, SPD_FF_QUAD=16.0), Allocator(load_frame(fins)), model)
        for k in range(400):                                         # 20 s: the speed estimate settles
            ctl.update(Setpoints(depth_m=8.0, heading_rad=0.0, surge_speed_m_s=1.5),
                       nav_state(depth_m=5.0, u_m_s=ground_m_s, time_s=10.0 + 0.05 * k), 0.05)
        runs[ground_m_s] = (ctl.wrench[0], ctl.by_pitch.pitch_d_rad)
    surge, pitch = runs[1.5]
    assert surge == pytest.approx(49.0 * 1.5 + 16.0 * 1.5 ** 2, rel=0.05)      # the drag at 1.5 m/s
    for other in (7.0, -3.0):
        assert runs[other][0] == pytest.approx(surge, rel=1e-6)
        assert runs[other][1] == pytest.approx(pitch, rel=1e-6) and pitch < 0.0
    arctic = layer("arctic", SPD_FF_LIN=0.0, SPD_FF_QUAD=0.0)       # a frame without fins: over the ground, as before
    arctic.update(Setpoints(depth_m=5.0, heading_rad=0.0, surge_speed_m_s=0.5), nav_state(u_m_s=1.5), 0.05)
    assert arctic.wrench[0] < 0.0
