"""DH_SPEED_M_S: ALT_HOLD holds a surge speed when asked (seed 001 7.2: heading tests at 1 knot)."""

from __future__ import annotations

from autopilot_stubs import nav_state, registry

from autopilot.coordination.modes import DepthHoldMode


def test_depth_hold_asks_for_surge_speed_only_when_set():
    reg = registry(DH_DEPTH_M=5.0)
    mode = DepthHoldMode(reg, None)
    mode.enter(nav_state(depth_m=0.3))
    setpoints, events = mode.run(nav_state())
    assert setpoints.surge_speed_m_s is None and events == []     # default 0: hover, as before
    reg.set("DH_SPEED_M_S", 0.514)
    sp, _ = mode.run(nav_state())
    assert sp.surge_speed_m_s == 0.514 and sp.depth_m == 5.0
