"""The installed package carries everything the programs read at run time, and each program's
resolver finds it from any working directory; a user's file given by path wins."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tools.files import MISSION_DIR, SCENARIO_DIR, shipped
from tools.harness import REPO

PARAMS = REPO / "params"


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """The package tree exactly as the wheel lays it out (setuptools' build_py, which bdist_wheel runs)."""
    out = tmp_path_factory.mktemp("build")
    subprocess.run([sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(out)], cwd=REPO, check=True,
                   capture_output=True, timeout=120)
    return out


def test_every_params_file_ships_in_the_package(built):
    source = {p.relative_to(PARAMS) for p in PARAMS.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    shipped_files = {p.relative_to(built / "auvpilot_params") for p in (built / "auvpilot_params").rglob("*")
                     if p.is_file()}
    assert source and source <= shipped_files, sorted(map(str, source - shipped_files))


def test_installed_programs_find_their_files_from_another_directory(built, tmp_path):
    probe = ("import json; from sitl.vehicle import resolve_vehicle_path; from autopilot.cli import build_parser;"
             "from tools.scenario import resolve; from tools.files import MISSION_DIR, shipped;"
             "print(json.dumps([str(resolve_vehicle_path('arctic')), build_parser().get_default('defaults'),"
             "str(resolve('dive-hold')),"
             "str(shipped('box', MISSION_DIR, ('.waypoints',)))]))")
    env = dict(os.environ, PYTHONPATH=str(built))
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=60, check=True)
    paths = [Path(p) for p in json.loads(out.stdout)]
    for p in paths:
        assert p.is_file() and built / "auvpilot_params" in p.parents, p


def test_a_user_file_by_path_wins_over_the_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert shipped("dive-hold", SCENARIO_DIR, (".yaml",)) == SCENARIO_DIR / "dive-hold.yaml"
    assert shipped("params/missions/box.waypoints", MISSION_DIR, (".waypoints",)) == MISSION_DIR / "box.waypoints"
    (tmp_path / "dive-hold.yaml").write_text("name: mine\n")
    assert shipped("dive-hold.yaml", SCENARIO_DIR, (".yaml",)) == Path("dive-hold.yaml")
    assert shipped("nowhere.yaml", SCENARIO_DIR, (".yaml",)) == Path("nowhere.yaml")   # the error names the user's path
    assert shipped("mine/dive-hold.yaml", SCENARIO_DIR, (".yaml",)) == Path("mine/dive-hold.yaml")   # no stand-in
