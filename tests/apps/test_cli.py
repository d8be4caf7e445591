"""The ``underact`` command: conventions (--help, exit codes, stderr) and the
README's main job."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

import underact as ua
from support import ROOT, URDF


def underact(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "underact.apps.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_help_and_version():
    done = underact("--help")
    assert done.returncode == 0 and "swingup" in done.stdout and "info" in done.stdout
    assert underact("--version").stdout.startswith("underact ")
    assert underact("swingup", "--help").returncode == 0
    as_module = subprocess.run([sys.executable, "-m", "underact", "--help"], capture_output=True, text=True,
                               timeout=600)
    assert as_module.returncode == 0 and as_module.stdout == done.stdout  # python -m underact is the command


def test_usage_error_exits_2():
    done = underact("swingup")
    assert done.returncode == 2 and "URDF" in done.stderr


@pytest.mark.parametrize("command, message", [
    (["swingup", "acrobot", "--duration", "nan"], "argument --duration: must be finite, got 'nan'"),
    (["swingup", "acrobot", "--dt", "-1"], "argument --dt: must be positive, got '-1'"),
    (["swingup", "acrobot", "--torque-limit", "0"], "argument --torque-limit: must be positive"),
    (["swingup", "acrobot", "--offset", "1e999"], "argument --offset: must be finite"),
    (["info", "acrobot", "--gravity", "g"], "argument --gravity: must be a number, got 'g'"),
    (["info", "acrobot", "--gravity", "-9.81"], "argument --gravity: must not be negative, got '-9.81'"),
    (["tune", "acrobot", "--budget", "2.5"], "argument --budget: must be a positive integer, got '2.5'"),
    (["robustness", "acrobot", "--repeats", "0"], "argument --repeats: must be a positive integer"),
    (["robustness", "acrobot", "--workers", "-2"], "argument --workers: must be a positive integer"),
])
def test_a_bad_option_value_is_a_usage_error_naming_the_option(command, message, capsys):
    from underact.apps.cli import main

    with pytest.raises(SystemExit) as done:
        main(command)
    assert done.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.parametrize("command, message", [
    (["swingup", "acrobot", "--dt", "5", "--duration", "1"], "--dt 5 is longer than --duration 1"),
    (["robustness", "acrobot", "--effects", "mass", "bogus"],
     "--effects: unknown effect 'bogus'; known effects: mass, com,"),
])
def test_options_the_command_can_judge_before_any_work_are_usage_errors(command, message, capsys):
    from underact.apps.cli import main

    assert main(command) == 2 and message in capsys.readouterr().err


def test_a_joint_name_the_terminal_cannot_show_is_escaped_not_a_crash(tmp_path):
    urdf = tmp_path / "named.urdf"
    urdf.write_text((URDF / "acrobot.urdf").read_text().replace('"shoulder"', '"\u00e9paule"'), encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "underact", "info", str(urdf)], capture_output=True,
                          env={**os.environ, "PYTHONIOENCODING": "ascii"}, timeout=300)
    assert done.returncode == 0, done.stderr.decode()
    assert b"\\xe9paule" in done.stdout and b"Traceback" not in done.stderr


def test_a_bundled_name_is_the_model_even_beside_a_folder_of_that_name(tmp_path):
    (tmp_path / "acrobot").mkdir()
    done = underact("info", "acrobot", cwd=tmp_path)
    assert done.returncode == 0 and "acrobot.urdf" in done.stdout, done.stderr


def test_a_reader_that_stops_reading_ends_the_command_quietly():
    """``underact info acrobot | head -1``: 141, as for a command SIGPIPE
    ends, and no "Broken pipe" error on stderr."""
    done = subprocess.Popen([sys.executable, "-m", "underact", "info", "acrobot"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    done.stdout.close()  # before the command has imported anything, let alone printed
    assert done.wait(timeout=600) == 141
    assert done.stderr.read() == ""


def test_a_warning_is_one_line_even_when_its_library_wrote_several():
    from underact.apps.cli import _warning_line

    said = _warning_line("\ncasadi: a numpy function\n  was called\n", FutureWarning, "casadi.py", 913)
    assert said == "underact: warning: FutureWarning: casadi: a numpy function was called\n"


def test_missing_file_is_an_error_on_stderr(tmp_path):
    done = underact("info", tmp_path / "none.urdf")
    assert done.returncode == 1 and done.stdout == ""
    assert "none.urdf" in done.stderr and "Traceback" not in done.stderr


def test_info_reports_partition_and_coupling():
    done = underact("info", URDF / "acrobot.urdf", "--gravity", "9.8")
    assert done.returncode == 0
    assert re.search(r"shoulder\s+continuous\s+passive", done.stdout)
    assert re.search(r"elbow\s+continuous\s+active", done.stdout)
    assert "strong inertial coupling holds" in done.stdout and "0.75" in done.stdout


def test_info_takes_a_bundled_name_and_fits_its_columns_to_long_names(tmp_path):
    done = underact("info", "gymnast")
    assert done.returncode == 0 and re.search(r"hands\s+continuous\s+passive", done.stdout)
    long = tmp_path / "long.urdf"
    long.write_text((URDF / "acrobot.urdf").read_text().replace('"shoulder"', '"shoulder_pan_joint_of_the_arm"'))
    table = underact("info", long).stdout.splitlines()
    header = next(line for line in table if line.startswith("joint"))
    row = next(line for line in table if line.startswith("shoulder_pan_joint_of_the_arm"))
    assert row.index("continuous") == header.index("type")  # the columns stay aligned
    assert "friction" in header


@pytest.mark.slow
def test_readme_main_job_writes_plot(tmp_path):
    readme = (ROOT / "README.md").read_text()
    command = re.search(r"\.venv/bin/underact (swingup [^\n`]*)", readme).group(1).split()
    outputs = []
    for argument in ("--plot", "--html"):  # write into tmp_path, not the checkout
        if argument in command:
            i = command.index(argument) + 1
            command[i] = str(tmp_path / command[i])
            outputs.append(command[i])
    assert "--plot" in command
    done = underact(*command, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert re.search(r"swing-up time:\s+\d+\.\d+ s", done.stdout)
    assert "balanced:        yes" in done.stdout
    for path in outputs:
        assert (tmp_path / path).is_file() and (tmp_path / path).stat().st_size > 10_000, path


def test_an_unwritable_output_is_refused_before_the_run(tmp_path):
    done = underact("swingup", URDF / "acrobot.urdf", "--duration", "100", "--plot", tmp_path / "no" / "run.png")
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert f"cannot write {tmp_path / 'no' / 'run.png'}: folder {tmp_path / 'no'} does not exist" in done.stderr
    assert "swing-up time" not in done.stdout  # refused before simulating 100 s


def test_a_file_error_is_reported_by_name_without_a_traceback(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    done = underact("robustness", URDF / "acrobot.urdf", "--out", blocker / "sub", "--effects", "mass",
                    "--repeats", "1", "--duration", "0.1")
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert str(blocker) in done.stderr and done.stderr.startswith("underact: error:")


def test_a_figures_folder_that_is_a_file_is_refused_before_the_runs(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    done = underact("realaigym", "--quick", "--robot", "acrobot", "--methods", "collocated", "--figures", blocker,
                    "--json", tmp_path / "out.json")
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert f"cannot write {blocker / 'figure.png'}: {blocker} is a file, not a folder" in done.stderr


def test_every_leaderboard_figure_is_checked_before_the_first_run(tmp_path, monkeypatch):
    from underact.apps import realaigym

    monkeypatch.setattr(realaigym, "simulate", lambda *a, **k: pytest.fail("a run started"))
    (tmp_path / "figs" / "pendubot-collocated.png").mkdir(parents=True)  # the last run's figure
    with pytest.raises(ua.InputError, match="pendubot-collocated.png: it is a folder"):
        realaigym.run_leaderboard(("acrobot", "pendubot"), ["collocated"], figures=tmp_path / "figs")


def test_robustness_checks_every_file_it_will_write_before_the_runs(tmp_path):
    (tmp_path / "out" / "robustness.png").mkdir(parents=True)  # a folder where the figure goes
    done = underact("robustness", "acrobot", "--out", tmp_path / "out", "--effects", "mass", "--repeats", "1",
                    "--duration", "5")
    assert done.returncode == 1 and "robustness.png: it is a folder" in done.stderr
    assert not (tmp_path / "out" / "robustness.json").exists()


@pytest.mark.parametrize("options, said", [
    (["--workers", "2", "--journal", "j.jsonl"], "--workers, --journal: only with --robustness"),
    (["--robustness", "--figures", "figs"], "--figures: only without --robustness"),
    (["--robustness", "--json", "out.json", "--journal", "out.json"], "--json and --journal both name"),
    (["--figures", ""], "argument --figures: give a name, not an empty path"),
])
def test_realaigym_refuses_options_that_would_be_ignored_or_clash(tmp_path, options, said):
    """A bad command line: exit 2, said before anything is written."""
    done = underact("realaigym", "--quick", "--robot", "acrobot", *options, cwd=tmp_path)
    assert done.returncode == 2 and said in done.stderr and "underact realaigym: error:" in done.stderr
    assert not list(tmp_path.iterdir())


def test_a_swing_up_shorter_than_the_balance_it_must_hold_says_so(tmp_path):
    """A short run (an animation, say) still runs and writes its files, but
    it is not called a failed swing-up: it is too short to count."""
    done = underact("swingup", "acrobot", "--duration", "2.9", "--csv", tmp_path / "run.csv")
    assert done.returncode == 3 and "Traceback" not in done.stderr
    assert "balanced:        no (the run is shorter than the 3 s it must hold)" in done.stdout
    assert "a 2.9 s run is shorter than the 3 s at the end that must be balanced" in done.stderr
    assert "did not swing up" not in done.stderr and (tmp_path / "run.csv").is_file()


def test_a_failed_swing_up_names_the_limit_it_ran_under_the_urdfs_included(capsys):
    """No --torque-limit: the URDF's <limit effort> (6 N m) applies, and is said."""
    from underact.apps.cli import main

    assert main(["swingup", "realaigym_acrobot", "--duration", "3.5"]) == 3
    assert "did not swing up and balance within 3.5 s under the limit [6.0] N m" in capsys.readouterr().err
    assert main(["swingup", "acrobot", "--duration", "3.5"]) == 3  # no limit in the file, none given
    assert capsys.readouterr().err.strip().endswith("did not swing up and balance within 3.5 s")


