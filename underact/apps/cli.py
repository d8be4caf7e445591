"""The ``underact`` command line.

Subcommands: ``info`` (joints and the strong inertial coupling report),
``swingup`` (simulate a swing-up, print the result, write a plot, a CSV or an
HTML playback), ``play`` (replay a saved trajectory), ``bench`` (controller
timing), ``paper`` (the paper's Figures 4-9), ``robustness`` and ``tune``.
Errors go to stderr with exit code 1 (2 for a bad command line or option
value, named before anything runs; 3 when a swing-up does not end balanced,
130 when interrupted).
"""

from __future__ import annotations

import argparse
import inspect
import math
import os
import re
import sys
import time
import warnings
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path

import numpy as np

from .._files import FIGURE_SUFFIXES, PAGE_SUFFIXES, TRAJECTORY_SUFFIXES, output_path, safe_name, suffix_choices
from ..control.swing_up import FALLBACKS, TRACKERS
from ..exceptions import InputError, MeshWarning, ModelError, UnderactError, UnderactWarning
from ..model import models
from ..model.joints import units
from ..planning.jit import METHODS as PLANNING_METHODS
from ..simulation.checks import MAX_STEPS

__all__ = ["main", "build_parser"]

SWING_UP_METHODS = ("collocated", "noncollocated", "energy", "optimized")

#: swingup's step without --dt (and without a plan to give one).
DEFAULT_STEP = 1e-3



class UsageError(InputError):
    """Options that cannot go together, or two outputs on one file: a bad
    command line (exit 2), found before any work. (An output path in a
    folder that does not exist is the file system's answer: exit 1.)"""


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are said as the command's others are:
    one line on stderr, exit 2 (argparse's own puts its usage block first,
    up to a dozen lines that bury the one that matters).

    ``late_help`` maps an option to a function making its help when the help
    is shown: for help that needs an import the command line itself must not
    make (underact.studies, which would slow every command and move the
    point where its work starts, tests/apps/test_interrupt.py).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.late_help = {}

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see '{self.prog} --help')\n")

    def format_help(self) -> str:
        for action, make in self.late_help.items():
            action.help = make()
        return super().format_help()


def _command(sub, name: str, summary: str, description: str | None = None) -> argparse.ArgumentParser:
    """A subcommand, its ``summary`` in the commands' list and its
    ``description`` (default: the summary, as a sentence) atop its --help."""
    return sub.add_parser(name, help=summary, description=description or f"{summary[0].upper()}{summary[1:]}.")


