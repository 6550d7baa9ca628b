"""The ice canopy (sitl/ice.py): the draft map (level ice, ridges, open water), the ice file and its refusals
naming the line, the upward sonar and the homing transponder (geometry, latency, noise as documented),
GPS only in open water, and the contacts counted on truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.dynamics import initial_state
from sitl.environment import Environment
from sitl.ice import (
    SOUND_SPEED_M_S,
    HomingTransponder,
    IceCanopy,
    IceError,
    Opening,
    Ridge,
    Transponder,
    UnderIce,
    UpwardSonar,
    load_ice,
)
from sitl.sensors import SensorSuite


def _canopy() -> IceCanopy:
    return IceCanopy(1.5, [Ridge(80, -50, 80, 50, 8.0, 20.0)], [Opening(0, 0, 0, 0, 30.0)], Transponder(0, 0, 2))


def test_draft_is_level_ice_with_keels_and_nothing_in_open_water():
    c = _canopy()
    assert c.draft_m(0.0, 0.0) == 0.0 and c.draft_m(14.9, 0.0) == 0.0 and c.open_water(10.0, 10.0)
    assert c.draft_m(15.1, 0.0) == 1.5 and c.draft_m(200.0, 0.0) == 1.5
    assert c.draft_m(80.0, 0.0) == pytest.approx(8.0)                 # on the keel line
    assert c.draft_m(85.0, 0.0) == pytest.approx(4.0)                 # half way down its flank
    assert c.draft_m(89.0, 0.0) == 1.5                                # the keel's draft is below the level there
    assert c.draft_m(80.0, 55.0) == pytest.approx(4.0)                # its end is rounded the same way


def test_the_shipped_canopy_loads_by_name(tmp_path):
    c = load_ice("transect")
    assert c.transponder == Transponder(0.0, 0.0, 2.0) and c.draft_m(0.0, 0.0) == 0.0
    assert max(r.keel_m for r in c.ridges) == 13.0 and c.level_draft_m == 1.5
    assert max(c.draft_m(n, 0.0) for n in range(0, 400)) > 9.0        # ridges across the transect


@pytest.mark.parametrize("text, line, words", [
    ("draft_m 1.5\nhole 0 0 15\nkeel 1 2 3\n", 3, "unknown statement 'keel'"),
    ("draft_m 1.5\nhole 0 0\n", 2, "hole takes 3 numbers"),
    ("hole 0 0 15\nridge 0 0 10 x 5 5\n", 2, "not a number"),
    ("hole 0 0 15\ndraft_m -1\n", 2, "draft_m must be > 0"),
    ("hole 0 0 15\nlead 0 0 10 10 0\n", 2, "width must be > 0"),
    ("hole 0 0 15\ntransponder 0 0 2\ntransponder 1 1 2\n", 3, "only one transponder"),
    ("hole 0 0 nan\n", 1, "finite"),
])
def test_a_bad_line_is_refused_naming_it(tmp_path, text, line, words):
    p = tmp_path / "bad.ice"
    p.write_text(text)
    with pytest.raises(IceError) as exc:
        load_ice(p)
    assert f"{p}:{line}:" in str(exc.value) and words in str(exc.value)


def test_a_canopy_without_open_water_or_with_a_keel_above_the_ice_is_refused(tmp_path):
    p = tmp_path / "closed.ice"
    p.write_text("draft_m 1.5\nridge 0 0 10 0 5 10\n")
    with pytest.raises(IceError, match="needs open water"):
        load_ice(p)
    p.write_text("draft_m 2.0\nhole 0 0 10\nridge 0 0 10 0 1.5 10\n")
    with pytest.raises(IceError, match="not below the level ice"):
        load_ice(p)
    with pytest.raises(IceError, match="cannot read ice file"):
        load_ice(tmp_path / "missing.ice")


def test_the_cli_refuses_a_bad_ice_file_and_names_the_line(tmp_path, capsys):
    from sitl.cli import main

    p = tmp_path / "bad.ice"
    p.write_text("hole 0 0 15\nridge 1 2\n")
    assert main(["--ice", str(p), "--duration", "1"]) == 2
    assert f"{p}:2: ridge takes 6 numbers" in capsys.readouterr().err


def _state(n=0.0, e=0.0, depth=10.0, roll=0.0, pitch=0.0):
    return list(initial_state((n, e, depth), (roll, pitch, 0.0)))


def test_the_upward_sonar_sees_the_ice_underside_or_the_surface():
    c = _canopy()
    s = UpwardSonar(np.random.SeedSequence(1), top_m=0.35, rate_hz=5.0, noise_m=0.0)
    assert s.sample(0.0, _state(100.0, depth=10.0), c) == pytest.approx(10.0 - 0.35 - 1.5)
    assert s.sample(0.1, _state(100.0), c) is None                        # 5 Hz: not due
    assert s.sample(0.2, _state(80.0, depth=10.0), c) == pytest.approx(10.0 - 0.35 - 8.0)   # under the keel
    assert s.sample(0.4, _state(0.0, depth=6.0), c) == pytest.approx(6.0 - 0.35)   # open water: the surface
    assert s.sample(0.6, _state(100.0, depth=1.6), c) == s.min_range_m            # against the ice: at most min
    tilted = s.sample(0.8, _state(100.0, depth=10.0, pitch=math.radians(20.0)), c)
    assert tilted == pytest.approx((10.0 - 0.35 - 1.5) / math.cos(math.radians(20.0)), rel=1e-6)
    deep = UpwardSonar(np.random.SeedSequence(1), 0.35, max_range_m=50.0, noise_m=0.0)
    assert math.isnan(deep.sample(0.0, _state(100.0, depth=80.0), c))             # beyond its range: no return


def test_the_upward_sonar_noise_is_as_documented():
    c = _canopy()
    s = UpwardSonar(np.random.SeedSequence(2), 0.35, rate_hz=5.0, noise_m=0.05)
    r = np.array([s.sample(0.2 * k, _state(100.0, depth=20.0), c) for k in range(2000)])
    assert r.mean() == pytest.approx(20.0 - 0.35 - 1.5, abs=0.005) and r.std() == pytest.approx(0.05, rel=0.1)


def test_the_transponder_gives_range_and_bearing_after_the_acoustic_travel():
    tp = Transponder(0.0, 0.0, 2.0)
    h = HomingTransponder(np.random.SeedSequence(3), period_s=2.0, range_sd_m=0.0, bearing_sd_deg=0.0)
    x = _state(300.0, 400.0, 20.0)
    assert h.step(0.0, x, tp) is None                                     # taken now, not here yet
    slant = math.sqrt(300 ** 2 + 400 ** 2 + 18 ** 2)
    latency = 2.0 * slant / SOUND_SPEED_M_S + 0.1
    assert h.step(latency - 0.02, x, tp) is None
    fix = h.step(latency + 0.01, x, tp)
    assert fix.time_s == 0.0 and fix.range_m == pytest.approx(slant)
    assert fix.bearing_rad == pytest.approx(math.atan2(-400.0, -300.0))   # from the vehicle to the hole
    assert fix.elevation_rad == pytest.approx(math.atan2(18.0, 500.0))
    assert h.step(1.0, x, tp) is None and h.step(2.0, x, tp) is None                   # every 2 s
    assert h.step(2.0 + latency + 0.01, x, tp).time_s == 2.0


def test_the_transponder_noise_is_as_documented():
    tp = Transponder(0.0, 0.0, 2.0)
    h = HomingTransponder(np.random.SeedSequence(4), period_s=1.0, range_sd_m=0.3, bearing_sd_deg=0.5)
    x = _state(200.0, 0.0, 15.0)
    fixes = [f for k in range(3000) if (f := h.step(float(k), x, tp)) is not None]
    assert len(fixes) > 2900
    r = np.array([f.range_m for f in fixes])
    b = np.degrees(np.array([f.bearing_rad for f in fixes]))
    assert r.std() == pytest.approx(0.3, rel=0.1) and abs(r.mean() - math.hypot(200.0, 13.0)) < 0.03
    assert abs(b).mean() == pytest.approx(180.0, abs=0.05) and (180.0 - abs(b)).std() == pytest.approx(0.5, rel=0.1)


def test_gps_fixes_only_in_open_water():
    env = Environment(ice=_canopy())
    cfg = {"gps": {"rate_hz": 5, "noise_h_m": 0.0, "noise_v_m": 0.0, "max_depth_m": 0.4}}
    suite = SensorSuite(cfg, env, 0)
    fix_in_hole = suite.sample(0.0, _state(0.0, depth=0.35), lambda: [0.0] * 6)
    under_ice = suite.sample(0.2, _state(100.0, depth=0.35), lambda: [0.0] * 6)
    assert fix_in_hole.gps_new and fix_in_hole.gps_fix
    assert under_ice.gps_new and not under_ice.gps_fix


def test_contacts_are_counted_on_truth_once_per_touch():
    under = UnderIce(_canopy(), top_m=0.35, seed=0)
    texts = []
    for depth, contacts in ((10.0, 0), (1.6, 1), (1.5, 1), (5.0, 1), (1.7, 2)):
        texts.append(under.check(10.0, _state(100.0, depth=depth)))
        assert under.contacts == contacts
    assert texts[1].startswith("Ice contact 1 at 10.0 s") and texts[2] is None and texts[4].startswith("Ice contact 2")
    assert under.min_clearance_m == pytest.approx(1.5 - 0.35 - 1.5)
    assert under.check(11.0, _state(0.0, depth=0.3)) is None and under.contacts == 2     # the hole: no ice
    assert dict(under.truth(_state(100.0, depth=5.0))) == {b"SIM_ICE_DR": 1.5, b"SIM_ICE_CL": pytest.approx(3.15),
                                                             b"SIM_ICE_N": 2.0}
    assert under.truth(_state(0.0))[1][1] == math.inf and under.figures()["ice_contacts"] == 2


def test_the_sim_link_carries_the_upward_range_and_the_transponder_fix():
    from pymavlink.dialects.v20 import common as mavlink

    from sitl.server import UdpPeerSocket

    sock = UdpPeerSocket(("127.0.0.1", 0))             # the sim link's codec: the bytes on the wire
    under = UnderIce(_canopy(), top_m=0.35, seed=0)
    x = _state(200.0, depth=10.0)
    try:
        mav = mavlink.MAVLink(None)
        seen = {}
        for k in range(150):                               # 3 s of frames at 50 Hz
            for m in mav.parse_buffer(under.messages(k * 20_000, x, sock.wire.encode)) or []:
                seen.setdefault(m.get_type(), m)
        up, fix = seen["DISTANCE_SENSOR"], seen["LANDING_TARGET"]
        assert up.orientation == mavlink.MAV_SENSOR_ROTATION_PITCH_90
        assert abs(up.current_distance / 100.0 - (10.0 - 0.35 - 1.5)) < 0.3
        assert fix.frame == mavlink.MAV_FRAME_LOCAL_NED and fix.time_usec == 0
        assert abs(fix.distance - math.dist((200.0, 0.0, 10.0), (0.0, 0.0, 2.0))) < 1.5
        assert abs(abs(fix.angle_x) - math.pi) < 0.05                        # the hole is south of it
    finally:
        sock.sock.close()
