"""auv: the project's tools. `auv TOOL --help` tells each one's options."""

from __future__ import annotations

import importlib
import sys

# tool name -> (module, one-line help); each module has main(argv) -> exit code.
TOOLS = {
    "run": ("tools.run", "a SITL + autopilot dive (or scenario) end to end, judged from ground truth"),
    "sweep": ("tools.campaign.cli", "a campaign: scenarios over seeds, plant draws and parameter grids, on Dask"),
    "bench": ("tools.bench.cli", "benchmarks: figures against a baseline measured in the same run"),
    "ident": ("tools.ident", "identify the heading / depth loops from a .tlog (seed 001 Tables 2-5)"),
}
# The tools for people (tools/mavtools.py): one module, the tool name goes with the arguments.
MAVTOOLS = {"mission": "upload, download or clear the mission (QGC WPL 110)",
            "param": "list, get, set, save or load parameters (.param)", "mode": "change the flight mode",
            "arm": "arm the thrusters", "disarm": "disarm the thrusters", "watch": "a live one-screen view"}
TOOLS.update({name: ("tools.mavtools", text) for name, text in MAVTOOLS.items()})


def usage() -> str:
    lines = ["usage: auv TOOL [options]", "", "tools:"]
    lines += [f"  {name:10s} {text}" for name, (_, text) in TOOLS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in TOOLS:
        print(f"auv: unknown tool {name!r}\n\n{usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(TOOLS[name][0])
    if name in MAVTOOLS:
        return module.main([name, *rest])
    return module.main(rest)


if __name__ == "__main__":
    sys.exit(main())