def build_parser() -> argparse.ArgumentParser:
    """The ``underact`` command line's parser, its subcommands' included.

    Returns
    -------
    argparse.ArgumentParser
        A parser whose errors are one line on stderr (exit 2); each
        subcommand sets ``run``, the function that runs it, and
        ``commands`` maps each name to its parser.
    """
    parser = _Parser(
        prog="underact",
        description="Swing up, balance and analyse underactuated robots from a URDF.",
    )
    parser.add_argument("--version", action="version", version=f"underact {version('underact')}")
    # parser_class: each subcommand's errors one line too
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    parser.commands = sub.choices  # each command's parser, by name

    info = _command(sub, "info", "joints, passive/active partition and inertial coupling")
    _add_model_arguments(info)
    info.set_defaults(run=run_info)

    swing = _command(sub, "swingup", "simulate a swing-up from hanging rest and balance")
    _add_model_arguments(swing)
    swing.add_argument("--method", choices=SWING_UP_METHODS, default="collocated",
                       help="swing-up: collocated or non-collocated PFL, the energy law (collocated PFL with a "
                       "passivity outer loop), or a plan optimized and tracked by TVLQR (default: collocated)")
    swing.add_argument("--plan", metavar="PATH", help="for --method optimized: a plan saved by --save-plan "
                       "(default: plan now)")
    swing.add_argument("--save-plan", type=_file(".npz"), metavar="PATH",
                       help="for --method optimized: save the plan (.npz)")
    swing.add_argument("--tracking", choices=TRACKERS, default=None,
                       help="for --method optimized: follow the plan by time-varying LQR, collocated PFL or "
                       "non-collocated PFL (default: tvlqr)")
    swing.add_argument("--recovery", choices=FALLBACKS, default=None,
                       help="for --method optimized with TVLQR tracking: give the plan up once the robot no longer "
                       "follows it and swing up by this method from there (default: never give it up)")
    swing.add_argument("--planning", choices=PLANNING_METHODS, default=None,
                       help="for --method optimized without --plan: evaluate the planner's intervals in CasADi's "
                       "interpreter, or compile them to C (cached; needs a C compiler) (default: interpreted)")
    swing.add_argument("--duration", type=_positive, default=20.0, help="simulated seconds (default: 20)")
    swing.add_argument("--dt", type=_positive, default=None,
                       help="integration step in s (default: 0.001; for --method optimized, the plan's step, "
                       "which its PFL trackers need to reproduce it)")
    swing.add_argument("--torque-limit", type=_positive, default=None, metavar="TAU",
                       help="saturate every active joint at TAU (N m, or N for a prismatic joint; default: the "
                       "URDF's <limit effort> when it gives one for every active joint, else none)")
    swing.add_argument("--offset", type=_finite, default=0.0, metavar="RAD",
                       help="start this far from hanging rest in every joint (default: 0)")
    swing.add_argument("--csv", type=_file(*TRAJECTORY_SUFFIXES), metavar="PATH",
                       help="write the trajectory (CSV, or NumPy's .npz by the suffix)")
    swing.add_argument("--plot", type=_file(*FIGURE_SUFFIXES), metavar="PATH",
                       help="write a time-history figure (.png/.svg/.pdf)")
    swing.add_argument("--html", type=_file(*PAGE_SUFFIXES), metavar="PATH",
                       help="write a self-contained meshcat animation (.html)")
    swing.add_argument("--gains", metavar="PATH", help="gains saved by 'underact tune' (JSON)")
    swing.set_defaults(run=run_swingup)

    replay = _command(sub, "play", "replay a saved trajectory in meshcat, live or as an HTML file")
    replay.add_argument("trajectory", metavar="TRAJ", help="trajectory file (.csv or .npz, e.g. from swingup --csv)")
    _add_model_arguments(replay)
    replay.add_argument("--html", type=_file(*PAGE_SUFFIXES), metavar="PATH",
                        help="only write a self-contained animation (.html) instead of playing live")
    replay.add_argument("--speed", type=_positive, default=1.0, help="playback rate (default: 1, real time)")
    replay.add_argument("--loop", action="store_true", help="repeat until Ctrl-C")
    replay.set_defaults(run=run_play)

    bench = _command(sub, "bench", "time the controllers, simulation and batched paths",
                     "Time the controllers, the simulation and the batched paths on this machine, and print "
                     "a table of the timings.")
    bench.add_argument("--quick", action="store_true",
                       help="few repetitions and small batches: a short run (a minute or two) to check that it "
                       "works; its timings measure nothing useful")
    bench.add_argument("--json", type=_file(".json"), metavar="PATH",
                       help="also write the rows and the machine as JSON")
    bench.set_defaults(run=run_bench)

    paper = _command(sub, "paper", "reproduce the paper's Figures 4-9 and a summary.json",
                     "Reproduce Section 3 of the paper: Figures 4-9 for the Acrobot of Table 1, and a "
                     "summary.json of what they show.")
    paper.add_argument("--out", required=True, type=_file(), metavar="DIR",
                       help="folder for the figures and summary.json")
    paper.add_argument("--quick", action="store_true", help="shorter runs and coarser grids (seconds)")
    paper.add_argument("--format", choices=("png", "svg", "pdf"), default="png", help="figure format (default: png)")
    paper.add_argument("--urdf", metavar="URDF", help="Acrobot model: a URDF file or a bundled model's name "
                       "(default: the bundled acrobot, Table 1)")
    paper.set_defaults(run=run_paper)

    robust = _command(sub, "robustness", "success rate under model mismatch, friction, noise, lag, delay, pulses")
    _add_scale_out_arguments(robust)
    effects = robust.add_argument("--effects", nargs="+", metavar="EFFECT", help="only these effects (default: all)")
    robust.late_help[effects] = _effects_help
    robust.add_argument("--repeats", type=_count, default=2, help="seeds per size of a random effect (default: 2)")
    robust.add_argument("--out", type=_file(), metavar="DIR", help="folder for robustness.json, robustness.png and the "
                        "runs.jsonl journal (default: robustness-<robot>)")
    robust.set_defaults(run=run_robustness)

    tuner = _command(sub, "tune", "tune swing-up and balance gains under a torque limit")
    _add_scale_out_arguments(tuner)
    tuner.add_argument("--budget", type=_count, default=40, help="cost evaluations (default: 40)")
    tuner.add_argument("--out", type=_file(".json"), metavar="PATH", default="gains.json",
                       help="tuned gains (default: gains.json); "
                       "PATH.jsonl journals the evaluations")
    tuner.set_defaults(run=run_tune)

    gym = _command(sub, "realaigym", "the RealAIGym simulation leaderboard (v2): every method on the C.1 "
                   "acrobot and pendubot, beside the published entries",
                   "Score every underact method by the RealAIGym simulation leaderboard's (v2) protocol on "
                   "its C.1 acrobot and pendubot, beside the published entries.")
    gym.add_argument("--robot", choices=("acrobot", "pendubot", "both"), default="both",
                     help="which robot (default: both)")
    gym.add_argument("--methods", nargs="+", metavar="ENTRY",
                     help="only these entries, by their labels in the table; quote a label with spaces, e.g. "
                     "'energy (collocated)' (default: all)")
    gym.add_argument("--quick", action="store_true",
                     help="2 s runs instead of 10 (a smoke test: too short for most entries to swing up; the "
                     "scores are not the leaderboard's)")
    gym.add_argument("--json", type=_file(".json"), metavar="PATH", help="also write the entries as JSON")
    gym.add_argument("--figures", type=_file(), metavar="DIR", help="write each run's time-history figure into DIR")
    gym.add_argument("--robustness", action="store_true",
                     help="run the robustness leaderboard's protocol instead (722 runs per robot and entry; "
                          "--quick: 20)")
    gym.add_argument("--journal", type=_file(), metavar="PATH",
                     help="with --robustness: journal finished runs in PATH (JSON "
                     "lines) and resume from it")
    _add_executor_arguments(gym)
    gym.set_defaults(run=run_realaigym)
    return parser


