"""The RealAIGym simulation leaderboard (v2).

``python benchmarks/realaigym.py [--quick] [--json PATH] [--figures DIR]``:

The same as ``underact realaigym``; see underact/apps/realaigym.py for the
protocol and the published rows it prints beside underact's.
"""

import sys

from underact.apps.cli import main

if __name__ == "__main__":
    sys.exit(main(["realaigym", *sys.argv[1:]]))
