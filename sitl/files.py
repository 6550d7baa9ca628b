"""auv-sitl's shipped files: the plant's vehicle descriptions (sitl never reads the autopilot's)
and the ice canopies.

The repository's params/ in a source checkout, the package data ``auvpilot_params`` when installed
(setup.py); a user's own file, given by path, wins (resolve_vehicle_path)."""

from __future__ import annotations

from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
_PARAMS = _ROOT / "auvpilot_params" if (_ROOT / "auvpilot_params").is_dir() else _ROOT / "params"
VEHICLE_DIR = _PARAMS / "vehicles"
ICE_DIR = _PARAMS / "ice"                   # ice canopies (sitl/ice.py), by name: --ice transect
