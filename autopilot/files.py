"""Where auv-autopilot finds what ships with it: its parameter defaults and its own vehicle
descriptions, never sitl's plant files. A source checkout reads the repository's params/, an
installed wheel the same tree as the package data ``auvpilot_params`` (setup.py); a user's file
given by path (--defaults, --vehicle) wins."""
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
PARAMS_DIR = _ROOT / "auvpilot_params" if (_ROOT / "auvpilot_params").is_dir() else _ROOT / "params"
