"""Swing the three-link gymnast up from hanging to a handstand on the bar.

Run ``python examples/gymnast_swingup.py [figure.png]`` from any folder: it
prints the outcome and writes the time history (angles, velocities, torques,
with the swing-up and balance phases shaded), by default to
``gymnast_swingup.png``.

The hands are passive on the bar; the shoulder and hip are active
(the bundled gymnast.urdf, an adult-scale gymnast from Winter's anthropometric
tables). The swing-up is the collocated PFL (11) with the realizable outer
loop (55) on the arctan reference (53), gated by the energy still missing
(``underact.EnergyShapingReference``): shoulder and hip pump in phase with
the bar joint's motion, then the body straightens and coasts up, and an LQR
takes over near the handstand. The non-collocated
swing-up does not work on the gymnast: see
``tests/control/test_gymnast.py::test_noncollocated_swing_up_turns_the_body_around_the_shoulders``.
"""

import sys

import numpy as np

import underact as ua
from underact.viz.plots import plot_time_history, save_figure

gymnast = ua.load(ua.models.path("gymnast"))
controller = ua.swing_up(gymnast, method="collocated")  # defaults scale with the model
start = gymnast.hanging_configuration() + np.array([0.05, 0.0, 0.0])
trajectory = ua.simulate(gymnast, controller, start, np.zeros(gymnast.n), duration=25.0, dt=1e-3)
print(ua.evaluate_swing_up(gymnast, trajectory))

figure = plot_time_history(trajectory, gymnast,
                           title="gymnast: collocated swing-up, LQR handstand")
print("wrote", save_figure(figure, sys.argv[1] if len(sys.argv) > 1 else "gymnast_swingup.png"))
