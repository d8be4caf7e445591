"""Controller timing benchmark: ``python benchmarks/bench_controllers.py [--quick] [--json PATH]``.

The same as ``underact bench``; see underact/apps/benchmark.py for what each row
measures.
"""

import sys

from underact.apps.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
