"""SIM_* parameter table, fault schedule files, vehicle file errors."""

from __future__ import annotations

import pytest

from sitl.params import PARAMS, SimParamError, SimParams, load_fault_schedule
from sitl.vehicle import VehicleError, load_vehicle


def test_names_fit_mavlink_and_are_unique():
    names = [d.name for d in PARAMS]
    assert len(names) == len(set(names))
    assert all(n.startswith("SIM_") and len(n) <= 16 for n in names)


def test_set_is_range_checked_and_refusal_keeps_the_old_value():
    changes = []
    p = SimParams(on_change=lambda *a: changes.append(a))
    assert p.set("SIM_THR2_EFF", 0.5, "test") == 0.5
    with pytest.raises(SimParamError, match="outside"):
        p.set("SIM_THR2_EFF", 1.5)
    with pytest.raises(SimParamError, match="not finite"):
        p.set("SIM_THR2_EFF", float("nan"))
    with pytest.raises(SimParamError, match="unknown"):
        p.set("SIM_NOPE", 1)
    assert p.get("SIM_THR2_EFF") == 0.5
    assert changes == [("SIM_THR2_EFF", 1.0, 0.5, "test")]


def test_fault_schedule_loads_sorted_and_names_bad_entries(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("faults:\n  - {time_s: 30, param: SIM_THR1_EFF, value: 0}\n"
                    "  - {time_s: 20, param: SIM_CUR_N, value: 4}\n")
    events = load_fault_schedule(good)
    assert [(e.time_s, e.param, e.value) for e in events] == [(20.0, "SIM_CUR_N", 4.0), (30.0, "SIM_THR1_EFF", 0.0)]
    bad = tmp_path / "bad.yaml"
    bad.write_text("- {time_s: 1, param: SIM_THR1_EFF, value: 0}\n- {time_s: 2, param: SIM_THR1_EFF, value: 7}\n")
    with pytest.raises(SimParamError, match="entry 2.*outside"):
        load_fault_schedule(bad)
    bad.write_text("- {time_s: 1, param: SIM_XYZ, value: 0}\n")
    with pytest.raises(SimParamError, match="entry 1.*unknown"):
        load_fault_schedule(bad)


def test_vehicle_file_errors_name_the_entry(tmp_path):
    text = (load_vehicle.__globals__["VEHICLE_DIR"] / "arctic.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    good_curve = "curve: linear, dead_zone: 0.0, delay_s: 3.0"
    bad.write_text(text.replace(good_curve, good_curve.replace("linear", "cubic"), 1))
    with pytest.raises(VehicleError, match=r"thrusters\[0\].*curve 'cubic'"):
        load_vehicle(bad)
    bad.write_text(text.replace("dof_mask: [1, 1, 1, 1, 1, 1]", "dof_mask: [1, 1, 1]"))
    with pytest.raises(VehicleError, match="dof_mask"):
        load_vehicle(bad)


def test_a_fin_without_its_lift_data_is_refused_naming_the_entry(tmp_path):
    text = (load_vehicle.__globals__["VEHICLE_DIR"] / "torpedo-fins.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("area_m2: 0.04,", "area_m2: 0.0,", 1))
    with pytest.raises(VehicleError, match=r"thrusters\[1\].*a fin needs area_m2 > 0"):
        load_vehicle(bad)
    bad.write_text(text.replace("lift_slope_per_rad: 0.5,", "", 1))
    with pytest.raises(VehicleError, match=r"thrusters\[2\].*lift_slope_per_rad"):
        load_vehicle(bad)
