"""The seabed: the sloped, rippled default, a grid file (bilinear, a bad line named), SIM_FLOOR_* at run time."""

from __future__ import annotations

import math

import pytest

from sitl.bathymetry import BathymetryError, SlopedBottom, load_grid
from sitl.environment import Environment

GRID = """# a 3 x 3 grid, 10 m cells
cell_m 10
origin_ne_m 0 0
10 20 30
12 22 32   # second row: 10 m north
14 24 34
"""


def test_default_bottom_is_sloped_and_rippled_about_the_mean():
    env = Environment()
    assert env.bottom_depth_m(0.0, 0.0) == pytest.approx(60.0)
    # 1 % toward north-east: 100 m that way is 1 m deeper, ripples aside (sampled at whole wavelengths)
    b = SlopedBottom(ripple_m=0.0)
    assert b.relief_m(100 * math.cos(math.pi / 4), 100 * math.sin(math.pi / 4)) == pytest.approx(1.0)
    depths = [env.bottom_depth_m(n, 0.0) for n in range(0, 200, 2)]
    assert max(depths) - min(depths) > 1.0                  # the ripples show
    env.seafloor_depth_m = 100.0                             # SIM_FLOOR_M moves the whole bottom
    assert env.bottom_depth_m(0.0, 0.0) == pytest.approx(100.0)


def test_gradient_matches_the_depths():
    b = SlopedBottom(slope=0.03, slope_dir_deg=30.0, ripple_m=1.0, wavelength_m=25.0, ripple_dir_deg=100.0)
    for n, e in ((0.0, 0.0), (13.0, -7.0), (40.0, 22.0)):
        h = 1e-4
        gn = (b.relief_m(n + h, e) - b.relief_m(n - h, e)) / (2 * h)
        ge = (b.relief_m(n, e + h) - b.relief_m(n, e - h)) / (2 * h)
        assert b.gradient(n, e) == pytest.approx((gn, ge), abs=1e-6)


def test_grid_is_bilinear_between_nodes_and_held_outside(tmp_path):
    path = tmp_path / "bottom.txt"
    path.write_text(GRID)
    grid = load_grid(path)
    env = Environment(bottom=grid, seafloor_depth_m=grid.mean_m)
    assert grid.mean_m == pytest.approx(22.0)
    assert env.bottom_depth_m(0.0, 0.0) == pytest.approx(10.0)         # nodes
    assert env.bottom_depth_m(20.0, 20.0) == pytest.approx(34.0)
    assert env.bottom_depth_m(5.0, 5.0) == pytest.approx((10 + 20 + 12 + 22) / 4)   # cell centre
    assert env.bottom_depth_m(2.5, 7.5) == pytest.approx(10 * 0.75 * 0.25 + 20 * 0.75 * 0.75 + 12 * 0.25 * 0.25
                                                         + 22 * 0.25 * 0.75)
    assert env.bottom_depth_m(-50.0, 100.0) == pytest.approx(30.0)       # outside: the edge node
    assert grid.gradient(5.0, 5.0) == pytest.approx((0.2, 1.0))
    env.seafloor_depth_m = 32.0                                          # SIM_FLOOR_M shifts the grid
    assert env.bottom_depth_m(0.0, 0.0) == pytest.approx(20.0)


@pytest.mark.parametrize("text, line, words", [
    (GRID.replace("12 22 32", "12 22"), 5, "2 depths"),
    (GRID.replace("14 24 34", "14 x 34"), 6, "not a number"),
    (GRID.replace("14 24 34", "14 -1 34"), 6, "> 0"),
    (GRID.replace("14 24 34", "14 nan 34"), 6, "finite"),
    (GRID.replace("cell_m 10", "cell_m 0"), 2, "> 0"),
    (GRID.replace("origin_ne_m 0 0", "origin_ne_m 0"), 3, "two numbers"),
])
def test_a_bad_line_is_refused_naming_it(tmp_path, text, line, words):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(BathymetryError, match=rf"bad.txt:{line}: .*{words}"):
        load_grid(path)


def test_a_file_without_its_header_or_rows_is_refused(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("10 20\n30 40\n")
    with pytest.raises(BathymetryError, match="cell_m"):
        load_grid(path)
    path.write_text("cell_m 5\norigin_ne_m 0 0\n10 20\n")
    with pytest.raises(BathymetryError, match="two rows"):
        load_grid(path)


def test_sitl_refuses_a_bad_grid_file_naming_the_line(tmp_path):
    from sitl.cli import main

    path = tmp_path / "bad.txt"
    path.write_text(GRID.replace("14 24 34", "14 24 34 44"))
    assert main(["--bathymetry", str(path), "--duration", "0.1"]) == 2


def test_floor_shape_parameters_reshape_the_bottom_at_run_time():
    from sitl.dynamics import Plant, initial_state
    from sitl.server import SimServer
    from sitl.vehicle import load_vehicle

    env = Environment()
    s = SimServer(Plant(load_vehicle("arctic", env), env), initial_state((0, 0, 5.0)), ("127.0.0.1", 0),
                  settle_s=0.0)
    try:
        assert s.params.get("SIM_FLOOR_SLP") == pytest.approx(1.0)
        s.params.set("SIM_FLOOR_RIP_A", 0.0, "test")
        s.params.set("SIM_FLOOR_SLP", 10.0, "test")
        s.params.set("SIM_FLOOR_SDIR", 0.0, "test")
        assert env.bottom_depth_m(10.0, 0.0) == pytest.approx(61.0)
        s.params.set("SIM_FLOOR_M", 30.0, "test")
        assert env.bottom_depth_m(10.0, 0.0) == pytest.approx(31.0)
    finally:
        s.sim.sock.close()
        s.monitor.sock.close()


def test_with_a_grid_the_shape_parameters_are_refused_not_ignored(tmp_path):
    from sitl.cli import main
    from sitl.dynamics import Plant, initial_state
    from sitl.params import SimParamError
    from sitl.server import SimServer
    from sitl.vehicle import load_vehicle

    path = tmp_path / "bottom.txt"
    path.write_text(GRID)
    grid = load_grid(path)
    env = Environment(bottom=grid, seafloor_depth_m=grid.mean_m)
    s = SimServer(Plant(load_vehicle("arctic", env), env), initial_state((0, 0, 5.0)), ("127.0.0.1", 0),
                  settle_s=0.0)
    try:
        assert s.params.get("SIM_FLOOR_M") == pytest.approx(22.0)
        with pytest.raises(SimParamError, match="unknown"):
            s.params.set("SIM_FLOOR_SLP", 5.0, "test")
    finally:
        s.sim.sock.close()
        s.monitor.sock.close()
    faults = tmp_path / "faults.yaml"
    faults.write_text("- {time_s: 0, param: SIM_FLOOR_SLP, value: 2}\n")
    assert main(["--bathymetry", str(path), "--faults", str(faults), "--duration", "0.1"]) == 2
