"""The default study as a script: ``python studies/quickstart.py [OUT_DIR]``.

Same as ``mjxleg run quickstart --out OUT_DIR``: the seed-004 isolated limb with 0-7 kg buttock
mass against the Shape 1 front-end; writes summary.csv/.parquet, the comparison with seed 004
Table A1 and quickstart.png.
"""

import sys

import mjxleg.studies

if __name__ == "__main__":
    mjxleg.studies.run("quickstart", sys.argv[1] if len(sys.argv) > 1 else "out/quickstart")
