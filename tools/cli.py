"""auv: the project's tools (run a scenario, benchmarks, ...)."""

from __future__ import annotations

import argparse
import sys

from . import mavtools
from . import run as run_tool
from .bench import cli as bench_cli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="auv", description=__doc__)
    sub = parser.add_subparsers(dest="tool", required=True)
    p_run = sub.add_parser("run", help="a SITL + autopilot dive end to end", description=run_tool.__doc__)
    run_tool.add_arguments(p_run)
    p_bench = sub.add_parser("bench", help="benchmarks", description=bench_cli.__doc__)
    bench_cli.add_arguments(p_bench)
    mavtools.register(sub)
    args = parser.parse_args(argv)
    if args.tool in mavtools.TOOLS:
        return mavtools.main(args)
    if args.tool == "run":
        return run_tool.main(args)
    return bench_cli.main(args)


if __name__ == "__main__":
    sys.exit(main())
