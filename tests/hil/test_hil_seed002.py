"""Seed 002's trajectory law over MAVLink (issue 17 item 3): the torpedo in GUIDED with TRJ_LAW 1, both real
processes, seed 002's disturbance injected by sitl, judged on sitl's truth (tools/seed002_hil.py).

From the paper's initial position relative to its 3-D trajectory ([14, 6, 4] against [10, 10, 0]) the
vehicle converges into the band by T_c and stays, without chattering, while its RBF estimate sits on
the disturbance sitl injects; switching the law off while GUIDED flies by it is refused.
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autopilot.control.predefined_time import SEED002
from tools import seed002_hil as s2

DURATION_S = 30.0
# Bounds from sensor seeds 0-2 (docs/EXPERIMENTS.md, seed 002): the worst of each figure with a margin.
CONVERGENCE_S = 12.0            # into BAND_M on every axis, for good
BAND_M = 1.0
CHATTER_SHARE = 0.15            # the largest input step after T_c per 0.1 s, share of the input's range
RBF_MEAN_N = 1.5                # mean |f_NN - f| per axis from 5 s on (N, N m)


def _refuse_law_off(rig):
    gcs = rig.gcs
    gcs.send(gcs.mav.param_set_encode(1, 1, b"TRJ_LAW", 0.0, mavlink.MAV_PARAM_TYPE_REAL32))


def test_the_torpedo_tracks_seed_002s_trajectory_on_truth():
    flight = s2.fly(SEED002, seed=0, duration_s=DURATION_S, actions=[(15.0, _refuse_law_off)])
    res = s2.judge(flight)
    s = s2.series(flight)
    assert res["samples"] >= 10 * DURATION_S - 5
    assert np.abs(s["err"][0]).tolist() == [4.0, 4.0, 4.0] or np.allclose(np.abs(s["err"][0]), 4.0, atol=0.3)
    assert s2.convergence_time_s(s["t"], s["err"], BAND_M) <= CONVERGENCE_S, res
    assert max(res["input_step_max_share"]) <= CHATTER_SHARE, res
    assert max(res["rbf_error_after_5s"]) <= RBF_MEAN_N, res
    # the law kept flying: GUIDED all along (no failsafe took the vehicle), TRJ_LAW 0 refused mid-flight
    assert "set refused: TRJ_LAW: GUIDED flies by it here" in flight["texts"], flight["texts"]
    assert not [t for t in flight["texts"] if t.startswith("Mode ") and t != "Mode GUIDED"
                and t != "Mode ALT_HOLD"], flight["texts"]
