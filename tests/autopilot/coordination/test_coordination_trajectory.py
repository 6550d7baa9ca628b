"""TRJ_LAW (coordination/trajectory.py): seed 002's law is selectable only on a frame that can fly it; elsewhere
the PARAM_SET is refused with the unchanged value and a STATUSTEXT, and gains out of range are refused."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.coordination.modes import GUIDED
from autopilot.coordination.trajectory import actuated_model, can_fly
from autopilot.vehicle import axis_capability, load_frame, load_nominal_model
from tools.bench.inprocess import InProcessLoop

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


@pytest.mark.parametrize("frame, flies", [("torpedo", True), ("arctic", False), ("ship", False),
                                          ("ship-seed003", False)])
def test_only_a_surge_pitch_yaw_frame_can_fly_it(frame, flies):
    assert can_fly(axis_capability(load_frame(f"params/frames/{frame}.yaml"))) is flies


def test_the_actuated_model_is_the_torpedo_frame_s_table_1():
    m = actuated_model(load_nominal_model("params/frames/torpedo.yaml"))
    assert m.inertia == (196.0, 181.0, 181.0)                 # m - X_udot, I_yy - M_qdot, I_zz - N_rdot
    assert m.linear == (-49.0, -140.0, -160.0) and m.quadratic == (-16.0, -62.0, -78.0)
    assert m.weight_bg_n_m == pytest.approx(183.0 * 9.81 * 0.0196)


def _set(ap, name: str, value: float) -> list[str]:
    """PARAM_SET from a ground station: the STATUSTEXTs it caused (the echo is the protocol's, tested there)."""
    sent = []
    ap.gcs.link.send = sent.append
    ap.gcs.handle(mavlink.MAVLink_param_set_message(1, 1, name.encode(), value, REAL32), 0.0)
    return [m.text for m in sent if m.get_type() == "STATUSTEXT"]


def test_selecting_the_law_on_the_arctic_auv_is_refused_and_changes_nothing():
    ap = InProcessLoop(vehicle="arctic").autopilot
    assert ap.trajectory is None
    for law in (1, 2, 3):
        texts = _set(ap, "TRJ_LAW", law)
        assert ap.params["TRJ_LAW"] == 0
        assert "set refused: TRJ_LAW: not a surge/pitch/yaw frame" in texts, texts


def test_on_the_torpedo_the_law_is_selected_and_guided_then_needs_no_sway():
    ap = InProcessLoop(vehicle="torpedo").autopilot
    guided = ap.modes.modes[GUIDED]
    assert ap.modes.missing_axes(guided) == ["sway"]          # TRJ_LAW 0: GUIDED's station keeping needs sway
    texts = _set(ap, "TRJ_LAW", 1)
    assert ap.params["TRJ_LAW"] == 1 and not texts
    assert ap.modes.missing_axes(guided) == []


@pytest.mark.parametrize("name, value", [("TRJ_LAW", 4), ("TRJ_BETA", 1.0), ("TRJ_TC", 0.0), ("TRJ_K1", -1.0),
                                         ("TRJ_NN_WMAX", 0.0)])
def test_gains_out_of_range_are_refused(name, value):
    ap = InProcessLoop(vehicle="torpedo").autopilot
    before = ap.params[name]
    texts = _set(ap, name, value)
    assert ap.params[name] == before
    assert any(t.startswith("set refused") for t in texts), texts
