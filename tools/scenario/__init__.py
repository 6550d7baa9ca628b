"""HIL scenarios as files: one YAML file says what to fly and what counts as a pass.

``auv run --scenario FILE`` and pytest run the same files; the shipped ones live in
``params/scenarios/``. One module a job:

- ``schema``: the file format; parses and checks a file, naming its bad line (``ScenarioError``);
- ``run``: starts the rig, performs the actions on simulated time, collects the result;
- ``judge``: the ``pass:`` criteria on ground truth, and the file's ``judge:`` function;
- ``cli``: ``python -m tools.scenario FILE [--json]``.
"""

from .run import run_scenario
from .schema import ScenarioError, load_scenario, resolve

__all__ = ["ScenarioError", "load_scenario", "resolve", "run_scenario"]
