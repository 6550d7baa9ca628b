"""Identification that follows the plant (seed 001 section 7.1 on altered plants): the identified
tau, K and d track the plant's own analytic values (tools.experiments.plant_reference), not the
paper's numbers the Arctic plant was calibrated to. Shortened runs; the autopilot flies its own
nominal model (params/frames/arctic.yaml) throughout, the plant file is sitl's alone."""

from __future__ import annotations

import pytest
import yaml

from tools.experiments import shortened
from tools.harness import REPO
from tools.scenario import run_scenario

PLANT = REPO / "params" / "vehicles" / "arctic.yaml"


def _variant(tmp_path, name: str, edit) -> str:
    doc = yaml.safe_load(PLANT.read_text())
    edit(doc)
    p = tmp_path / f"arctic-{name}.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(p)


def _scale(section: str, key: str, factor: float):
    def edit(doc):
        doc["hydrodynamics"][section][key] *= factor
    return edit


def _dead_time(seconds: float):
    def edit(doc):
        for t in doc["thrusters"]:
            if t["delay_s"] > 0:
                t["delay_s"] = seconds
    return edit


def _yaw_inertia(factor: float):
    def edit(doc):
        doc["rigid_body"]["inertia_kg_m2"][2] *= factor
        doc["hydrodynamics"]["added_mass"]["N_rdot"] *= factor
    return edit


def _run(tmp_path, scenario: str, duration_s: float, vehicle: str, params: dict | None = None) -> dict:
    p = shortened(scenario, duration_s, tmp_path, print_tables=False, reference="plant")
    doc = yaml.safe_load(p.read_text())
    doc["vehicle"] = vehicle
    doc["params"] = {**doc.get("params", {}), **(params or {})}
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return run_scenario(p, wall_timeout_s=900)


HEADING = [
    ("dead-time-2s", _dead_time(2.0), 4),
    ("yaw-inertia+30", _yaw_inertia(1.3), 6),
    ("yaw-damping+30", lambda d: (_scale("linear_damping", "N_r", 1.3)(d),
                                  _scale("quadratic_damping", "N_rr", 1.3)(d)), 6),
    # -30 %: K x 1.43 under the paper's PD; identifies (d = 6) on this code (docs/EXPERIMENTS.md)
    ("yaw-damping-30", lambda d: (_scale("linear_damping", "N_r", 0.7)(d),
                                  _scale("quadratic_damping", "N_rr", 0.7)(d)), 6),
]


@pytest.mark.parametrize("name,edit,d", HEADING, ids=[h[0] for h in HEADING])
def test_heading_identification_follows_the_plant(tmp_path, name, edit, d):
    res = _run(tmp_path, "ident-heading", 240.0, _variant(tmp_path, name, edit))
    ref = res["reference"]["heading"]
    assert ref["d"] == d
    assert res["ok"], res["failures"]                                # d exact, tau and K within 15 %
    assert res["heading_delay_steps"] == d
    assert res["heading_tau_s"] == pytest.approx(ref["tau_s"], rel=0.15)
    assert res["heading_k"] == pytest.approx(ref["K"], rel=0.15)


def _heave_damping(factor: float):
    def edit(doc):
        _scale("linear_damping", "Z_w", factor)(doc)
        _scale("quadratic_damping", "Z_ww", factor)(doc)
    return edit


# ident-depth whole (300 s: the steps, then the hold whose mean control gives the buoyancy). At -30 %
# the nominal model's heave thruster check cannot tell the lighter damping from a strong thruster and
# would surface the vehicle (docs/EXPERIMENTS.md): that variant flies with the heave check off.
DEPTH = [("heave-damping+30", _heave_damping(1.3), {}),
         ("heave-damping-30", _heave_damping(0.7), {"FS_THR_AXES": 5})]


@pytest.mark.parametrize("name,edit,params", DEPTH, ids=[h[0] for h in DEPTH])
def test_depth_identification_follows_the_plant(tmp_path, name, edit, params):
    res = _run(tmp_path, "ident-depth", 300.0, _variant(tmp_path, name, edit), params)
    ref = res["reference"]["depth"]
    assert res["ok"], res["failures"]                                # d = 0, tau and K within 15 %
    assert res["depth_delay_steps"] == 0
    assert res["depth_tau_s"] == pytest.approx(ref["tau_s"], rel=0.15)
    assert res["depth_k"] == pytest.approx(ref["K"], rel=0.15)
