"""The loop-plant harness (tests/loop_plants.py) is exact: checked against fine Euler integration."""

import numpy as np
from loop_plants import HEADING, simulate_loop

from autopilot.adaptive.models import simulate_discrete, zoh_step


def test_exact_propagation_matches_fine_euler():
    K, tau = 0.0286, 3.35
    y_e, r_e = 0.0, 0.0
    h = 1e-4
    for _ in range(int(2.0 / h)):               # 2 s of Euler at 10 kHz with u = 100
        y_e, r_e = y_e + h * r_e, r_e + h * (-r_e + K * 100.0) / tau
    y_x, r_x = zoh_step(0.0, 0.0, 100.0, 2.0, K, tau)
    assert abs(r_x - r_e) < 1e-4 * abs(r_x)
    assert abs(y_x - y_e) < 1e-3 * abs(y_x)


def test_harness_delay_and_discrete_model_agree():
    # Open loop with a known input sequence: the fine-step harness must equal the
    # exact discrete model with the 6-sample delay (so the plant delay is 3 s exactly).
    u_seq = np.random.default_rng(3).choice([-100.0, 100.0], size=80)
    rec = simulate_loop(lambda k, t, ref, y, r: u_seq[k], lambda t: 0.0, 40.0, **HEADING)
    y_d, r_d = simulate_discrete(HEADING["K"], HEADING["tau_s"], 0.5, 6, u_seq)
    assert np.allclose(rec.y_true, y_d, atol=1e-9)
    assert np.allclose(rec.rate_true, r_d, atol=1e-9)
    assert np.all(rec.y_true[:7] == 0.0) and rec.y_true[8] != 0.0