# Option types: argparse reports their errors as a usage error naming the
# option (exit 2), before anything runs.
def _finite(text: str) -> float:
    try:
        number = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return number


def _nonnegative(text: str) -> float:
    number = _finite(text)
    if number < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text!r}")
    return number


def _positive(text: str) -> float:
    number = _finite(text)
    if not number > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return number


def _file(*suffixes: str):
    """The type of an option naming a file to write with one of ``suffixes``
    (any file, or a folder, when none is given): not an empty path."""
    def path(text: str) -> str:
        if not text:
            raise argparse.ArgumentTypeError("give a name, not an empty path")
        if suffixes and Path(text).suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"use {suffix_choices(suffixes)}, got {text!r}")
        return text
    return path


def _effects_help() -> str:
    """--effects' help: the effects the library knows, by name."""
    from ..studies.perturbations import EFFECTS

    return f"only these effects (default: all): {', '.join(EFFECTS)}"


def _count(text: str) -> int:
    try:
        number = int(text)
    except ValueError:
        number = 0
    if number < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return number


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("urdf", metavar="URDF",
                        help="URDF file (active joints from <transmission>) or a bundled model's name: "
                        f"{', '.join(models.names())}")
    parser.add_argument("--passive", nargs="+", metavar="JOINT", help="override: the passive joints")
    parser.add_argument("--active", nargs="+", metavar="JOINT", help="override: the active joints")
    parser.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                        help="folder to resolve package:// paths (repeatable)")
    parser.add_argument("--gravity", type=_nonnegative, default=9.81, help="m/s^2 along -z (default: 9.81)")


def _load(args):
    from ..model.system import load

    return load(models.resolve(args.urdf), passive=args.passive, active=args.active,
                package_dirs=args.package_dir, gravity=args.gravity)


def run_info(args) -> int:
    from ..model.coupling import inertial_coupling

    system = _load(args)
    print(system)
    rows = [("joint", "type", "role", "range [rad or m]", "damping", "friction")]
    for joint in system.joints:
        span = "unbounded" if not np.isfinite(joint.lower) else f"{joint.lower:+.3f} .. {joint.upper:+.3f}"
        rows.append((joint.name, joint.kind, "passive" if joint.passive else "active", span, f"{joint.damping:g}",
                     f"{joint.friction:g}"))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip())
    print(inertial_coupling(system))
    try:
        print(f"upright configuration: {np.round(system.upright_configuration(), 6).tolist()}")
    except ModelError as err:  # none: without gravity, gravity doing no work, or no maximum
        print(f"upright configuration: none ({str(err).removeprefix(f'{system.source}: ')})")
    else:
        if free := system.gravity_free_joints():
            print(f"gravity-free joints:   {', '.join(free)} (gravity does no work along them: at 0, or the limit "
                  "nearest it, upright and hanging)")
    return 0


