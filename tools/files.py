"""Where the `auv` tools find the files shipped with them: scenarios and missions.

A source checkout reads the repository's params/; an installed wheel carries the same tree as
the package data ``auvpilot_params`` (setup.py). A user's file, given by a path that exists,
always wins over a shipped name.
"""

from __future__ import annotations

from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
PARAMS_DIR = _ROOT / "auvpilot_params" if (_ROOT / "auvpilot_params").is_dir() else _ROOT / "params"
SCENARIO_DIR = PARAMS_DIR / "scenarios"
MISSION_DIR = PARAMS_DIR / "missions"


def shipped(name_or_path: str | Path, folder: Path, suffixes: tuple[str, ...]) -> Path:
    """``name_or_path`` if that file exists, else the shipped file of that name in ``folder``
    (``box``, ``box.waypoints`` or ``params/missions/box.waypoints`` all name the shipped box)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    for candidate in [folder / p.name] + [folder / (p.name + s) for s in suffixes]:
        if candidate.is_file():
            return candidate
    return p
