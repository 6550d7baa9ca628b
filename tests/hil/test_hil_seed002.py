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
# Bounds from sensor seeds 0-2 over 60 s (docs/EXPERIMENTS.md, seed 002), the worst of each with a margin. On truth
# the navigation's drift during the start's fast turn (DVL lost 4-26 s) dominates: the law's own tracking is
# judged on the autopilot's estimate, the truth against a looser bound.
ESTIMATE_BAND_M, ESTIMATE_CONVERGED_S = 1.0, 15.0   # control alone: into 1 m on every axis by 15 s, for good
TRUTH_AFTER_S, TRUTH_BOUND_M = 15.0, 3.5            # on truth, every axis (worst measured 2.9 m after 10 s)
STEADY_STEP_SHARE = 0.3                             # last 20 s: largest input step per 0.1 s (worst 0.21)
RBF_MEAN = 2.0                                      # mean |f_NN - f| from 5 s on, N and N m (worst 1.55)


def _law_off(rig):
    gcs = rig.gcs
    gcs.send(gcs.mav.param_set_encode(1, 1, b"TRJ_LAW", 0.0, mavlink.MAV_PARAM_TYPE_REAL32))


def test_the_torpedo_tracks_seed_002s_trajectory_on_truth():
    flight = s2.fly(SEED002, seed=0, duration_s=DURATION_S, actions=[(15.0, _law_off)])
    res = s2.judge(flight)
    s = s2.series(flight)
    assert res["samples"] >= 10 * DURATION_S - 5
    assert np.allclose(np.abs(s["err"][0]), 4.0, atol=0.3), s["err"][0]       # the paper's start, on truth
    why = (res, flight["texts"])
    assert s2.convergence_time_s(s["est_t"], s["est_err"], ESTIMATE_BAND_M) <= ESTIMATE_CONVERGED_S, why
    assert np.abs(s["err"][s["t"] >= TRUTH_AFTER_S]).max() <= TRUTH_BOUND_M, why
    assert np.abs(s["err"][-1]).max() < 0.5 * np.abs(s["err"][0]).max()       # it did close in, on truth
    assert max(res["steady_input_step_max_share"]) <= STEADY_STEP_SHARE, res
    assert max(res["rbf_error_after_5s"]) <= RBF_MEAN, res
    # the law kept flying: no failsafe took the vehicle out of GUIDED, and TRJ_LAW 0 was refused mid-flight
    assert "set refused: TRJ_LAW: GUIDED flies by it here" in flight["texts"], flight["texts"]
    assert [t for t in flight["texts"] if t.startswith("Mode ")] == ["Mode ALT_HOLD", "Mode GUIDED"], flight["texts"]
