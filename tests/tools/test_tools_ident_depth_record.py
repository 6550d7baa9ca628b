"""ident-depth's excitation: its set-point steps stay inside what the vertical pair can give, and its
record, made in process on sitl's own plant (rigid body, thrusters with their 0.1 s lag, quadratic heave
damping) under the scenario's PD, identifies the plant's own first-order model. A step the pair cannot
follow (the 0.6 m one the file had) saturates the thrust while the fit is fed the commanded control, and
tau reads long (docs/EXPERIMENTS.md, ident-depth's tau)."""

from __future__ import annotations

import math

import pytest
import yaml

from autopilot.adaptive.batch import fit_rate_arx, scan_delays
from sitl.dynamics import Plant, initial_state
from sitl.environment import Environment
from sitl.thrusters import ThrusterBank
from sitl.vehicle import load_vehicle
from tools.experiments import plant_reference
from tools.scenario import resolve
from tools.scenario.schema import load_scenario

CU_FORCE_N = 2.7 / 55.062           # the adaptive layer's control unit (autopilot.adaptive.layer)
SAMPLE_S, FRAME_S, PHYSICS_S = 0.5, 0.02, 0.01


def _scenario():
    doc = yaml.safe_load(resolve("ident-depth").read_text())
    steps = [(0.0, float(doc["params"]["DH_DEPTH_M"]))] + [
        (float(a["at_s"]), float(a["param"]["DH_DEPTH_M"])) for a in doc["actions"]
        if "DH_DEPTH_M" in a.get("param", {})]
    return doc, steps


def _vertical(vehicle):
    col = vehicle.thrust_matrix()
    return [i for i in range(col.shape[1]) if abs(col[2, i]) > 1e-9]


def _identify(steps, kp_n_m: float, kd_n_m_s: float, after_s: float, before_s: float):
    """The paper's PD on the true depth and heave rate at the frame rate; the rate ARX on the 0.5 s
    record (control averaged over each sample, the buoyancy taken out), as tools.ident fits it."""
    env = Environment()
    veh = load_vehicle("arctic", env)
    plant, bank = Plant(veh, env), ThrusterBank(veh, PHYSICS_S)
    vert = _vertical(veh)
    x = list(initial_state((0.0, 0.0, steps[0][1]), (0.0, 0.0, 0.0)))
    per_sample = round(SAMPLE_S / FRAME_S)
    u_sum, us, ws = 0.0, [], []
    for f in range(round(before_s / FRAME_S)):
        t = f * FRAME_S
        if f % per_sample == 0:
            ws.append(x[9] * 100.0)                                    # cm/s, the paper's units
        ref = [d for at, d in steps if at <= t][-1]
        force_n = kp_n_m * (ref - x[2]) - kd_n_m_s * x[9]
        u_sum += force_n / CU_FORCE_N
        if f % per_sample == per_sample - 1:
            us.append(u_sum / per_sample - (veh.buoyancy_n - veh.weight_n) / CU_FORCE_N)
            u_sum = 0.0
        cmds = [0.0] * len(veh.thrusters)
        for i in vert:
            each = force_n / len(vert)
            th = veh.thrusters[i]
            cmds[i] = max(-1.0, min(1.0, each / (th.max_forward_n if each >= 0 else th.max_reverse_n)))
        for _ in range(round(FRAME_S / PHYSICS_S)):
            x = plant.step(x, bank.step(cmds), PHYSICS_S)
    k0 = round(after_s / SAMPLE_S)
    n = min(len(us), len(ws))
    return scan_delays(fit_rate_arx, ws[k0:n], us[k0:n], sample_s=SAMPLE_S, delays=range(0, 3)).best


def _plant_model() -> dict:
    """The judge's reference: the plant's own first-order depth model (tools.experiments.plant_reference)."""
    return plant_reference(load_scenario(resolve("ident-depth")), None)["depth"]


def test_no_set_point_step_asks_more_than_the_vertical_pair_gives():
    doc, steps = _scenario()
    veh = load_vehicle("arctic")
    vert = _vertical(veh)
    down_n = sum(veh.thrusters[i].max_forward_n for i in vert)           # a positive command pushes down
    up_n = sum(veh.thrusters[i].max_reverse_n for i in vert)
    kp = float(doc["params"]["DEP_KP"])
    for (_, a), (_, b) in zip(steps, steps[1:], strict=False):
        ask_n = kp * (b - a)                                           # the PD's first sample after the step
        assert -up_n < ask_n < down_n, f"{a} -> {b} m asks {ask_n:.0f} N"


def test_the_scenarios_record_identifies_the_plant():
    doc, steps = _scenario()
    p, x = doc["params"], doc["experiment"]
    fit = _identify(steps, p["DEP_KP"], p["DEP_KD"], x["after_s"], x["before_s"])
    ref = _plant_model()
    assert ref["tau_s"] == pytest.approx(0.440, abs=1e-3)              # (280 + 117) / 1167 + 0.1 s
    assert fit.delay_steps == 0
    assert fit.tau_s == pytest.approx(ref["tau_s"], rel=0.08)          # measured -4.5 %
    assert fit.K == pytest.approx(ref["K"], rel=0.08)


def test_a_step_the_pair_cannot_follow_reads_the_plant_slow():
    doc, _ = _scenario()
    p = doc["params"]
    saturating = [(0.0, 5.0), (30.0, 5.3), (55.0, 4.7), (80.0, 5.0), (105.0, 5.3)]   # 0.6 m at 55 s
    fit = _identify(saturating, p["DEP_KP"], p["DEP_KD"], 20.0, 130.0)
    assert fit.tau_s > 1.1 * _plant_model()["tau_s"]
    assert math.isfinite(fit.K)