def _optimized_arguments(args, system) -> dict:
    """swing_up's plan and tracking for --method optimized (planning now, unless --plan), else nothing."""
    given = [flag for flag, value in (("--plan", args.plan), ("--save-plan", args.save_plan),
                                      ("--tracking", args.tracking), ("--planning", args.planning),
                                      ("--recovery", args.recovery)) if value]
    if args.method != "optimized":
        if given:
            raise UsageError(f"{', '.join(given)}: only with --method optimized")
        return {}
    if args.plan and args.planning:
        raise UsageError("--planning says how to plan now; --plan gives a plan made already")
    from ..planning import SwingUpPlan, plan_swing_up

    plan = (SwingUpPlan.load(args.plan) if args.plan else
            plan_swing_up(system, torque_limit=args.torque_limit, method=args.planning or "interpreted",
                          progress=None))  # a bar on a terminal: a long chain's search takes minutes
    return {"plan": plan, "tracking": args.tracking or "tvlqr", "recovery": args.recovery}


def _step(args, optimized: dict) -> float:
    """--dt, else the plan's step for --method optimized, else 1 ms."""
    if args.dt is not None:
        if optimized and optimized["tracking"] != "tvlqr" and abs(args.dt - optimized["plan"].step) > 1e-12:
            warnings.warn(f"--tracking {optimized['tracking']} reproduces a plan only at its own step "
                          f"({optimized['plan'].step:g} s); at --dt {args.dt:g} the joints it leaves free drift "
                          "off it (docs/planning.md): leave --dt out, or track with tvlqr", UnderactWarning,
                          stacklevel=2)
        return args.dt
    return optimized["plan"].step if optimized else DEFAULT_STEP


def _step_source(args, optimized: dict) -> str:
    """Where :func:`_step`'s step comes from, as a message says it."""
    return "--dt" if args.dt is not None else "the plan's step" if optimized else "the default --dt"


def _check_steps(duration: float, dt: float, step: str, fix: str = "shorten the run or lengthen --dt") -> None:
    """Refuse a run of more steps than the simulator takes (said here as a
    bad command line before any work, not as the simulator's error after
    the model loads); ``step`` names
    where ``dt`` came from (an option, the plan or a study), ``fix`` what the
    command line can do about it."""
    if duration / dt > MAX_STEPS:
        raise UsageError(f"--duration {_short(duration)} s at {step} {_short(dt)} s is {_short(duration / dt)} "
                         f"steps; at most {_short(MAX_STEPS)}: {fix}")


def _short(number: float) -> str:
    """A number as one would type it: 1e9 and 0.001, not 1e+09."""
    return re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{number:.3g}")


