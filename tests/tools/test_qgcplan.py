"""QGroundControl .plan files: read and written by tools/qgcplan.py; the same mission as QGC WPL
110 means the same items to the vehicle; bad files are refused naming the item or line."""

from __future__ import annotations

import json
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tools.harness import REPO
from tools.mavclient import load_mission_file, save_mission_file
from tools.qgcplan import PlanError, load_plan

FIELDS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z", "autocontinue")

# As QGroundControl 4.x saves a plan: home apart, one SimpleItem per MAVLink item, nulls for unused params.
QGC_PLAN = {
    "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
    "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2},
    "mission": {
        "cruiseSpeed": 1, "firmwareType": 3, "globalPlanAltitudeMode": 1, "hoverSpeed": 1, "vehicleType": 12,
        "version": 2, "plannedHomePosition": [63.44, 10.4, 0],
        "items": [
            {"autoContinue": True, "command": 178, "doJumpId": 1, "frame": 2, "type": "SimpleItem",
             "params": [0, 0.7, -1, 0, 0, 0, 0]},
            {"AMSLAltAboveTerrain": None, "Altitude": -4.5, "AltitudeMode": 1, "autoContinue": True, "command": 16,
             "doJumpId": 2, "frame": 3, "type": "SimpleItem", "params": [0, 2, 0, None, 63.4401234, 10.4001234, -4.5]},
        ],
    },
}
WPL = ("QGC WPL 110\n"
       "0\t1\t0\t16\t0\t0\t0\t0\t63.44\t10.4\t0\t1\n"
       "1\t0\t2\t178\t0\t0.7\t-1\t0\t0\t0\t0\t1\n"
       "2\t0\t3\t16\t0\t2\t0\tnan\t63.4401234\t10.4001234\t-4.5\t1\n")


def rows(items):
    return [[None if isinstance(getattr(w, f), float) and math.isnan(getattr(w, f)) else getattr(w, f)
             for f in FIELDS] for w in items]


def test_a_qgc_plan_reads_as_the_same_mission_in_wpl(tmp_path):
    plan, wpl = tmp_path / "m.plan", tmp_path / "m.waypoints"
    plan.write_text(json.dumps(QGC_PLAN))
    wpl.write_text(WPL)
    assert rows(load_mission_file(plan)) == rows(load_mission_file(wpl))


def test_plan_round_trip_keeps_every_item(tmp_path):
    box = load_mission_file(REPO / "params" / "missions" / "box.waypoints")
    save_mission_file(tmp_path / "box.plan", box)
    doc = json.loads((tmp_path / "box.plan").read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["plannedHomePosition"] == [63.44, 10.4, 0]
    assert [i["command"] for i in doc["mission"]["items"]] == [w.command for w in box[1:]]
    assert rows(load_mission_file(tmp_path / "box.plan")) == rows(box)
    save_mission_file(tmp_path / "again.waypoints", load_mission_file(tmp_path / "box.plan"))
    assert rows(load_mission_file(tmp_path / "again.waypoints")) == rows(box)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["mission"]["items"].insert(1, {"type": "ComplexItem", "complexItemType": "survey"}),
     r"mission.items\[1\]: a 'survey' complex item"),
    (lambda d: d["mission"]["items"][0].update(params=[0, 1]), r"mission.items\[0\]: params must be a list of 7"),
    (lambda d: d["mission"]["items"][1]["params"].__setitem__(4, "north"), r"mission.items\[1\]: params\[4\]"),
    (lambda d: d["mission"].pop("plannedHomePosition"), "plannedHomePosition"),
    (lambda d: d.update(fileType="GeoFence"), "not a QGroundControl plan"),
])
def test_bad_plans_are_refused_naming_the_item(tmp_path, edit, message):
    doc = json.loads(json.dumps(QGC_PLAN))
    edit(doc)
    path = tmp_path / "bad.plan"
    path.write_text(json.dumps(doc))
    with pytest.raises(PlanError, match=message):
        load_plan(path)


def test_a_plan_that_is_not_json_names_the_line(tmp_path):
    path = tmp_path / "broken.plan"
    path.write_text(json.dumps(QGC_PLAN, indent=4).replace('"version": 2,', '"version": 2', 1))
    with pytest.raises(PlanError, match=r"broken.plan: line \d+ column \d+: not valid JSON"):
        load_plan(path)


def test_home_comes_from_planned_home_position(tmp_path):
    (tmp_path / "x.plan").write_text(json.dumps(QGC_PLAN))
    items = load_plan(tmp_path / "x.plan")
    home = items[0]
    assert (home.seq, home.frame, home.command, home.x, home.y) == (0, mavlink.MAV_FRAME_GLOBAL, 16, 63.44, 10.4)
    assert [w.seq for w in items] == [0, 1, 2]
