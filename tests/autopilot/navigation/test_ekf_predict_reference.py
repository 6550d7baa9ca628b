"""The EKF's hot prediction (one ndarray.put for F) against its untouched reference
(``predict_reference``): state and covariance over a long random run with every kind of update."""

from __future__ import annotations

import math
import random

import numpy as np

from autopilot.navigation.ekf import COMPASS_GAIN_MASK, ErrorStateEKF

TOLERANCE = 1e-12          # relative, on state and covariance; the arithmetic is the same, so 0 is expected


def _ekf() -> ErrorStateEKF:
    e = ErrorStateEKF(gyro_nd=2e-4, accel_nd=3e-3, gyro_bias_rw=1e-5, accel_bias_rw=1e-4, pos_rw=0.05)
    e.set_state((1.0, -2.0, 5.0), (0.8, 0.1, 0.0), (0.93, 0.05, -0.03, 0.36), (1e-3, -2e-3, 5e-4),
                (0.01, -0.02, 0.005), np.diag([1.0] * 3 + [0.1] * 3 + [1e-3] * 3 + [1e-6] * 3 + [1e-4] * 3))
    return e


def _state(e: ErrorStateEKF) -> np.ndarray:
    return np.array([*e.p, *e.v, *e.q, *e.bg, *e.ba])


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(a - b) <= TOLERANCE * np.maximum(1.0, np.abs(b))))


def test_hot_predict_equals_the_reference_over_a_long_random_run():
    rng = random.Random(14)
    fast, ref = _ekf(), _ekf()
    fused = {"heading": 0, "dvl": 0, "depth": 0}
    for k in range(20000):                                       # 400 s at 50 Hz
        dt = 0.02 if rng.random() > 0.01 else rng.uniform(0.005, 0.06)   # an odd step now and then
        imu = (rng.gauss(0, 0.1), rng.gauss(0, 0.1), rng.gauss(0, 0.3),
               rng.gauss(0, 0.5), rng.gauss(0, 0.5), -9.80665 + rng.gauss(0, 0.5))
        fast.predict(dt, *imu)
        ref.predict_reference(dt, *imu)
        if k % 5 == 0:                                           # DVL, 10 Hz
            vb = [c + rng.gauss(0, 0.01) for c in ref.body_velocity()]
            results = []
            for e in (fast, ref):
                pred, Ht = e.body_velocity_model()
                results.append(e.fuse([m - p for m, p in zip(vb, pred, strict=True)], Ht.copy(),
                                      np.eye(3) * 1e-4, 11.3))
            assert results[0] == results[1]
            fused["dvl"] += results[0]
        if k % 2 == 0:                                           # compass heading, Schmidt update
            z = rng.gauss(0, 0.02)
            results = []
            for e in (fast, ref):
                yaw, h = e.heading_model()
                y = math.remainder(yaw + z - yaw, 2 * math.pi)
                results.append(e.fuse_scalar(y, h.copy(), 4e-4, 9.0, COMPASS_GAIN_MASK))
            assert results[0] == results[1]
            fused["heading"] += results[0]
        if k % 3 == 0:                                           # depth
            h = np.zeros(15)
            h[2] = 1.0
            y = rng.gauss(0, 0.05)                               # a residual the gate passes
            results = [e.fuse_scalar(y, h, 2.5e-3, 9.0) for e in (fast, ref)]
            assert results[0] == results[1]
            fused["depth"] += results[0]
        if k % 1000 == 999:
            assert _close(_state(fast), _state(ref)), k
            assert _close(fast.P, ref.P), k
    assert _close(_state(fast), _state(ref)) and _close(fast.P, ref.P)
    assert np.array_equal(fast.P, ref.P)                         # in fact bit for bit
    assert all(n > 100 for n in fused.values()), fused          # every update kind really ran


def test_process_noise_is_filterpys_piecewise_white_noise_model():
    # The EKF writes Q out instead of importing filterpy (start-up cost); filterpy stays the reference.
    from filterpy.common import Q_discrete_white_noise
    e = _ekf()
    for dt in (0.02, 0.005, 0.06):
        e._make_q(dt)
        ref = Q_discrete_white_noise(2, dt, e.accel_nd ** 2 / dt, block_size=3, order_by_dim=False)
        ref[0, 0] += e.pos_rw ** 2 * dt
        ref[1, 1] += e.pos_rw ** 2 * dt
        assert np.allclose(e._Q[0:6, 0:6], ref, rtol=1e-12, atol=0.0)
        assert e._Q[6, 6] == e.gyro_nd ** 2 * dt and e._Q[14, 14] == e.accel_bias_rw ** 2 * dt
