"""auv bench NAME: benchmarks that print their figures (and, with --json, one
JSON object on the last line of stdout). Figures are compared with a
baseline measured in the same run, never with a stored number."""

from __future__ import annotations

import importlib
import json
import sys

BENCHES = {
    "loop": "tools.bench.loop",
    "link": "tools.bench.link",
}


def add_arguments(p) -> None:
    p.add_argument("name", nargs="?", default="loop", choices=sorted(BENCHES))
    p.add_argument("--json", action="store_true")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds, where the benchmark takes it")


def main(args) -> int:
    module = importlib.import_module(BENCHES[args.name])
    result = module.run(duration_s=args.duration) if args.duration else module.run()
    module.print_human(result, sys.stdout)
    if args.json:
        print(json.dumps(result))
    return 0 if result.get("ok", True) else 1