def run_swingup(args) -> int:
    from ..control.swing_up import swing_up
    from ..simulation.metrics import BALANCE_HOLD, evaluate_swing_up
    from ..simulation.simulate import simulate

    _check_outputs(args)  # before the run, not after it
    if args.dt is not None and args.dt > args.duration:
        raise UsageError(f"--dt {args.dt:g} is longer than --duration {args.duration:g}: no step fits in the run")
    if args.dt is not None or args.method != "optimized":  # else the plan's step, known once there is a plan
        _check_steps(args.duration, args.dt or DEFAULT_STEP, _step_source(args, {}))
    system = _load(args)
    if args.html:
        from ..viz.playback import check_visuals

        check_visuals(system)  # a missing mesh is said now, not after the run
    gains = _gains(args, system)  # before the seconds of planning
    extra = _optimized_arguments(args, system)
    dt = _step(args, extra)
    _check_steps(args.duration, dt, _step_source(args, extra))  # the plan's step, known now
    controller = swing_up(system, method=args.method, torque_limit=args.torque_limit, **extra, **gains)
    if args.save_plan:
        print(f"plan:            {extra['plan'].save(args.save_plan)}")
    q0 = system.hanging_configuration() + args.offset
    trajectory = simulate(system, controller, q0, np.zeros(system.n), duration=args.duration, dt=dt,
                          progress=sys.stderr.isatty())
    result = evaluate_swing_up(system, trajectory)
    switch = f"{result.swing_up_time:.3f} s" if result.swing_up_time is not None else "never"
    print(f"system:          {system}")
    print(f"method:          {args.method}")
    print(f"swing-up time:   {switch}")
    if args.recovery:
        lost = controller.lost_at
        print(f"plan given up:   {'never' if lost is None else f'at {lost:.3f} s, {args.recovery} swing-up after'}")
    effort = system.effort_unit()
    print(f"peak torque:     {np.round(result.peak_torque, 3).tolist()} {effort}")
    short = trajectory.duration < BALANCE_HOLD  # too short to count, whatever it did
    over = "the whole run" if short else f"the last {BALANCE_HOLD:g} s"
    print(f"final error:     {result.final_error:.4g} {units(system.joints, 'rad', 'm')} "
          f"(largest over {over})")
    if result.outside_limits:
        print(f"joint limits:    left by {', '.join(result.outside_limits)} (the simulation has no joint stops)")
    print(f"balanced:        {'yes' if result.success else 'no'}"
          + (f" (the run is shorter than the {BALANCE_HOLD:g} s it must hold)" if short else ""))
    if args.csv:
        print(f"trajectory:      {trajectory.save(args.csv)}")
    if args.plot:
        from ..viz.plots import plot_time_history, save_figure

        fig = plot_time_history(trajectory, system, title=f"{system.model.name}: {args.method} swing-up")
        print(f"plot:            {save_figure(fig, args.plot)}")
    if args.html:
        from ..viz.playback import export_html

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MeshWarning)  # said before the run
            page = export_html(system, trajectory, args.html, ghost=system.upright_configuration())
        print(f"animation:       {page}")
    if short:
        print(f"underact: {args.urdf}: a {args.duration:g} s run is shorter than the {BALANCE_HOLD:g} s at the end "
              "that must be balanced for a swing-up to count", file=sys.stderr)
        return 3
    if not result.success:
        limit = controller.torque_limit  # the option's, or the URDF's
        print(f"underact: {args.urdf}: did not swing up and balance within {args.duration:g} s"
              + (f" under the limit {limit.tolist()} {effort}" if limit is not None else "")
              + (f" and the position limits of {', '.join(result.outside_limits)}" if result.outside_limits else ""),
              file=sys.stderr)
        return 3
    return 0


#: The options naming files a command reads, which no output may overwrite.
_INPUTS = ("urdf", "trajectory", "plan", "gains")

#: Each output option, the suffixes its writer takes, and whether the writer
#: makes missing folders (a journal does).
_OUTPUTS = (("csv", TRAJECTORY_SUFFIXES, False), ("plot", FIGURE_SUFFIXES, False), ("html", PAGE_SUFFIXES, False),
            ("json", (".json",), False), ("save_plan", (".npz",), False), ("journal", (), True))


def _check_outputs(args) -> None:
    """Each output a command will write, checked by the function its writer
    uses (an empty path included), no two of them on one file and none on
    a file the command reads."""
    inputs = {Path(getattr(args, option)).resolve(): option for option in _INPUTS
              if isinstance(getattr(args, option, None), str)}
    files = {}
    for option, suffixes, creates_folders in _OUTPUTS:
        if getattr(args, option, None) is not None:
            path = output_path(getattr(args, option), suffixes, creates_folders).resolve()
            flag = f"--{option.replace('_', '-')}"
            if path in inputs:
                raise UsageError(f"{flag} names {path}, which the command reads ({_input_name(inputs[path])}); "
                                 "write the output to another file")
            if path in files:
                raise UsageError(f"--{files[path]} and {flag} both name {path}; give each output its own file")
            files[path] = option.replace("_", "-")
    if getattr(args, "figures", None) is not None:  # a folder the runs fill, made if missing
        output_path(Path(args.figures) / "figure.png", (".png",), creates_folders=True)


def _input_name(option: str) -> str:
    """An input option as the usage line names it: URDF, TRAJ's name, or --plan."""
    return option.upper() if option in ("urdf", "trajectory") else f"--{option}"


