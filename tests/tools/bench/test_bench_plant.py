"""The benches' numpy peer computes the plant's own equations (else its ratio means nothing)."""

import numpy as np

from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.vehicle import load_vehicle
from tools.bench.plant import NumpyPlant


def test_numpy_peer_equals_the_reference_derivative_over_random_states():
    rng = np.random.default_rng(1)
    for name in ("arctic", "torpedo"):
        env = Environment(current_ned_m_s=np.array([0.3, -0.2, 0.05]))
        plant = Plant(load_vehicle(name, env), env)
        peer = NumpyPlant(plant)
        for _ in range(200):
            x = np.array(initial_state((0.0, 0.0, rng.uniform(-1.0, 20.0))), float)
            q = rng.normal(size=4)
            x[3:7] = q / np.linalg.norm(q)
            x[7:13] = rng.normal(scale=(1.0, 0.5, 0.5, 0.3, 0.3, 0.5))
            tau = rng.normal(scale=50.0, size=6)
            ref = plant.reference_derivative(x, tau)
            np.testing.assert_allclose(peer.derivative(x, tau), ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(plant.derivative(list(x), list(tau)), ref, rtol=1e-9, atol=1e-9)
