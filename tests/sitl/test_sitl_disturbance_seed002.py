"""sitl --disturbance seed002[:SCALE][@START_S]: seed 002 section 5.1's f on the plant, from its start."""

from __future__ import annotations

import math

import pytest

from sitl.cli import parse_disturbance
from sitl.disturbance import seed002_disturbance, seed002_wrench


def test_the_disturbance_decays_to_the_paper_s_constants_and_pushes_against_f():
    assert seed002_disturbance(0.0) == pytest.approx((5.0, 6.0, 5.0))
    assert seed002_disturbance(30.0) == pytest.approx((3.0, 5.0, 4.0), abs=1e-9)
    # f is on the left of M v' + ... + f = tau: the wrench on the vehicle is -f on surge, pitch and yaw
    f1, f2, f3 = seed002_disturbance(1.0)
    assert seed002_wrench(1.0) == pytest.approx((-f1, 0.0, 0.0, 0.0, -f2, -f3))
    assert f1 == pytest.approx(math.exp(-1.4) + math.exp(-6.0 / 7.0) + 3.0)


def test_the_option_starts_it_late_and_scales_it():
    late = parse_disturbance("seed002@60")
    assert late(59.9) == (0.0,) * 6 and late(60.0) == pytest.approx(seed002_wrench(0.0))
    assert parse_disturbance("seed002:0.5@10")(11.0)[4] == pytest.approx(0.5 * seed002_wrench(1.0)[4])
    for bad in ("seed002@-1", "seed002:x", "seed002@nan", "seed003@5", "seed001"):
        assert parse_disturbance(bad) is None, bad
