"""The ``mjcplan`` command line."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="mjcplan", description=__doc__)
    parser.add_argument("command", choices=["demo"], help="what to run")
    args = parser.parse_args(argv)
    if args.command == "demo":
        print("mjcplan demo: not yet available (the planning pipeline is being built)")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
