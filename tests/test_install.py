"""A non-editable install works from anywhere: the wheel built from this
checkout carries its bundled models, and the commands and examples run from
an empty folder, with the test environment's dependencies."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from support import ROOT, modules


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(environment, scripts folder) of the wheel installed into a folder of its own."""
    work = tmp_path_factory.mktemp("install")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                    "--wheel-dir", str(work / "wheel"), str(ROOT)], check=True, capture_output=True)
    wheel = next((work / "wheel").glob("underact-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(work / "site"), str(wheel)], check=True, capture_output=True)
    # the installed copy comes first on the path, before the checkout's editable install
    env = {**os.environ, "PYTHONPATH": str(work / "site")}
    return env, work / "site" / "bin"


def run(installed, tmp_path, *command):
    env, _ = installed
    return subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)


def test_the_wheel_is_what_runs(installed, tmp_path):
    done = run(installed, tmp_path, sys.executable, "-c",
               "import underact as ua; print(ua.__file__); print(ua.models.path('acrobot'))")
    module, acrobot = done.stdout.split()
    assert "site" in module and str(ROOT) not in module, done.stderr
    assert acrobot.startswith(module.rsplit("underact", 1)[0]) and acrobot.endswith("acrobot.urdf")


def test_commands_run_from_an_empty_folder(installed, tmp_path):
    _, scripts = installed
    swing = run(installed, tmp_path, str(scripts / "underact"), "swingup", "acrobot", "--gravity", "9.8",
                "--plot", "a.png")
    assert swing.returncode == 0, swing.stderr
    assert (tmp_path / "a.png").stat().st_size > 10_000
    paper = run(installed, tmp_path, str(scripts / "underact"), "paper", "--quick", "--out", "figs")
    assert paper.returncode == 0, paper.stderr
    assert {f"fig{k}.png" for k in range(4, 10)} <= {p.name for p in (tmp_path / "figs").iterdir()}
    bench = run(installed, tmp_path, str(scripts / "underact"), "bench", "--help")
    assert bench.returncode == 0 and "--quick" in bench.stdout, bench.stderr


def test_the_wheel_carries_every_module_of_the_checkout(installed, tmp_path):
    """Each module imports from the wheel (the commands import theirs on
    first use: ``bench --quick`` itself runs from the checkout, in
    tests/apps/test_benchmark.py, without a second compile of its kernels)."""
    done = run(installed, tmp_path, sys.executable, "-c",
               "import importlib, sys; [importlib.import_module(name) for name in sys.argv[1:]]; "
               "print(sys.modules['underact'].__file__)", *sorted(modules()))
    assert done.returncode == 0, done.stderr
    assert str(ROOT) not in done.stdout


def test_an_example_runs_from_an_empty_folder(installed, tmp_path):
    done = run(installed, tmp_path, sys.executable, str(ROOT / "examples" / "gymnast_swingup.py"), "g.png")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("balanced") and (tmp_path / "g.png").is_file()
