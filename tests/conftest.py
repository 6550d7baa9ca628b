import sys
from pathlib import Path

# The repository root (for `tools`, `autopilot`, `sitl`) and tests/ itself (for the shared
# harness modules such as loop_plants.py), wherever in the tree a test file sits.
TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS.parent))
sys.path.insert(0, str(TESTS))
