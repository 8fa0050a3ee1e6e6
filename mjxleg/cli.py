"""Command line: ``mjxleg studies``, ``mjxleg run <study> --out DIR``, ``mjxleg constants``."""

from __future__ import annotations

import argparse
import sys
import time

from .errors import ParamError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="mjxleg", description="Batched pedestrian lower-limb impact simulation")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("studies", help="list the studies")
    r = sub.add_parser("run", help="run a study and write its tables and plots")
    r.add_argument("study")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--quick", action="store_true", help="a reduced run (fewer variants, shorter duration)")
    sub.add_parser("constants", help="print every physical constant with its unit and source")
    args = ap.parse_args(argv)

    from . import studies

    if args.cmd == "studies":
        for name, (_, desc) in sorted(studies.STUDIES.items()):
            print(f"{name:14s} {desc}")
        return 0
    if args.cmd == "constants":
        from .constants import table
        for name, value, unit, source in table():
            print(f"{name:32s} {value:>12.6g} {unit:18s} {source}")
        return 0
    if args.cmd == "run":
        t0 = time.time()
        try:
            studies.run(args.study, args.out, quick=args.quick)
        except ParamError as e:
            print(f"mjxleg: error: {e}", file=sys.stderr)
            return 2
        print(f"[mjxleg] {args.study} written to {args.out} in {time.time() - t0:.0f} s", file=sys.stderr)
        return 0
    return 1


if __name__ == "__main__":
    sys.exit(main())