def run_realaigym(args) -> int:
    from .._files import write_json
    from ..studies.realaigym import ESTIMATED
    from .realaigym import METHODS, as_json, format_leaderboard, run_leaderboard

    _check_outputs(args)
    known = {**METHODS, **ESTIMATED} if args.robustness else METHODS
    unknown = set(args.methods or ()) - set(known)
    if unknown:
        raise UsageError(f"unknown entries {sorted(unknown)}; known: {', '.join(known)}")
    robots = ("acrobot", "pendubot") if args.robot == "both" else (args.robot,)
    scale_out = [flag for flag, value in (("--workers", args.workers), ("--scheduler", args.scheduler),
                                          ("--journal", args.journal)) if value is not None]
    if scale_out and not args.robustness:
        raise UsageError(f"{', '.join(scale_out)}: only with --robustness")
    if args.figures is not None and args.robustness:
        raise UsageError("--figures: only without --robustness (its runs are scored, not drawn)")
    if args.robustness:
        return _realaigym_robustness(args, robots)
    entries = run_leaderboard(robots, args.methods, duration=2.0 if args.quick else 10.0, figures=args.figures)
    print(format_leaderboard(entries))
    if args.json:
        print(f"json: {write_json(args.json, as_json(entries))}")
    return 0


def _realaigym_robustness(args, robots) -> int:
    from .._files import write_json
    from ..studies import realaigym
    from ..studies.executors import executor_from
    from .benchmark import machine_description
    from .realaigym import format_robustness

    started = time.perf_counter()
    with executor_from(args.workers, args.scheduler, preload=(realaigym.__name__,)) as executor:
        table = realaigym.robustness(robots, args.methods, quick=args.quick, executor=executor, out=args.journal)
    # the protocol's time target is on the whole job (runs resumed from a journal are not timed)
    wall_time = time.perf_counter() - started
    print(format_robustness(table, args.quick))
    print(f"wall time: {wall_time:.0f} s")
    if args.json:
        result = {"machine": machine_description(), "quick": args.quick, "wall_time_s": round(wall_time, 1),
                  "journal": args.journal, "robustness": table}
        print(f"json: {write_json(args.json, result)}")
    return 0


def run_bench(args) -> int:
    from .benchmark import format_table, run_benchmarks, write_json

    _check_outputs(args)
    result = run_benchmarks(quick=args.quick)
    print(format_table(result))
    if args.json:
        print(f"json: {write_json(result, args.json)}")
    return 0


def run_play(args) -> int:
    from ..simulation.trajectory import Trajectory
    from ..viz.playback import export_html, play

    _check_outputs(args)
    if args.html and args.speed != 1.0:
        raise UsageError("--speed: only for live playback (an HTML page plays in real time)")
    system = _load(args)
    trajectory = Trajectory.load(args.trajectory)
    if args.html:
        print(f"animation:       {export_html(system, trajectory, args.html, loop=args.loop)}")
        return 0
    print("underact: open the meshcat URL below in a browser (on a remote machine, forward its port, "
          "e.g. ssh -L 7000:127.0.0.1:7000 HOST); playback starts when it connects", file=sys.stderr)
    play(system, trajectory, speed=args.speed, loop=args.loop)
    return 0


def run_paper(args) -> int:
    from .paper import reproduce, summary_text

    summary = reproduce(args.out, quick=args.quick, urdf=args.urdf, fmt=args.format)
    print(summary_text(summary))
    print(f"summary:         {args.out}/summary.json")
    return 0


def _add_scale_out_arguments(parser: argparse.ArgumentParser) -> None:
    """Model, controller and executor arguments of the robustness and tune commands."""
    _add_model_arguments(parser)
    parser.add_argument("--method", choices=("collocated", "noncollocated", "energy"), default="collocated",
                        help="swing-up method (default: collocated)")
    parser.add_argument("--torque-limit", type=_positive, default=None, metavar="TAU",
                        help="saturate every active joint at TAU (N m, or N for a prismatic joint; default: "
                        "the URDF's <limit effort> when it gives one for every active joint, else none)")
    parser.add_argument("--gains", metavar="PATH", help="start from gains saved by 'underact tune'")
    parser.add_argument("--duration", type=_positive, default=20.0, help="simulated seconds per run (default: 20)")
    _add_executor_arguments(parser)


def _add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=_count, metavar="N", help="local worker processes (default: one per core)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://host:8786")


def _default(function, parameter: str):
    """``function``'s default for ``parameter``: what a study uses when the
    command line does not say (read, not copied, so it cannot go stale)."""
    return inspect.signature(function).parameters[parameter].default


def _gains(args, system) -> dict:
    from ..studies.tuning import load_gains

    return load_gains(args.gains, args.method, system) if args.gains else {}


