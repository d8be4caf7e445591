"""What underact promises about the files it writes and reads
(docs/security.md): atomic writes, one path rule for checks and writers,
UTF-8 whatever the locale, bounded reads, safe names."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import underact as ua
from support import URDF
from underact._files import atomic_write, output_path, safe_name
from underact.simulation.trajectory import SUFFIXES


def run(n: int = 200) -> ua.Trajectory:
    t = np.linspace(0.0, 1.0, n)
    q = np.column_stack([np.sin(t), np.cos(t)])
    return ua.Trajectory(t, q, q, q[:, :1], ["swing-up"] * n, ("shoulder", "elbow"), ("elbow",))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_save_that_fails_midway_keeps_the_old_file(tmp_path, suffix):
    """A disk that fills up midway (RLIMIT_FSIZE: writes past 64 kB fail)."""
    path = run(50).save(tmp_path / f"run{suffix}")
    before = path.read_bytes()
    code = (
        "import resource, signal, sys, numpy as np, underact as ua\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (65536, resource.RLIM_INFINITY))\n"
        "t = np.linspace(0, 1, 20000)\n"
        "run = ua.Trajectory(t, np.zeros((20000, 2)) + t[:, None], np.zeros((20000, 2)), np.zeros((20000, 1)),\n"
        "                    ['a'] * 20000, ('shoulder', 'elbow'), ('elbow',))\n"
        "try:\n"
        "    run.save(sys.argv[1])\n"
        "except ua.InputError as err:\n"
        "    print(err)\n"
        "    sys.exit(7)\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 7 and "cannot write trajectory" in done.stdout, done.stderr
    assert path.read_bytes() == before and len(ua.Trajectory.load(path)) == 50
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left behind


def test_an_interrupted_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "page.html"
    path.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_write(path) as handle:
        handle.write("half of the new")
        raise KeyboardInterrupt
    assert path.read_text() == "old" and len(list(tmp_path.iterdir())) == 1


def test_a_rewrite_keeps_the_old_files_permissions(tmp_path):
    path = run(5).save(tmp_path / "run.csv")
    path.chmod(0o600)
    run(6).save(path)
    assert (path.stat().st_mode & 0o777, len(ua.Trajectory.load(path))) == (0o600, 6)


def test_a_read_only_file_is_not_replaced(tmp_path, monkeypatch):
    path = run(5).save(tmp_path / "run.csv")
    path.chmod(0o444)
    if os.geteuid() == 0:  # root may write any file: ask as a user would
        access = os.access
        monkeypatch.setattr(os, "access", lambda p, mode: access(p, mode) and not (Path(p) == path and mode & os.W_OK))
    with pytest.raises(ua.InputError, match=f"cannot write {path}: the file is read-only"):
        run(6).save(path)
    assert len(ua.Trajectory.load(path)) == 5


def test_a_csv_cut_short_is_refused_on_load(tmp_path):
    path = run(2000).save(tmp_path / "run.csv")
    text = path.read_text()
    path.write_text(text[:len(text) // 2])  # what a Ctrl-C during a plain write left
    with pytest.raises(ua.InputError, match="cut short"):
        ua.Trajectory.load(path)


def test_saving_under_the_c_locale_round_trips_unicode_names(tmp_path):
    code = (
        "import locale, sys, numpy as np, underact as ua\n"
        "assert locale.getpreferredencoding(False).lower() in ('ascii', 'ansi_x3.4-1968')\n"
        "t = np.linspace(0, 1, 5)\n"
        "names = ('\\u00e9paule', 'coude')  # escaped: the C locale cannot carry the letters in argv\n"
        "run = ua.Trajectory(t, np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 1)), ['\\u00e7a'] * 5, names)\n"
        "run.save(sys.argv[1])\n"
        "back = ua.Trajectory.load(sys.argv[1])\n"
        "assert back.joint_names == names and back.mode[0] == '\\u00e7a'\n"
    )
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "run.csv")], env=env, capture_output=True,
                          text=True, encoding="utf-8", errors="replace")
    assert done.returncode == 0, done.stderr


#: (path, suffixes, accepted): one rule for the checks before a run and the writers after it.
PATH_CASES = [
    ("run.csv", SUFFIXES, True),
    ("run.CSV", SUFFIXES, True),
    ("run.Npz", SUFFIXES, True),
    ("run.txt", SUFFIXES, False),
    ("folder", SUFFIXES, False),  # a folder named like no file
    ("folder.csv", SUFFIXES, False),  # a folder named like a file
    ("missing/run.csv", SUFFIXES, False),
]


@pytest.mark.parametrize("name, suffixes, accepted", PATH_CASES)
def test_every_path_check_agrees_with_its_writer(tmp_path, name, suffixes, accepted):
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder.csv").mkdir()
    path = tmp_path / name
    try:
        output_path(path, suffixes)
        checked = True
    except ua.InputError:
        checked = False
    try:
        run(5).save(path)
        written = True
    except ua.InputError:
        written = False
    assert checked == written == accepted


@pytest.mark.parametrize("name", ["folder.csv", "folder", "out.CSV"])
def test_the_cli_refuses_before_the_run_what_the_writer_would_refuse(tmp_path, name):
    (tmp_path / "folder.csv").mkdir()
    (tmp_path / "folder").mkdir()
    done = subprocess.run([sys.executable, "-m", "underact.apps.cli", "swingup", "acrobot", "--duration", "0.01",
                           "--csv", str(tmp_path / name)], capture_output=True, text=True, timeout=120)
    if name == "folder.csv":  # the file system's answer
        assert done.returncode == 1 and "it is a folder" in done.stderr
    elif name == "folder":  # a name the writer cannot take: a bad command line
        assert done.returncode == 2 and "argument --csv: use .csv or .npz" in done.stderr
    else:  # accepted, and written as a CSV
        assert done.returncode in (0, 3) and len(ua.Trajectory.load(tmp_path / name)) == 11


def test_a_robot_name_with_dots_and_slashes_writes_only_under_the_working_folder(tmp_path):
    evil = tmp_path / "work" / "evil.urdf"
    evil.parent.mkdir()
    evil.write_text((URDF / "acrobot.urdf").read_text().replace('<robot name="acrobot">',
                                                                  '<robot name="/../../../victim">'))
    done = subprocess.run([sys.executable, "-m", "underact.apps.cli", "robustness", "evil.urdf", "--duration",
                           "2", "--effects", "mass", "--repeats", "1", "--workers", "1"],
                          cwd=evil.parent, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]  # nothing above the working folder
    assert (evil.parent / "robustness-victim" / "robustness.json").is_file()
    assert safe_name("/../../../victim") == "victim" and safe_name("..") == "robot"


def test_an_npz_that_unpacks_past_the_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "zeros.npz"
    np.savez_compressed(path, t=np.zeros(2_000_000))
    assert path.stat().st_size < 100_000
    monkeypatch.setenv("UNDERACT_MAX_FILE_BYTES", "1000000")
    with pytest.raises(ua.InputError, match="unpacks to .* over the 1000000-byte limit"):
        ua.Trajectory.load(path)


def test_an_array_header_declaring_more_than_its_data_is_refused_before_allocating(tmp_path):
    """A header is text: (10**11,) float64 would be an 800 GB allocation."""
    path = run(5).save(tmp_path / "run.npz")
    with zipfile.ZipFile(path) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    header = members["t.npy"][:128].decode("latin-1")
    lying = header.replace("(5,)", "(100000000000,)").replace(" " * 11 + "\n", "\n")  # the padding keeps 128 bytes
    assert len(lying) == 128 and lying.endswith("\n")
    members["t.npy"] = lying.encode("latin-1") + members["t.npy"][128:]
    with zipfile.ZipFile(tmp_path / "lying.npz", "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(ua.InputError, match=r"lying.npz: array 't' declares shape \(100000000000,\) of float64, "
                                            r"more data than the file holds"):
        ua.Trajectory.load(tmp_path / "lying.npz")


def test_an_edited_trajectory_does_not_replace_a_saved_one(tmp_path):
    path = run(5).save(tmp_path / "run.npz")
    before = path.read_bytes()
    edited = run(5)
    edited.q[3, 0] = np.nan
    with pytest.raises(ua.InputError, match=r"trajectory q is not finite at sample 3"):
        edited.save(path)
    assert path.read_bytes() == before


def test_json_results_are_json_any_reader_reads(tmp_path):
    """JSON has no NaN: a mean swing-up time over no success is null."""
    from underact._files import write_json

    path = write_json(tmp_path / "r.json", {"time": [[float("nan"), 1.5]], "peak": float("inf"), "n": 2})
    assert "NaN" not in path.read_text() and "Infinity" not in path.read_text()
    assert json.loads(path.read_text(), parse_constant=pytest.fail) == {"time": [[None, 1.5]], "peak": None, "n": 2}


def test_complex_and_non_boolean_values_are_refused(tmp_path):
    t = np.linspace(0, 1, 3)
    with pytest.raises(ua.InputError, match="complex"):
        ua.Trajectory(t, np.zeros((3, 2)) + 1j, np.zeros((3, 2)), np.zeros((3, 1)), ["a"] * 3)
    path = tmp_path / "odd.npz"
    np.savez(path, t=t, q=np.zeros((3, 2)), v=np.zeros((3, 2)), tau=np.zeros((3, 1)), mode=np.array(["a"] * 3),
             saturated=np.array([0, 2, 1]), joint_names=np.array(["a", "b"]), active_joints=np.array(["b"]))
    with pytest.raises(ua.InputError, match="'saturated' must hold booleans"):
        ua.Trajectory.load(path)
    np.savez(path, t=t, q=np.zeros((3, 2)), v=np.zeros((3, 2)), tau=np.zeros((3, 1)), mode=np.array(["a"] * 3),
             saturated=np.zeros(3, bool), joint_names=np.array(5), active_joints=np.array(["b"]))
    with pytest.raises(ua.InputError, match=r"odd.npz: 'joint_names' must be a list of names, got int64 of shape \(\)"):
        ua.Trajectory.load(path)


def test_a_controller_cannot_move_the_plant_by_editing_its_arguments(acrobot):
    def meddling(t, q, v):
        q[0] += 1.0
        return np.zeros(1)

    with pytest.raises(ValueError, match="read-only"):
        ua.simulate(acrobot, meddling, acrobot.hanging_configuration(), np.zeros(2), duration=0.01)


def test_overflowing_states_raise_everywhere_as_forward_dynamics_does(acrobot):
    q, v = np.zeros(2), np.full(2, 1e200)
    for call in (lambda: acrobot.forward_dynamics(q, v, [0.0]), lambda: acrobot.linearize(q, v, [0.0]),
                 lambda: acrobot.energy(q, v)):
        with pytest.raises(ua.SimulationError, match="not finite"):
            call()


def test_no_temporary_file_is_left_by_a_failed_figure(tmp_path):
    from underact.viz.plots import plot_time_history, save_figure

    fig = plot_time_history(run(10))
    with pytest.raises(ua.InputError):
        save_figure(fig, Path(tmp_path / "missing" / "a.png"))
    assert list(tmp_path.iterdir()) == []
