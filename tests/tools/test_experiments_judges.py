"""The experiment judges' arithmetic on made-up records (no simulation): step
figures, law-switch counting, the heading wrap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tools.experiments import Series, law_switches, step_figures


def test_step_figures_of_a_known_response():
    t = np.arange(0.0, 100.0, 0.1)
    # 0 -> 20 deg at t = 10: a first-order approach plus a decaying swing past the target
    y = np.where(t < 10, 0.0, 20.0 * (1 - np.exp(-(t - 10) / 3.0)) + 6.0 * np.sin(np.clip(t - 10, 0, None) / 4.0)
                 * np.exp(-np.clip(t - 10, 0, None) / 8.0))
    u = Series(t, np.where(t < 10, 0.0, 50.0))
    (s,) = step_figures(t, y, [(0.0, 0.0), (10.0, 20.0)], u)
    past = (y[t >= 10] - 20.0).max()
    assert s.step_deg == 20.0
    assert s.overshoot_pct == pytest.approx(past / 20.0 * 100.0, rel=1e-6)
    assert s.overshoot_pct > 1.0
    inside = np.abs(20.0 - y) <= 0.4
    last_out = t[(t >= 10) & ~inside][-1]
    assert s.settling_s == pytest.approx(last_out + 0.1 - 10.0, abs=1e-6)
    assert s.effort == pytest.approx(50.0 * (t[-1] - 10.0), rel=1e-3)
    assert s.iae_deg_s > 0 and s.steady_error_deg < 0.1


def test_steps_go_the_short_way_round():
    t = np.arange(0.0, 60.0, 0.5)
    # 123 -> 313 deg is -170 deg the short way: heading falls to 313 - 360 = -47
    y = np.where(t < 10, 123.0, 123.0 - 170.0 * np.clip((t - 10) / 20.0, 0, 1))
    (s,) = step_figures(t, y, [(0.0, 123.0), (10.0, 313.0)])
    assert s.step_deg == pytest.approx(-170.0)
    assert s.overshoot_pct == pytest.approx(0.0, abs=1e-9)
    assert s.settling_s < 30.0 and s.steady_error_deg < 1e-9


def test_a_step_that_never_settles_has_infinite_settling_time():
    t = np.arange(0.0, 50.0, 0.5)
    y = np.where(t < 10, 0.0, 20.0 + 5.0 * np.sin(t))
    (s,) = step_figures(t, y, [(0.0, 0.0), (10.0, 20.0)])
    assert math.isinf(s.settling_s)


def test_law_switches_count_fallbacks_and_returns():
    law = Series(np.arange(8.0), np.array([0, 0, 1, 1, 0, 0, 1, 2], dtype=float))
    to_fixed, to_adaptive, events = law_switches(law)
    assert (to_fixed, to_adaptive) == (1, 2)
    assert [e[1] for e in events] == ["adaptive", "fixed", "adaptive"]


def test_identification_is_judged_against_the_drawn_plant_when_there_is_one():
    from types import SimpleNamespace

    from tools.experiments import ident_reference
    assert ident_reference(SimpleNamespace(extra={}, perturb=None)) == "paper"
    assert ident_reference(SimpleNamespace(extra={}, perturb="3:1")) == "plant"
    assert ident_reference(SimpleNamespace(extra={"reference": "paper"}, perturb="3:1")) == "paper"
    with pytest.raises(ValueError, match="neither paper nor plant"):
        ident_reference(SimpleNamespace(extra={"reference": "truth"}, perturb=None))
