"""``python -m mjxleg.bench --worker SPEC`` or ``--probe NAME SPEC``: a process of the benchmark (an entry point)."""

import json
import sys

from mjxleg.entry import setup_process

if len(sys.argv) == 3 and sys.argv[1] == "--worker":
    setup_process()   # a worker is an entry point: the same caches as the mjxleg command
    from mjxleg.bench.workers import worker_main

    worker_main(json.loads(sys.argv[2]))
elif len(sys.argv) == 4 and sys.argv[1] == "--probe":
    setup_process()
    from mjxleg.bench.probes import probe_main

    probe_main(sys.argv[2], json.loads(sys.argv[3]))
else:
    sys.exit("usage: python -m mjxleg.bench --worker SPEC | --probe NAME SPEC (the benchmark is `mjxleg bench`)")
