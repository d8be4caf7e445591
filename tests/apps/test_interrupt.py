"""Ctrl-C: the command exits 130 with one line on stderr, no traceback, and
no partial output file (README, underact.apps)."""

from __future__ import annotations

import importlib
import signal
import subprocess
import sys
import threading
import warnings

import numpy as np

import underact as ua
from underact.apps.cli import main

#: Where the swingup command finds simulate (imported inside run_swingup, at each call).
SIMULATION = importlib.import_module("underact.simulation.simulate")


def interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_an_interrupted_run_exits_130_with_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C in the simulation: nothing was printed yet, nothing is written,
    and the warning format the command set is put back."""
    monkeypatch.setattr(SIMULATION, "simulate", interrupt)
    before = warnings.formatwarning
    out = tmp_path / "run.csv"
    assert main(["swingup", "acrobot", "--duration", "5", "--csv", str(out)]) == 130
    said = capsys.readouterr()
    assert said.err == "underact: interrupted\n"
    assert said.out == ""
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert warnings.formatwarning is before


def test_an_interrupt_while_the_trajectory_is_written_leaves_no_partial_file(tmp_path, monkeypatch, capsys):
    """Ctrl-C halfway through writing --csv (its header written): no file at
    the path and no temporary one beside it; an older file there stays as it was."""
    def two_samples(system, controller, q0, v0, duration, dt, progress):  # balanced, start to end
        q = np.tile(system.upright_configuration(), (2, 1))
        return ua.Trajectory([0.0, duration], q, np.zeros_like(q), np.zeros(2), ["balance"] * 2, system.joint_names,
                             system.active_joints)

    def cut_short(self, handle):
        handle.write("t,q:shoulder\n")
        handle.flush()
        raise KeyboardInterrupt

    monkeypatch.setattr(SIMULATION, "simulate", two_samples)
    monkeypatch.setattr(ua.Trajectory, "_write_csv", cut_short)
    out = tmp_path / "run.csv"
    assert main(["swingup", "acrobot", "--duration", "5", "--csv", str(out)]) == 130
    said = capsys.readouterr()
    assert said.err == "underact: interrupted\n"
    assert "balanced:        yes" in said.out  # the run itself finished before the interrupt
    assert list(tmp_path.iterdir()) == []
    out.write_text("an older run\n")
    assert main(["swingup", "acrobot", "--duration", "5", "--csv", str(out)]) == 130
    assert out.read_text() == "an older run\n" and list(tmp_path.iterdir()) == [out]


def test_sigint_to_the_running_command_exits_130_without_a_traceback(tmp_path):
    """A real SIGINT to ``python -m underact swingup``, sent once the command
    is inside its work: ``-X importtime`` names each module as it is
    imported, and the swingup command imports underact.studies (for --gains)
    only once it runs, after its own imports and its command line."""
    out = tmp_path / "run.csv"
    command = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "underact", "swingup", "acrobot",
                                "--duration", "1000", "--csv", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               # a runner started with SIGINT ignored (nohup, "pytest &") passes that on
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = threading.Timer(600, command.kill)  # should it never get there: the loop below ends with stderr
    deadline.daemon = True
    deadline.start()
    try:
        lines = []
        for line in command.stderr:  # until the end of stderr, should the command never get there
            lines.append(line)
            if "underact.studies" in line:
                command.send_signal(signal.SIGINT)
                break
        assert "underact.studies" in lines[-1], "".join(lines[-20:])
        stdout, rest = command.communicate(timeout=300)
    finally:
        deadline.cancel()
        command.kill()
        command.wait()
    stderr = "".join(lines) + rest
    assert command.returncode == 130
    assert "Traceback" not in stderr
    assert stderr.splitlines()[-1] == "underact: interrupted"
    assert stdout == ""
    assert list(tmp_path.iterdir()) == []
