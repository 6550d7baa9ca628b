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
    """``name_or_path`` if that file exists, else the shipped file it names in ``folder``: a bare name
    (``box``, ``box.waypoints``) or the repository's spelling (``params/missions/box.waypoints``).
    Any other path is the user's, returned as given (a typo is an error, never a shipped stand-in)."""
    p = Path(name_or_path)
    if p.exists() or (p.parent != Path(".") and p.parent.parts[-2:] != ("params", folder.name)):
        return p
    for candidate in [folder / p.name] + [folder / (p.name + s) for s in suffixes]:
        if candidate.is_file():
            return candidate
    return p
