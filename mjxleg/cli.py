"""Command line: ``mjxleg studies``, ``mjxleg run <study> --out DIR``, ``mjxleg constants``,
``mjxleg sweep CONFIG.toml --out DIR [--workers N | --scheduler ADDRESS]``, ``mjxleg validate CONFIG.toml``,
``mjxleg render <study-or-config> --variant N --out DIR``, ``mjxleg setup-render``, ``mjxleg bench --out DIR``,
``mjxleg cache [--clear]``.

The command is an entry point: it sets the process up (:func:`mjxleg.entry.setup_process`), which
importing mjxleg never does.  The installed ``mjxleg`` script is :func:`console_main`: after ``mjxleg run``
it leaves the process without the interpreter's teardown (:data:`FAST_EXIT_COMMANDS`).
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import sys
import time

from mjxleg.errors import ParamError

# Commands after which the ``mjxleg`` script leaves with ``os._exit`` once its output is flushed: the interpreter's
# teardown writes nothing a study needs and costs seconds (docs/performance.md#measurements-behind-the-code).
FAST_EXIT_COMMANDS = ("run",)
# The cyclic garbage collector's thresholds in the ``mjxleg`` script (CPython's are 700, 10, 10): the ~10^5
# long-lived objects of jax, pandas and matplotlib are then not scanned again and again, and peak memory is
# unchanged (docs/performance.md#measurements-behind-the-code).
GC_THRESHOLDS = (50_000, 20, 20)


def console_main() -> None:
    """The ``mjxleg`` script: :func:`main` on ``sys.argv`` with the collector at :data:`GC_THRESHOLDS`, then
    ``sys.exit`` with its code, or, after a command of :data:`FAST_EXIT_COMMANDS`, ``os._exit`` with it once
    stdout, stderr and logging are flushed."""
    gc.set_threshold(*GC_THRESHOLDS)
    argv = sys.argv[1:]
    code = main(argv)
    if argv[:1] and argv[0] in FAST_EXIT_COMMANDS:
        sys.stdout.flush()
        sys.stderr.flush()
        logging.shutdown()
        os._exit(code)
    sys.exit(code)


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
    rd = sub.add_parser("render", help="render one variant of a study or config: a frame strip PNG and a GIF",
                        description="Simulate variant N of a study (mjxleg studies) or a study configuration "
                                    "(.toml) and render it offscreen with mujoco.Renderer, viewed from behind: "
                                    "DIR/strip.png and DIR/impact.gif. Headless Linux uses MUJOCO_GL=egl.")
    rd.add_argument("target", help="a study name or a study configuration (.toml)")
    rd.add_argument("--variant", type=int, default=0, help="variant index in the study's plan (default 0)")
    rd.add_argument("--out", required=True, help="output directory")
    rd.add_argument("--times", default=",".join(f"{t:g}" for t in (0, 10, 20, 30, 40, 50)),
                    help="frame times of the strip in ms, comma-separated (default 0,10,20,30,40,50)")
    rd.add_argument("--size", default="320x480", metavar="WxH", help="frame size in pixels (default 320x480)")
    rd.add_argument("--no-gif", action="store_true", help="write the strip only")
    rd.add_argument("--quick", action="store_true", help="the study's reduced variant plan and duration")
    bn = sub.add_parser("bench", help="throughput against native MuJoCo C, start-up, memory, gradients, accuracy",
                        description="Benchmark the default study's impact on this machine and write DIR/bench.json "
                                    "(see mjxleg/bench/__init__.py for every key). The full run takes about 40 min on "
                                    "2 cores; --growth-max 1000 skips the 1e5-variant growth run (~8 min).")
    bn.add_argument("--out", required=True, help="output directory")
    bn.add_argument("--growth-max", type=int, default=100_000, metavar="N",
                    help="largest cost-growth size to run (default 100000; larger sizes are reported as null)")
    bn.add_argument("--quick", action="store_true", help="tiny sizes: checks that every part runs (for the tests)")
    sr = sub.add_parser("setup-render", help="check offscreen rendering; apt-get install its libraries if missing",
                        description="Probe an offscreen OpenGL context with the current MUJOCO_GL (egl by default "
                                    "on a headless Linux); on Debian/Ubuntu install the packages it needs when it "
                                    "fails. Exits 0 either way (only rendering needs OpenGL) unless --strict.")
    sr.add_argument("--no-install", action="store_true", help="only check, install nothing")
    sr.add_argument("--strict", action="store_true", help="exit 1 when rendering does not work")
    ca = sub.add_parser("cache", help="print where the persistent caches are and their size; --clear empties them",
                        description="The JAX compilation cache and mjxleg's trace cache ($MJXLEG_CACHE_DIR, default "
                                    "~/.cache/mjxleg/jax). Both evict their least recently used entries past "
                                    "$MJXLEG_CACHE_MAX_MB (default 2048).")
    ca.add_argument("--clear", action="store_true", help="delete every cached entry")
    args = ap.parse_args(argv)

    if args.cmd == "cache":
        from mjxleg.rollout import tracecache

        info = tracecache.cache_info()
        if args.clear:
            freed = tracecache.clear_caches()
            print(f"cleared {info['path']}: {info['files']} files, {freed / 2**20:.1f} MB")
        else:
            print(f"{info['path']}: {info['files']} files, {info['bytes'] / 2**20:.1f} MB "
                  f"(limit {float(os.environ.get(tracecache.CACHE_SIZE_ENV, tracecache.DEFAULT_MAX_MB)):g} MB "
                  f"for JAX's entries, a quarter of it for the traced programs)")
        return 0
    from mjxleg.entry import setup_process

    setup_process()

    if args.cmd == "setup-render":
        from mjxleg.viz.render import setup_gl
        ok = setup_gl(install=not args.no_install, log=lambda m: print(m, file=sys.stderr))
        return 0 if ok or not args.strict else 1

    if args.cmd == "render":
        return _render(args)

    if args.cmd == "bench":
        from mjxleg import bench
        bench.run(args.out, growth_max=args.growth_max, quick=args.quick)
        return 0

    if args.cmd in ("sweep", "validate"):
        return _sweep_or_validate(args)

    from mjxleg import studies

    if args.cmd == "studies":
        for name, desc in sorted(studies.describe().items()):
            print(f"{name:14s} {desc}")
        return 0
    if args.cmd == "constants":
        from mjxleg.constants import table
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


def _render(args) -> int:
    from mjxleg import studies

    t0 = time.time()
    try:
        times = [float(x) for x in args.times.split(",") if x.strip()]
    except ValueError:
        print(f"mjxleg: error: --times must be comma-separated numbers in ms, got {args.times!r}", file=sys.stderr)
        return 2
    try:
        width, height = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        print(f"mjxleg: error: --size must be WIDTHxHEIGHT in pixels, e.g. 320x480, got {args.size!r}", file=sys.stderr)
        return 2
    try:
        res = studies.render_variant(args.target, args.variant, args.out, times_ms=times, gif=not args.no_gif,
                                     quick=args.quick, width=width, height=height)
    except ParamError as e:
        print(f"mjxleg: error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:  # no OpenGL context
        print(f"mjxleg: error: {e}", file=sys.stderr)
        return 1
    made = ", ".join(str(p) for p in (res["strip"], res["gif"]) if p is not None)
    print(f"[mjxleg] {args.target} variant {args.variant} ({res['status']}; "
          + ", ".join(f"{k} = {v:g}" for k, v in res["variant"].items()) + f"): {made} in {time.time() - t0:.0f} s",
          file=sys.stderr)
    return 0


def _sweep_or_validate(args) -> int:
    """``mjxleg validate`` and ``mjxleg sweep``: the config is read and checked before anything starts."""
    from mjxleg.sweeps import config as config_lib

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
    from mjxleg.sweeps import distributed, runner

    t0 = time.time()
    try:
        with distributed.client_for(workers=args.workers, scheduler=args.scheduler) as client:
            runner.sweep_config(cfg, args.out, client=client, progress=not args.quiet, collect=False)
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
    console_main()
