"""The autopilot's own vehicle descriptions (params/frames/): it flies them, never the plant's files."""

import os
import re
import shutil
import subprocess
import sys

import pytest

from autopilot.control.allocation import load_frame
from autopilot.coordination.faults import load_nominal_model
from sitl.vehicle import load_vehicle
from tools.harness import REPO, Rig, RigOptions, frame_for

FRAMES = REPO / "params" / "frames"


def test_no_autopilot_source_names_the_plant_files():
    offenders = []
    for path in (REPO / "autopilot").rglob("*.py"):
        text = path.read_text()
        if re.search(r"params/vehicles|[\"']vehicles[\"']|VEHICLE_DIR", text):
            offenders.append(str(path.relative_to(REPO)))
    assert offenders == []


@pytest.mark.parametrize("name", ["arctic", "torpedo", "ship"])
def test_every_vehicle_has_a_frame_with_the_plants_thrusters(name):
    frame = load_frame(FRAMES / f"{name}.yaml")
    plant = load_vehicle(name)
    assert [t.name for t in frame] == [t.name for t in plant.thrusters]
    model = load_nominal_model(FRAMES / f"{name}.yaml")
    assert model.mass_kg == pytest.approx(plant.mass_kg)


def test_the_arctic_nominal_model_is_the_papers_not_the_plants_calibration():
    nominal = load_nominal_model(FRAMES / "arctic.yaml")
    _, heave, yaw = nominal.axes
    # seed 001 eq. 54: tau = (I_z - N_rdot) / -N_r = 3.3531 s; eq. 59: K = 0.0042 cm/s per 0.049035 N.
    assert yaw.inertia / -yaw.linear == pytest.approx(3.3531, rel=2e-3)
    assert 0.049035 / -heave.linear * 100 == pytest.approx(0.0042, rel=1e-3)
    assert heave.inertia / -heave.linear == pytest.approx(0.4965, rel=0.15)   # the spheroid's added mass
    plant = load_vehicle("arctic")
    # Where the plant file was calibrated (heave added mass, sway added mass, yaw quadratic drag),
    # the nominal model keeps its sources' numbers: the two differ.
    assert heave.inertia != pytest.approx(plant.M[2, 2], rel=0.2)
    assert yaw.quadratic == 0.0 and plant.quadratic_damping[5] > 0
    assert nominal.sway.inertia != pytest.approx(plant.M[1, 1], rel=0.2)
    assert nominal.delays_s[2] == 3.0 and nominal.delays_s[1] == 0.0


def test_a_plant_variant_file_gets_the_frame_it_names(tmp_path):
    p = tmp_path / "arctic-heavy.yaml"
    p.write_text((REPO / "params" / "vehicles" / "arctic.yaml").read_text())
    assert frame_for(str(p)) == "arctic" and frame_for("torpedo") == "torpedo"


class _AutopilotFromCopy(Rig):
    """sitl from the repository; the autopilot from a copy of the tree whose params/vehicles holds only poison."""

    def __init__(self, options, root):
        super().__init__(options)
        self.root = root

    def _python(self, module, args):
        if module != "autopilot":
            return super()._python(module, args)
        env = dict(os.environ, PYTHONPATH=str(self.root))
        return subprocess.Popen([sys.executable, "-m", module, *args], cwd=self.root, env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def tree_without_plant_files(tmp_path):
    root = tmp_path / "tree"
    shutil.copytree(REPO / "autopilot", root / "autopilot", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "params", root / "params")
    vehicles = root / "params" / "vehicles"
    shutil.rmtree(vehicles)
    vehicles.mkdir()
    # Poison, not the plant: an autopilot that read it would have no frame and exit. (A mode-0
    # directory would be the other way, but root, as CI containers often run, reads it anyway.)
    (vehicles / "arctic.yaml").write_text("name: arctic\nthrusters: []\n")
    return root


def test_the_autopilot_flies_without_the_plant_files(tree_without_plant_files):
    root = tree_without_plant_files
    where = subprocess.run([sys.executable, "-c", "import autopilot; print(autopilot.__file__)"], cwd=root,
                           env=dict(os.environ, PYTHONPATH=str(root)), capture_output=True, text=True, check=True)
    assert where.stdout.strip().startswith(str(root))    # the copy runs, not the repository's autopilot
    options = RigOptions(duration_s=60.0, params={"DH_DEPTH_M": 3.0, "DH_HEADING_DEG": 0.0})
    with _AutopilotFromCopy(options, root) as rig:
        rig.arm_when_ready()
        assert rig.gcs.set_mode(2) == 0                # ALT_HOLD
        rig.run_until(60.0)
        rig.wait_sitl()
        err = rig.stderr()
    assert "thruster check off" not in err                # the nominal model loaded from params/frames/
    t, depth, _ = rig.truth[-1]
    assert t == pytest.approx(60.0, abs=0.2)
    assert abs(depth - 3.0) < 0.2                         # judged on sitl's truth
