"""Seed 000's orientation laws: DAFNOC (eqs. 14-22) and the hedge-algebra controller."""

from __future__ import annotations

import math

import pytest

from autopilot.control.allocation import Allocator, load_frame
from autopilot.control.dafnoc import Dafnoc, DafnocGains, fuzzy_basis, projected_update, robust_term
from autopilot.control.hedge_algebra import HaGains, HedgeAlgebraController, quantified_labels
from autopilot.control.layer import ControlLayer
from autopilot.coordination.modes import Setpoints
from autopilot.params import ParamError
from tests.autopilot_stubs import nav_state, registry
from tools.harness import REPO


def dafnoc_gains(**changes) -> DafnocGains:
    return DafnocGains.from_params(registry(**changes))


def test_the_fuzzy_basis_is_normalised_and_peaks_on_the_rule_at_the_input():
    xi = fuzzy_basis(0.0, 0.0, 0.5, 0.2)
    assert sum(xi) == pytest.approx(1.0) and len(xi) == 25 and max(xi) == xi[12]       # the centre rule
    corner = fuzzy_basis(-0.5, 0.2, 0.5, 0.2)
    assert max(corner) == corner[4]                                                       # set 0 x set 4


def test_the_projection_keeps_the_weights_inside_their_bound():
    theta = [0.0] * 25
    xi = fuzzy_basis(0.1, 0.0, 0.5, 0.2)
    for _ in range(20_000):                          # a persistent error would grow them without end
        step = projected_update(theta, xi, 1.0, 5.0, 0.8)
        theta = [t + 0.01 * s for t, s in zip(theta, step)]
    assert math.sqrt(sum(t * t for t in theta)) <= 0.8 * 1.05        # Euler steps drift by O(dt^2)
    law = Dafnoc(dafnoc_gains(DAF_M=0.5, DAF_GAMMA=50.0))
    for _ in range(2000):
        law.update(1.0, 0.0, 0.05)
    assert math.sqrt(sum(t * t for t in law.theta)) <= 0.5 + 1e-12          # the law's own steps stay inside
    free = projected_update([0.0] * 25, xi, 1.0, 5.0, 0.8)
    assert free == pytest.approx([5.0 * x for x in xi])                                 # inside: gamma e xi


def test_the_robust_term_saturates_outside_its_boundary_layer():
    assert robust_term(0.5, 0.3, 0.1) == 0.3 and robust_term(-0.5, 0.3, 0.1) == -0.3
    assert robust_term(0.05, 0.3, 0.1) == pytest.approx(0.15)


def fly(law, seconds=80.0, target_deg=40.0, disturbance=0.0):
    """A damped inertia, I y'' = -d y' + b u + w (seed 002's hull in yaw with 15 N m of rudder)."""
    inertia, damping, authority, dt = 181.0, 160.0, 15.0, 0.05
    target_rad = math.radians(target_deg)
    y = rate = 0.0
    trace = []
    for k in range(int(seconds / dt)):
        if isinstance(law, Dafnoc):
            u = law.update(target_rad, y, dt)
        else:
            u = law.update(target_rad, y, rate, dt)
        accel = (-damping * rate + authority * u + disturbance) / inertia
        rate += accel * dt
        y += rate * dt
        trace.append((k * dt, y, u))
    return trace


@pytest.mark.parametrize("make", [lambda: Dafnoc(dafnoc_gains()),
                                  lambda: HedgeAlgebraController(HaGains.from_params(registry()))])
def test_each_law_brings_the_channel_to_its_reference_and_holds_it(make):
    trace = fly(make())
    late = [abs(math.degrees(y) - 40.0) for t, y, _ in trace if t >= 60.0]
    assert max(late) < 2.0, max(late)
    assert all(-1.0 <= u <= 1.0 for _, _, u in trace)


def test_dafnoc_adapts_to_a_steady_disturbance_the_robust_term_alone_does_not_hold():
    law = Dafnoc(dafnoc_gains())
    trace = fly(law, seconds=300.0, disturbance=-5.0)           # a third of the rudder's moment
    assert abs(math.degrees(trace[-1][1]) - 40.0) < 0.5
    assert law.last["u_f"] > 0.3                      # the network carries the disturbance's share
    frozen = Dafnoc(dafnoc_gains(DAF_GAMMA=0.0))     # no adaptation: the robust term alone
    assert abs(math.degrees(fly(frozen, seconds=300.0, disturbance=-5.0)[-1][1]) - 40.0) > 2.0


def test_hedge_algebra_quantification_orders_the_labels_with_w_at_theta():
    labels = quantified_labels(0.5, 0.5)
    assert labels == pytest.approx([0.0, 0.125, 0.25, 0.5, 0.75, 0.875, 1.0])
    skewed = quantified_labels(0.4, 0.6)
    assert skewed == sorted(skewed) and skewed[3] == 0.4
    law = HedgeAlgebraController(HaGains(0.4, 0.6, 0.5, 0.2, 1.0))
    assert law.update(0.0, 0.0, 0.0) == pytest.approx(0.0)                     # no error, no rudder
    outs = [law.update(e, 0.0, 0.0) for e in (0.05, 0.1, 0.2, 0.4)]
    assert outs == sorted(outs) and outs[0] > 0.0 and law.update(1.0, 0.0, 0.0) == pytest.approx(1.0)
    assert law.update(0.1, 0.0, 0.1) < law.update(0.1, 0.0, 0.0)                # the rate damps


def test_ori_law_flies_a_vehicle_that_dives_by_pitch_and_is_refused_on_one_that_does_not():
    frames = REPO / "params" / "frames"
    reg = registry()
    ControlLayer(reg, Allocator(load_frame(frames / "arctic.yaml")))
    with pytest.raises(ParamError, match="dives by pitch"):
        reg.set("ORI_LAW", 1)
    assert reg["ORI_LAW"] == 0
    reg = registry()
    ctl = ControlLayer(reg, Allocator(load_frame(frames / "torpedo-fins.yaml")))
    reg.set("ORI_LAW", 2)
    ctl.update(Setpoints(depth_m=5.0, heading_rad=0.5), nav_state(depth_m=5.0, u_m_s=1.5), 0.05)
    expected = ctl.orientation.hedge["heading"].last["u"] * ctl.allocator.capability[5]
    assert ctl.wrench[5] == pytest.approx(expected) and ctl.wrench[5] > 0.0


def test_dafnoc_does_not_adapt_while_its_command_cannot_be_given():
    """A fin without flow (or at its stop) gives nothing: adapting then would wind the weights up."""
    law = Dafnoc(dafnoc_gains())
    for _ in range(200):
        law.update(0.05, 0.0, 0.05, limited=True)
    assert law.theta == [0.0] * 25
    for _ in range(200):
        law.update(0.05, 0.0, 0.05)
    assert any(t != 0.0 for t in law.theta)