def run_robustness(args) -> int:
    from ..studies import runs
    from ..studies.battery import battery
    from ..studies.executors import executor_from
    from ..studies.perturbations import find_effect
    from ..viz.studies import plot_battery

    for name in args.effects or ():
        try:
            find_effect(name)
        except InputError as err:
            raise UsageError(f"--effects: {err}") from None
    _check_steps(args.duration, _default(battery, "dt"), "the runs' step", "shorten the runs")
    system = _load(args)
    # the robot's name comes from the file: it names one folder here, never a path
    out = Path(args.out or f"robustness-{safe_name(system.model.name)}")
    for name in ("robustness.json", "robustness.png", "runs.jsonl"):  # each, before the runs
        output_path(out / name, (Path(name).suffix,), creates_folders=True)
    with executor_from(args.workers, args.scheduler, preload=(runs.__name__,)) as executor:
        result = battery(system, method=args.method, torque_limit=args.torque_limit, gains=_gains(args, system),
                         effects=args.effects, repeats=args.repeats, duration=args.duration,
                         executor=executor, out=out / "runs.jsonl")
    print(result.table())
    print(f"json:   {result.save(out / 'robustness.json')}")
    plot_battery(result, out / "robustness.png")
    print(f"figure: {out / 'robustness.png'}")
    return 0


def run_tune(args) -> int:
    from ..studies import runs
    from ..studies.executors import executor_from
    from ..studies.tuning import tune

    output_path(args.out, (".json",), creates_folders=True)
    _check_steps(args.duration, _default(tune, "dt"), "the runs' step", "shorten the runs")
    system = _load(args)
    with executor_from(args.workers, args.scheduler, preload=(runs.__name__,)) as executor:
        result = tune(system, method=args.method, torque_limit=args.torque_limit, gains=_gains(args, system),
                      budget=args.budget, duration=args.duration, executor=executor,
                      out=f"{args.out}.jsonl")
    print(result.table())
    print(f"gains: {result.save(args.out)}")
    if not result.success:
        print(f"underact: {args.urdf}: no gains tried swing up and balance", file=sys.stderr)
        return 3
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``underact`` command line; return its exit code.

    Parameters
    ----------
    argv
        The arguments after the program name, e.g. ``["swingup", "acrobot",
        "--gravity", "9.8"]`` (default None: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: the subcommand's (0 on success; 3 when ``swingup``
        does not end balanced, or ``tune`` finds no gains that do), 1 after an
        underact error or an unreadable or unwritable file (the message goes
        to stderr), 2 for options that cannot go together (found before any
        work), 130 when interrupted, 141 when the output's reader stops
        reading (``| head``), as for a command SIGPIPE ends.

    Raises
    ------
    SystemExit
        From argparse: code 2 for a bad command line (one line on stderr),
        0 after ``--help`` or ``--version``.
    """
    streams = [stream for stream in (sys.stdout, sys.stderr) if hasattr(stream, "reconfigure")]
    handling = [stream.errors for stream in streams]
    for stream in streams:  # a name the terminal's encoding lacks is escaped, not a crash
        stream.reconfigure(errors="backslashreplace")
    try:
        return _run(argv)
    finally:
        for stream, errors in zip(streams, handling):
            stream.reconfigure(errors=errors)


def _run(argv: Sequence[str] | None) -> int:
    """:func:`main` with the streams set up."""
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # said by the command's own parser, whose --help lists its options
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    shown_as, warnings.formatwarning = warnings.formatwarning, _warning_line
    try:
        return args.run(args)
    except UsageError as err:
        print(f"underact {args.command}: error: {err}", file=sys.stderr)
        return 2
    except UnderactError as err:
        print(f"underact: error: {err}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader stopped reading (| head): quiet, as a command killed by SIGPIPE
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit's flush cannot fail again
        return 141  # 128 + SIGPIPE (13), which Windows does not define
    except OSError as err:  # a file that cannot be read or written; the message names it
        print(f"underact: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("underact: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = shown_as


def _warning_line(message, category, filename, lineno, line=None) -> str:
    """A warning as the command's errors are said: one line on stderr, without
    the source line Python would quote (another library's names its kind)."""
    kind = "" if issubclass(category, UnderactWarning) else f"{category.__name__}: "
    return f"underact: warning: {kind}{' '.join(str(message).split())}\n"  # another library's may span lines


if __name__ == "__main__":
    sys.exit(main())
