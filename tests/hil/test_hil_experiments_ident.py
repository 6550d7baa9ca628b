"""Seed 001 section 7.1 in the loop, shortened: the paper's PD on the simulated
Arctic AUV, set-point steps, the log identified and judged on its figures
(tools.experiments.judge_ident). The full runs are `auv run --scenario
ident-heading` / `ident-depth` (docs/EXPERIMENTS.md)."""

from __future__ import annotations

import pytest

from tools.experiments import PAPER, shortened
from tools.scenario import run_scenario


def test_heading_identification_finds_the_papers_model(tmp_path):
    # 240 s: six +/-20 deg steps under Kp 10, Kd 20
    res = run_scenario(shortened("ident-heading", 240.0, tmp_path, print_tables=False), wall_timeout_s=600)
    assert res["ok"], res["failures"]
    assert res["heading_delay_steps"] == 6
    assert res["heading_tau_s"] == pytest.approx(PAPER["heading"]["tau_s"], rel=0.15)
    assert res["heading_k"] == pytest.approx(PAPER["heading"]["K"], rel=0.15)
    # the paper's angle ARX is reported next to it, from the same record
    assert res["heading_angle_arx"]["d"] >= 0 and res["heading_angle_arx"]["tau_s"] > 0


def test_depth_identification_and_residual_buoyancy(tmp_path):
    # the whole scenario (300 s): 0.3 m steps to 205 s, then the hold whose mean control is U; judged
    # against the plant's own model (the scenario's reference: plant), the buoyancy against the paper's
    res = run_scenario(shortened("ident-depth", 300.0, tmp_path, print_tables=False), wall_timeout_s=900)
    assert res["ok"], res["failures"]
    ref = res["reference"]["depth"]
    assert ref["tau_s"] == pytest.approx(0.440, abs=0.001)          # (280 + 117) / 1167 + 0.1 s
    assert res["depth_delay_steps"] == 0
    # 20 %: item 9's criterion; this seed's rate ARX reads tau -15.2 % (measured), K -1.4 %
    assert res["depth_tau_s"] == pytest.approx(ref["tau_s"], rel=0.20)
    assert res["depth_k"] == pytest.approx(ref["K"], rel=0.15)
    assert res["residual_buoyancy_n"] == pytest.approx(2.7, rel=0.15)
