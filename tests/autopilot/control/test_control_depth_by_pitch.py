"""Depth by pitch on a frame with no heave force (seed 002's torpedo, issue 17 item 1)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.layer import ControlLayer, depth_by_pitch
from autopilot.coordination.modes import Setpoints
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
