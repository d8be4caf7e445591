"""Where the time goes: ``python benchmarks/breakdown.py [--quick]``.

The benchmark (``underact bench``) times whole calls; this script times the
pieces of three rows of the README's Performance table, each piece alone
and the same way (median per call after a warm-up), so the bounds the
README states can be rerun:

1. an Acrobot ``CollocatedPFL`` call with the arctan reference (53);
2. one 1 ms step of the single-trajectory swing-up (``swing_up``'s
   Supervisor) in the Python loop (``method="python"``; the compiled loop
   runs the whole simulation in one call);
3. one 1 ms step of 1,000 batched swing-ups in the Python loop.

The pieces of a row need not add up to the whole: the rest ("Python frames
and bookkeeping") is the whole minus the pieces, and it is where no
Pinocchio or compiled code runs. It times private pieces of underact on
purpose: a profile at this grain (0.1-1 us) is what cProfile and the
sampling profilers blur. No test asserts any of these times.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

from underact import ArctanReference, CollocatedPFL, load, models, swing_up
from underact._kernels.integrators import rk4_combine, rk4_stage
from underact.apps.benchmark import machine_description, median_call_time
from underact.model.batch import BatchDynamics
from underact.model.integration import RK4Stepper, rk4_step
from underact.simulation.batch import control_batch, rk4_batch_step

ACROBOT = models.path("acrobot")


def _table(title: str, whole: tuple[str, float], pieces: list[tuple[str, float]], unit: str) -> str:
    label, total = whole
    rest = total - sum(value for _, value in pieces)
    lines = [title, f"  {label:<52s} {total:9.3f} {unit}"]
    lines += [f"    {name:<50s} {value:9.3f} {unit}" for name, value in pieces]
    lines.append(f"    {'Python frames and bookkeeping (the rest)':<50s} {rest:9.3f} {unit}")
    return "\n".join(lines)


def controller_call(calls: int) -> str:
    """An Acrobot CollocatedPFL call, piece by piece (us)."""
    system = load(ACROBOT, gravity=9.8)
    controller = CollocatedPFL(system, ArctanReference(system, alpha=1.0), kp=50.0, kd=10.0)
    q, v = np.array([-1.2, 0.3]), np.array([0.5, -0.2])
    qp = system.to_pinocchio(q).copy()
    M = pin.crba(system.model, system.data, qp).copy()
    b = system.bias(qp, v).copy()

    def us(call):
        return median_call_time(call, calls) * 1e6

    whole = us(lambda: controller(0.0, q, v))
    pieces = [
        ("input check (the call minus its unchecked part)", whole - us(lambda: controller._control(0.0, q, v))),
        ("cos/sin of the configuration (to_pinocchio)", us(lambda: system.to_pinocchio(q))),
        ("pin.crba", us(lambda: pin.crba(system.model, system.data, qp))),
        ("pin.nonLinearEffects (System.bias)", us(lambda: system.bias(qp, v))),
        ("of which the arctan reference (53), its kernel included",
         us(lambda: controller.reference.evaluate(0.0, q, v, M))),
        ("law: the reference and the compiled law (11)", us(lambda: controller.law(0.0, q, v, M, b))),
    ]
    return _table("Acrobot CollocatedPFL call (target 3 us)", ("controller(t, q, v)", whole), pieces, "us")


def swing_up_step(calls: int) -> str:
    """One 1 ms step of the single-trajectory swing-up, piece by piece (us)."""
    from underact import simulate

    system = load(ACROBOT, gravity=9.8)
    controller = swing_up(system)
    duration = 1.0 if calls < 1000 else 10.0
    q0 = system.hanging_configuration() + 0.05
    trajectory = simulate(system, controller, q0, np.zeros(2), duration=duration, dt=1e-3, method="python")
    # a swing-up state half way, where the energy-shaping reference runs
    k = len(trajectory.t) // 2
    q, v, tau = trajectory.q[k].copy(), trajectory.v[k].copy(), trajectory.tau[k].copy()
    qp = system.to_pinocchio(q).copy()
    stages = tuple(np.empty(system.n) for _ in range(6))
    out = tuple(np.empty(system.n) for _ in range(2))
    controller.reset()

    def us(call):
        return median_call_time(call, calls) * 1e6

    wall = median_call_time(lambda: simulate(system, controller, q0, np.zeros(2), duration=duration, dt=1e-3,
                                             method="python"), calls=1, repeats=3)
    whole = wall / round(duration / 1e-3) * 1e6
    stepper = RK4Stepper(system)
    pieces = [
        ("controller call (Supervisor, energy-shaping swing-up)", us(lambda: controller(0.0, q, v))),
        ("the RK4 step, one compiled call (RK4Stepper)", us(lambda: stepper.step(q, v, tau, 1e-3))),
    ]
    # what a plant without compiled dynamics steps with, from Python on Pinocchio
    aba = 4 * us(lambda: system.accelerations(qp, v, tau)) + 4 * us(lambda: system.to_pinocchio(q))
    kernels = (3 * us(lambda: rk4_stage(q, v, v, v, 5e-4, *out))
               + us(lambda: rk4_combine(q, v, v, v, v, v, v, v, v, 1e-3, *out)))
    rk4 = us(lambda: rk4_step(system, q, v, tau, 1e-3, stages))
    title = (f"Single swing-up, per 1 ms step of the Python loop over {duration:g} s (10 us a step for 0.1 s; "
             f"a plant without compiled dynamics steps from Python in {rk4:.2f} us, of which 4 x pin.aba with "
             f"their cos/sin {aba:.2f} us and the stage kernels {kernels:.2f} us)")
    return _table(title, ("simulate(...) wall time / steps", whole), pieces, "us")


def batched_step(runs: int, calls: int) -> str:
    """One 1 ms step of ``runs`` batched swing-ups in the Python loop, piece by piece (ms)."""
    system = load(ACROBOT, gravity=9.8)
    controller = swing_up(system)
    dynamics = BatchDynamics(system)
    rng = np.random.default_rng(3)
    Q = system.hanging_configuration() + rng.uniform(-1.0, 1.0, (runs, system.n))
    V = rng.uniform(-2.0, 2.0, (runs, system.n))
    tau = rng.uniform(-1.0, 1.0, (runs, system.n_active))
    Qp = dynamics.configurations(Q)
    balancing = np.zeros(runs, dtype=bool)
    model, data = system.model, system.data

    def ms(call):
        return median_call_time(call, calls) * 1e3

    def step():
        rk4_batch_step(dynamics, Q, V, control_batch(controller, 0.0, Q, V, dynamics, balancing), 1e-3)

    pieces = [
        ("4 batched pin.abaInParallel (the RK4 stages)", 4 * ms(lambda: dynamics.accelerations(Q, V, tau))),
        ("6 batched pin.rneaInParallel (M, b; centred M and gravity)", 6 * ms(lambda: dynamics.bias(Q, V, Qp))),
        ("potential energy, one pin call per state", ms(lambda: [pin.computePotentialEnergy(model, data, x)
                                                                 for x in Qp])),
        ("cos/sin of the configurations (6 stacks)", 6 * ms(lambda: dynamics.configurations(Q))),
    ]
    return _table(f"Batched swing-up, per 1 ms step of {runs} Acrobots (Drake, one by one: 1.6 ms)",
                  ("control_batch + RK4 step", ms(step)), pieces, "ms")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few calls and small batches (seconds; a smoke test)")
    args = parser.parse_args(argv)
    calls, runs = (30, 11) if args.quick else (3000, 1000)
    machine = machine_description()
    print(f"machine: {machine['cpu']}, {machine['cores']} cores, pin {machine['pinocchio']}, {machine['date']}")
    for section in (controller_call(calls), swing_up_step(calls), batched_step(runs, max(3, calls // 30))):
        print(section, end="\n\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
