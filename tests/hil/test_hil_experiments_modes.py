"""DH_SPEED_M_S: ALT_HOLD holds a surge speed when asked (seed 001 7.2: heading tests at 1 knot)."""

from __future__ import annotations

from autopilot.coordination.modes import PARAMS, DepthHoldMode
from autopilot.params import ParamRegistry


def test_depth_hold_asks_for_surge_speed_only_when_set():
    reg = ParamRegistry(PARAMS)
    mode = DepthHoldMode(reg, None)
    setpoints, events = mode.run(None)
    assert setpoints.surge_speed_m_s is None and events == []     # default 0: hover, as before
    reg.set("DH_SPEED_M_S", 0.514)
    sp, _ = mode.run(None)
    assert sp.surge_speed_m_s == 0.514 and sp.depth_m == reg["DH_DEPTH_M"]