def test_an_output_may_not_overwrite_what_the_command_reads(tmp_path):
    (tmp_path / "in.npz").write_bytes(b"the input, kept")
    done = underact("swingup", "acrobot", "--method", "optimized", "--plan", "in.npz", "--csv", "./in.npz",
                    cwd=tmp_path)
    assert done.returncode == 2 and f"names {tmp_path / 'in.npz'}, which the command reads" in done.stderr
    assert (tmp_path / "in.npz").read_bytes() == b"the input, kept"


def test_an_output_of_an_unknown_kind_is_refused_before_the_run(tmp_path):
    done = underact("swingup", URDF / "acrobot.urdf", "--duration", "100", "--plot", tmp_path / "run.jpg")
    assert done.returncode == 2 and "argument --plot: use .png, .svg or .pdf, got" in done.stderr
    assert "swing-up time" not in done.stdout


@pytest.mark.parametrize("outputs, said", [
    (["--csv", "run.npz", "--save-plan", "./run.npz"], "--csv and --save-plan both name {tmp}/run.npz"),
    (["--csv", ""], "argument --csv: give a name, not an empty path"),
])
def test_outputs_that_would_lose_a_file_or_write_none_are_refused_before_the_run(tmp_path, outputs, said):
    done = underact("swingup", "acrobot", "--duration", "100", "--method", "optimized", *outputs, cwd=tmp_path)
    assert done.returncode == 2 and said.format(tmp=tmp_path) in done.stderr
    assert "swing-up time" not in done.stdout and not list(tmp_path.iterdir())


