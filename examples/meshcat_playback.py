"""Swing the paper's Acrobot up and watch it in meshcat.

Run ``python examples/meshcat_playback.py`` (from any folder).
meshcat prints a URL such as http://127.0.0.1:7000/static/: open it in a
browser and the playback starts as soon as the page connects; it loops until
Ctrl-C. The server listens on loopback only, so on a remote machine forward
the port first (``ssh -L 7000:127.0.0.1:7000 user@host``) and open the same
URL locally.

To share a run instead, write one file that opens anywhere, offline::

    from underact.viz.playback import export_html
    export_html(acrobot, trajectory, "acrobot.html", ghost=goal)
"""


import numpy as np

import underact as ua
from underact.viz.playback import play

acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)  # Table 1 of the paper, g = 9.8
goal = acrobot.upright_configuration()
controller = ua.swing_up(acrobot, goal=goal)
# 15 s: the swing-up hands over to balance at about 10.2 s, so each loop
# shows some 5 s of balancing upright too.
trajectory = ua.simulate(acrobot, controller, acrobot.hanging_configuration(), np.zeros(acrobot.n),
                         duration=15.0)
print(trajectory)

# The goal is drawn as a translucent ghost; the label above the robot names
# the controller mode (swing-up, then balance).
try:
    play(acrobot, trajectory, ghost=goal, loop=True)
except KeyboardInterrupt:  # Ctrl-C is how the looping playback ends, not an error: no traceback
    print()  # the shell's prompt on a line of its own, after the terminal's ^C
