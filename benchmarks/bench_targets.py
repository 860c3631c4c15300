"""Speed and size of the integer core beside emlearn and plain float C.

Prints the same table as ``smartcup bench`` and every goal with its figure
(met or missed). Usage: ``python benchmarks/bench_targets.py [--quick] [--json PATH]``.
"""

from __future__ import annotations

import sys

from smartcup.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
