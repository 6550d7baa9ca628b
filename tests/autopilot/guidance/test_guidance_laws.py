"""L1 and LOS path following on a kinematic vehicle with a lagging heading loop."""

import math

import pytest

from autopilot.guidance.geo import LocalFrame
from autopilot.guidance.laws import L1Guidance, LosGuidance, depth_profile, track
from autopilot.mathutil import wrap_pi

DT = 0.1


class Boat:
    """Unicycle whose heading follows the set-point through a first-order lag (tau 1.5 s)."""

    def __init__(self, n, e, yaw, speed=1.0, tau=1.5):
        self.n, self.e, self.yaw, self.speed, self.tau = n, e, yaw, speed, tau

    def step(self, heading_sp, rate_ff):
        rate = wrap_pi(heading_sp - self.yaw) / self.tau + rate_ff
        self.yaw = wrap_pi(self.yaw + rate * DT)
        self.n += self.speed * math.cos(self.yaw) * DT
        self.e += self.speed * math.sin(self.yaw) * DT


def fly(law, boat, a, b, seconds):
    crosses = []
    for _ in range(int(seconds / DT)):
        out = law.update(a, b, (boat.n, boat.e), boat.yaw, boat.speed, DT)
        boat.step(out.heading_rad, out.yaw_rate_rad_s)
        crosses.append(track(a, b, (boat.n, boat.e)).cross_m)
    return crosses


def test_track_geometry():
    t = track((0, 0), (10, 0), (4, 3))        # path due north, point 3 m east (right)
    assert (t.along_m, t.cross_m, t.length_m) == pytest.approx((4, 3, 10))
    t = track((0, 0), (0, 10), (4, 3))        # path due east, point 4 m north (left)
    assert t.cross_m == pytest.approx(-4) and t.path_angle_rad == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("make", [lambda: L1Guidance(k_s=8.0, l1_min_m=4.0), lambda: LosGuidance(8.0)],
                         ids=["L1", "LOS"])
@pytest.mark.parametrize("offset_m,yaw", [(20.0, 0.0), (-15.0, 0.0), (10.0, math.pi)])
def test_converges_to_straight_path_from_offset(make, offset_m, yaw):
    law = make()
    boat = Boat(0.0, offset_m, yaw)
    law.reset(boat.yaw)
    crosses = fly(law, boat, (0.0, 0.0), (2000.0, 0.0), 150.0)
    assert abs(crosses[0]) == pytest.approx(abs(offset_m), abs=1.0)
    assert max(abs(c) for c in crosses[-100:]) < 0.1           # last 10 s on the line
    assert math.cos(boat.yaw) > 0.99                           # heading along the path
    # No large overshoot to the other side.
    assert max(-math.copysign(1, offset_m) * c for c in crosses) < 0.15 * abs(offset_m)


@pytest.mark.parametrize("make", [lambda: L1Guidance(), lambda: LosGuidance()], ids=["L1", "LOS"])
def test_turns_through_a_corner(make):
    law = make()
    a, b, c = (0.0, 0.0), (60.0, 0.0), (60.0, 80.0)
    boat = Boat(0.0, 0.0, 0.0)
    law.reset(0.0)
    while math.hypot(boat.n - b[0], boat.e - b[1]) > 3.0:    # leg 1 until the acceptance radius
        out = law.update(a, b, (boat.n, boat.e), boat.yaw, 1.0, DT)
        boat.step(out.heading_rad, out.yaw_rate_rad_s)
        assert boat.n < 70
    crosses = fly(law, boat, b, c, 70.0)
    assert max(abs(x) for x in crosses) < 8.0                  # the turn stays near the corner
    assert abs(crosses[-1]) < 0.3
    assert boat.yaw == pytest.approx(math.pi / 2, abs=0.05)


def test_l1_heading_is_smooth_and_rate_bounded():
    law = L1Guidance(max_rate_rad_s=math.radians(10))
    law.reset(0.0)
    boat = Boat(0.0, 50.0, 0.0)
    previous = 0.0
    for _ in range(200):
        out = law.update((0, 0), (1000, 0), (boat.n, boat.e), boat.yaw, 1.0, DT)
        assert abs(wrap_pi(out.heading_rad - previous)) <= math.radians(10) * DT + 1e-9
        assert abs(out.yaw_rate_rad_s) <= math.radians(10) + 1e-12
        previous = out.heading_rad
        boat.step(out.heading_rad, out.yaw_rate_rad_s)


def test_l1_distance_law():
    law = L1Guidance(k_s=5.0, l1_min_m=4.0)
    law.reset(0.0)
    law.update((0, 0), (100, 0), (10, 0), 0.0, 2.0, DT)
    assert law.l1_m == pytest.approx(10.0)                      # l1 = k u_d
    law.update((0, 0), (100, 0), (10, 30), 0.0, 2.0, DT)
    assert law.l1_m == pytest.approx(math.hypot(30, 4))         # far off: sqrt(d^2 + e^2)


def test_los_heading_formula():
    out = LosGuidance(lookahead_m=10.0).update((0, 0), (100, 0), (5, 10), 0.0, 1.0, DT)
    assert out.heading_rad == pytest.approx(-math.atan(10 / 10))   # pi_p - atan(e / Delta)


def test_depth_profile():
    assert depth_profile(2.0, 12.0, 25.0, 100.0) == pytest.approx(4.5)
    assert depth_profile(2.0, 12.0, -5.0, 100.0) == 2.0
    assert depth_profile(2.0, 12.0, 500.0, 100.0) == 12.0
    assert depth_profile(2.0, 12.0, 25.0, 100.0, linear=False) == 12.0


def test_local_frame_round_trip_and_scale():
    f = LocalFrame(59.9, 10.7)
    n, e = f.to_ned(59.9 + 0.001, 10.7 + 0.001)
    assert n == pytest.approx(111.4, abs=0.5)                   # ~111 km per degree of latitude
    assert e == pytest.approx(111.4 * math.cos(math.radians(59.9)), abs=0.5)
    lat, lon = f.to_geo(n, e)
    assert (lat, lon) == pytest.approx((59.901, 10.701), abs=1e-9)
    assert LocalFrame(0.0, 179.9995).to_ned(0.0, -179.9995)[1] == pytest.approx(111.3, abs=0.5)
