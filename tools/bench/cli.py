"""auv bench NAME [--json] [options]: benchmarks that print their figures and,
with --json, one JSON object on the last line of stdout. Figures are compared
with a baseline measured in the same run, never with a stored number. Exit
status 1 when a target is missed."""

from __future__ import annotations

import importlib
import json
import sys

# name -> module; each module has run(**options) -> dict and print_human(result, out),
# or its own main(argv).
BENCHES = {
    "control": "tools.bench.control",
    "flood": "tools.bench.flood",
    "loop": "tools.bench.loop",
    "link": "tools.bench.link",
    "nav": "tools.bench.nav",
    "plant": "tools.bench.plant",
    "robustness": "tools.bench.robustness",
    "sweep": "tools.bench.sweep",
}


def run_module(module, argv: list[str]) -> int:
    """The common face of a benchmark module: human figures, then JSON with --json."""
    if hasattr(module, "main") or not hasattr(module, "print_human"):      # a module with its own options
        return module.main(argv)
    result = module.run()
    module.print_human(result, sys.stdout)
    if "--json" in argv:
        print(json.dumps(result))
    return 0 if result.get("ok", True) else 1


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-"):
        print(__doc__ + "\n\nbenchmarks: " + ", ".join(sorted(BENCHES)), file=sys.stderr if argv else sys.stdout)
        return 0 if not argv else 2
    name, rest = argv[0], argv[1:]
    if name not in BENCHES:
        print(f"auv bench: unknown benchmark {name!r}; have {', '.join(sorted(BENCHES))}", file=sys.stderr)
        return 2
    return run_module(importlib.import_module(BENCHES[name]), rest)


if __name__ == "__main__":
    sys.exit(main())
