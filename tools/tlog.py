"""Reading .tlog files (what tools.gcs.GroundStation writes, what MAVProxy and QGC write).

The autopilot and sitl speak MAVLink 2; pymavlink's ``mavutil`` parses MAVLink 1
unless told otherwise before its dialect is loaded, and would then skip every
frame. ``open_tlog`` makes sure of that, once, for every reader in tools.
"""

from __future__ import annotations

import os
from pathlib import Path


def open_tlog(path: str | os.PathLike, dialect: str = "common"):
    """A mavutil log reader on ``path`` (MAVLink 2); FileNotFoundError if there is no such file."""
    from pymavlink import mavutil

    if not Path(path).is_file():
        raise FileNotFoundError(f"no such log: {path}")
    if not mavutil.mavlink20():
        os.environ["MAVLINK20"] = "1"
        mavutil.set_dialect(mavutil.current_dialect)
    return mavutil.mavlink_connection(str(path), dialect=dialect)


def tlog_messages(path: str | os.PathLike, types=None, dialect: str = "common"):
    """Every message of ``types`` (a name, a list, or None for all) in a .tlog, in log order."""
    log = open_tlog(path, dialect)
    types = [types] if isinstance(types, str) else types
    try:
        while (m := log.recv_match(type=types, blocking=False)) is not None:
            yield m
    finally:
        log.close()
