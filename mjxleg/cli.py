"""Command line: ``mjxleg studies``, ``mjxleg run <study> --out DIR``, ``mjxleg constants``,
``mjxleg sweep CONFIG.toml --out DIR [--workers N | --scheduler ADDRESS]``, ``mjxleg validate CONFIG.toml``."""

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
    sw = sub.add_parser("sweep", help="run a study configuration (TOML) into DIR; a re-run resumes it",
                        description="Run a study configuration into DIR. Finished chunks are kept, so the same "
                                    "command resumes an interrupted sweep.")
    sw.add_argument("config", help="the study configuration (.toml)")
    sw.add_argument("--out", required=True, help="output directory (chunks/, histories/, run.json)")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="run on a local dask cluster of N worker processes (one thread each)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on a running dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--quiet", action="store_true", help="no progress bar and no final count")
    va = sub.add_parser("validate", help="check a study configuration without running it")
    va.add_argument("config", help="the study configuration (.toml)")
    args = ap.parse_args(argv)

    if args.cmd in ("sweep", "validate"):
        return _sweep_or_validate(args)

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


def _sweep_or_validate(args) -> int:
    """``mjxleg validate`` and ``mjxleg sweep``: the config is read and checked before anything starts."""
    from . import config as config_lib

    try:
        cfg = config_lib.load_config(args.config)
    except ParamError as e:
        print(f"mjxleg: error: {e}", file=sys.stderr)
        return 2
    if args.cmd == "validate":
        print(f"{args.config}: ok")
        print(cfg.summary())
        return 0
    if args.workers is not None and args.workers < 1:
        print(f"mjxleg: error: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    from . import api, distributed

    t0 = time.time()
    try:
        with distributed.client_for(workers=args.workers, scheduler=args.scheduler) as client:
            api.sweep_config(cfg, args.out, client=client, progress=not args.quiet, collect=False)
    except ParamError as e:
        print(f"mjxleg: error: {e}", file=sys.stderr)
        return 2
    except (OSError, TimeoutError) as e:
        if args.scheduler is not None:
            print(f"mjxleg: error: cannot use the dask scheduler {args.scheduler}: {e}", file=sys.stderr)
            return 1
        raise
    except KeyboardInterrupt:
        print(f"mjxleg: interrupted; finished chunks are kept in {args.out}: run the same command to resume",
              file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"[mjxleg] {cfg.name}: {cfg.n_variants} variants written to {args.out} in {time.time() - t0:.0f} s",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
