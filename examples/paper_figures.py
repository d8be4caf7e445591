"""Reproduce Section 3 of the paper: Figures 4-9 for the Acrobot of Table 1.

Run ``python examples/paper_figures.py [DIR]`` from any folder
(default DIR: ``paper_figures``); the same as ``underact paper --out DIR``.
First it shows the analysis behind Figures 5 and 8 with the library calls,
then writes every figure and ``summary.json``. See
``docs/reproducing_the_paper.md`` for how the results compare with the paper.
"""

import sys
from pathlib import Path

import numpy as np

import underact as ua
from underact.analysis import CollocatedZeroDynamics, NonCollocatedZeroDynamics, find_equilibria
from underact.apps.paper import reproduce, summary_text

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "paper_figures")

acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)  # Table 1, g = 9.8

# Eq. (57): the non-collocated loop holding q1 = pi/2 leaves the elbow free.
noncollocated = NonCollocatedZeroDynamics(acrobot, ua.ConstantReference(np.pi / 2))
print("zero dynamics (57), state", noncollocated.state_names)
for equilibrium in find_equilibria(noncollocated):
    print("  ", equilibrium)

# Eq. (54): the collocated loop with the arctan reference (53) is third order.
collocated = CollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=1.0))
print("zero dynamics (54), state", collocated.state_names)
for equilibrium in find_equilibria(collocated):
    print("  ", equilibrium)

print(summary_text(reproduce(OUT)))
print(f"figures and summary.json in {OUT}/")