def test_output_path_accepts_folders_a_writer_creates(tmp_path):
    from underact._files import output_path as writable_path

    assert writable_path(tmp_path / "new" / "deeper" / "gains.json", creates_folders=True).parent.name == "deeper"
    with pytest.raises(ua.InputError, match="folder .*new does not exist"):
        writable_path(tmp_path / "new" / "gains.json")


def test_an_optimized_swing_up_saves_its_plan_and_a_saved_plan_is_tracked_again(tmp_path):
    plan = tmp_path / "plan.npz"
    first = underact("swingup", "realaigym_acrobot", "--method", "optimized", "--tracking", "pfl", "--save-plan",
                     plan, "--duration", "6")
    assert first.returncode == 0, first.stderr
    assert "balanced:        yes" in first.stdout and plan.exists()
    again = underact("swingup", "realaigym_acrobot", "--method", "optimized", "--plan", plan, "--duration", "6")
    assert again.returncode == 0 and "balanced:        yes" in again.stdout
    recovering = underact("swingup", "realaigym_acrobot", "--method", "optimized", "--plan", plan, "--recovery",
                          "collocated", "--duration", "6")
    assert recovering.returncode == 0 and "balanced:        yes" in recovering.stdout
    assert "plan given up:   never" in recovering.stdout  # the model is the plant: the plan is followed
    switch = [re.search(r"swing-up time:\s+(\S+)", done.stdout).group(1) for done in (first, again, recovering)]
    assert switch[0] == switch[1] == switch[2]  # the plan's end, whichever tracker follows it
    elsewhere = underact("swingup", "realaigym_acrobot", "--method", "optimized", "--plan", plan, "--tracking", "pfl",
                         "--dt", "0.001", "--duration", "0.1")
    assert ("underact: warning: --tracking pfl reproduces a plan only at its own step (0.002 s); at --dt 0.001"
            in elsewhere.stderr)
    assert "reproduces a plan" not in again.stderr


@pytest.mark.parametrize("arguments, said", [
    (("--tracking", "pfl"), "--tracking: only with --method optimized"),
    (("--method", "optimized", "--plan", "p.npz", "--planning", "compiled"), "--plan gives a plan made already"),
    (("--recovery", "energy"), "--recovery: only with --method optimized"),
])
def test_optimized_only_flags_are_refused_elsewhere(arguments, said):
    done = underact("swingup", "realaigym_acrobot", *arguments)
    assert done.returncode == 2 and said in done.stderr and "Traceback" not in done.stderr
