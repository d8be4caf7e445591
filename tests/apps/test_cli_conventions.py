"""The ``underact`` command's conventions a user meets first: one-line
errors, what a mistyped robot is said to be, each command's --help, and the
examples that stand beside the command."""

from __future__ import annotations

import importlib
import re
import runpy
import subprocess
import sys

import pytest

from support import ROOT
from underact.apps.cli import main

COMMANDS = ("info", "swingup", "play", "bench", "paper", "robustness", "tune", "realaigym")


def help_of(command, capsys) -> str:
    """``underact COMMAND --help``'s text, which exits 0."""
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command, said", [
    (["swingup", "acrobot", "--duration", "-5"],
     "underact swingup: error: argument --duration: must be positive, got '-5'"),
    (["swingup", "acrobot", "--dt", "0"], "underact swingup: error: argument --dt: must be positive, got '0'"),
    (["swingup", "acrobot", "--method", "bogus"], "underact swingup: error: argument --method: invalid choice"),
    (["robustness", "acrobot", "--workers", "0"], "underact robustness: error: argument --workers:"),
    (["tune", "acrobot", "--budget", "0"], "underact tune: error: argument --budget:"),
    (["swingup"], "underact swingup: error: the following arguments are required: URDF"),
    (["bogus"], "underact: error: argument COMMAND: invalid choice: 'bogus'"),
    # an unknown option is the command's, whose --help lists what it takes
    (["swingup", "acrobot", "--frobnicate"], "underact swingup: error: unrecognized arguments: --frobnicate "
                                             "(see 'underact swingup --help')"),
    ([], "underact: error: the following arguments are required: COMMAND"),
])
def test_a_bad_command_line_is_one_line_on_stderr(command, said, capsys):
    """argparse's errors as the README says every error is: one line on
    stderr (not the usage block before it), exit 2, the message kept."""
    with pytest.raises(SystemExit) as done:
        main(command)
    printed = capsys.readouterr()
    assert done.value.code == 2 and printed.out == ""
    assert len(printed.err.splitlines()) == 1 and printed.err.startswith(said), printed.err
    assert "--help" in printed.err and "usage:" not in printed.err


def test_help_still_prints_the_whole_help(capsys):
    text = help_of(["swingup"], capsys)
    assert text.startswith("usage: underact swingup") and "--duration" in text and "--gains" in text
    assert "swingup" in help_of([], capsys)


def test_a_mistyped_robot_is_neither_a_file_nor_a_bundled_model(tmp_path, monkeypatch, capsys):
    import underact as ua

    monkeypatch.chdir(tmp_path)  # no file called acrobt here
    assert main(["info", "acrobt"]) == 1
    said = capsys.readouterr().err
    assert "'acrobt' is neither a file nor a bundled model; did you mean 'acrobot'?" in said
    assert all(name in said for name in ua.models.names()) and len(said.splitlines()) == 1


def test_a_folder_given_as_the_urdf_is_said_to_be_a_folder(tmp_path, monkeypatch, capsys):
    (tmp_path / "some_folder").mkdir()
    monkeypatch.chdir(tmp_path)
    assert main(["info", "some_folder"]) == 1
    assert "some_folder is a folder, not a URDF file" in capsys.readouterr().err


def test_the_paper_summary_names_a_class_that_exists(tmp_path, monkeypatch):
    """The note printed by ``underact paper`` and examples/paper_figures.py
    points at where the choices are documented: an importable class."""
    from underact.apps import paper

    monkeypatch.setattr(paper, "FIGURES", {})  # the summary without its minutes of figures
    note = paper.reproduce(tmp_path, quick=True)["settings_note"]
    module, name = re.search(r"see ([\w.]+)\)", note).group(1).rsplit(".", 1)
    assert getattr(importlib.import_module(module), name) is paper.PaperSettings


def test_paper_help_names_a_default_an_installed_package_has(capsys):
    text = " ".join(help_of(["paper"], capsys).split())
    assert "urdf/acrobot.urdf" not in text and "the bundled acrobot" in text


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_describes_itself_atop_its_help(command, capsys):
    paragraphs = help_of([command], capsys).split("\n\n")
    assert not paragraphs[1].startswith(("options:", "positional arguments:")), paragraphs[1]
    assert paragraphs[1].rstrip().endswith(".")  # a sentence


def test_robustness_help_lists_the_effects_the_library_knows(capsys):
    from underact.studies.perturbations import EFFECTS

    text = " ".join(help_of(["robustness"], capsys).split())
    assert f"only these effects (default: all): {', '.join(EFFECTS)}" in text


def test_building_the_parser_imports_no_study():
    """The effects' help is made when shown: the command line itself leaves
    underact.studies for the commands that run studies."""
    code = ("import sys; from underact.apps.cli import build_parser; build_parser(); "
            "print('underact.studies' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.stdout.strip() == "False", done.stderr


def test_bench_quick_promises_no_seconds(capsys):
    text = " ".join(help_of(["bench"], capsys).split())
    assert "seconds, not minutes" not in text and "a minute or two" in text


@pytest.mark.parametrize("command, said", [
    (["swingup", "acrobot", "--duration", "1e9"],
     "--duration 1e9 s at the default --dt 0.001 s is 1e12 steps; at most 1e8"),
    (["swingup", "acrobot", "--duration", "2e6", "--dt", "0.01"], "--duration 2e6 s at --dt 0.01 s is 2e8 steps"),
    (["robustness", "acrobot", "--duration", "1e9"], "--duration 1e9 s at the runs' step 0.001 s is 1e12 steps"),
    (["tune", "acrobot", "--duration", "1e9", "--out", "{tmp}/gains.json"], "at the runs' step 0.001 s is 1e12"),
])
def test_a_run_of_too_many_steps_is_a_bad_command_line(command, said, tmp_path, capsys):
    assert main([argument.format(tmp=tmp_path) for argument in command]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"underact {command[0]}: error: ") and said in err and len(err.splitlines()) == 1
    assert not list(tmp_path.iterdir())  # refused before the runs and their journal


@pytest.mark.slow
def test_the_meshcat_example_shows_the_balance_and_ends_quietly_on_ctrl_c(monkeypatch, capsys):
    """examples/meshcat_playback.py, its viewer replaced by Ctrl-C: its run
    balances for the 3 s a swing-up must hold, and Ctrl-C ends it without a
    traceback."""
    from underact.simulation.metrics import BALANCE_HOLD
    from underact.viz import playback

    shown = []

    def ctrl_c(system, trajectory, **options):
        shown.append(trajectory)
        raise KeyboardInterrupt

    monkeypatch.setattr(playback, "play", ctrl_c)
    try:
        runpy.run_path(str(ROOT / "examples" / "meshcat_playback.py"), run_name="__main__")
    except KeyboardInterrupt:  # caught, not left to end pytest's session
        escaped = True
    else:
        escaped = False
    (trajectory,) = shown
    balancing = trajectory.t[trajectory.mode == "balance"]
    assert balancing.size and trajectory.duration - balancing[0] >= BALANCE_HOLD
    assert not escaped, "Ctrl-C ended the example with a traceback"
