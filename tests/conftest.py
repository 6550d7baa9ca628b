import fcntl
import os
import sys
import tempfile
from pathlib import Path

import pytest

# The repository root (for `tools`, `autopilot`, `sitl`) and tests/ itself (for the shared
# harness modules such as loop_plants.py), wherever in the tree a test file sits.
TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS.parent))
sys.path.insert(0, str(TESTS))


def pytest_configure(config):
    config.addinivalue_line("markers", "alone: judges wall-clock behaviour (kernel queues, real-time pacing); "
                                       "under pytest-xdist it runs while no other test does")


_held = {"file": None, "exclusive": None}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Under xdist, tests hold a shared lock and `alone` tests an exclusive one.

    A lock is kept from a module's first test to its last (module fixtures such as a HIL campaign
    or a running rig live that long), and is taken before the first test's set-up. Run serially
    (no xdist), nothing is locked.
    """
    run_id = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run_id is None:
        yield
        return
    exclusive = item.get_closest_marker("alone") is not None
    if _held["file"] is None or _held["exclusive"] != exclusive:
        _release()
        base = Path(tempfile.gettempdir()) / f"auv-tests-{run_id}"
        # A gate in front of the lock: an alone module waiting holds it, so no worker starts a new
        # module meanwhile (flock alone would let shared holders take turns and starve it).
        with open(f"{base}.gate", "a") as gate:
            fcntl.flock(gate, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
            lock = open(f"{base}.lock", "a")
            fcntl.flock(lock, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        _held.update(file=lock, exclusive=exclusive)
    try:
        yield
    finally:
        if nextitem is None or nextitem.module is not item.module:
            _release()


def _release():
    if _held["file"] is not None:
        _held["file"].close()               # closing the last descriptor drops the flock
        _held.update(file=None, exclusive=None)
