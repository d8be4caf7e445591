"""Trajectory optimization of swing-ups: the planner's dynamics are the
URDF's, its plans are dynamically feasible under underact's own dynamics,
within the limit, passive joints unactuated, and end upright at rest."""

from __future__ import annotations

import copy
import dataclasses
import json
import re

import numpy as np
import pinocchio as pin
import pytest

import underact as ua
from support import URDF
from underact.model.chains import planar_chain
from underact.planning.symbolic import symbolic_dynamics

LIMIT = 6.0


@pytest.fixture(scope="module")
def plan(realaigym_acrobot):
    return ua.plan_swing_up(realaigym_acrobot, torque_limit=LIMIT)


def systems():
    yield ua.load(URDF / "acrobot.urdf", gravity=9.8)
    yield ua.load(URDF / "pendubot.urdf", gravity=9.8)
    yield ua.load(URDF / "gymnast.urdf")
    yield ua.load(ua.models.path("realaigym_pendubot"))
    chain = planar_chain([1.0, 0.7, 0.5, 0.9], [0.5, 0.4, 0.3, 0.6], com=[0.2, 0.25, 0.1, 0.3], passive=[0, 2],
                         damping=[0.1, 0.0, 0.05, 0.2])
    yield chain


@pytest.mark.parametrize("system", list(systems()), ids=lambda s: s.source.split("/")[-1])
def test_the_planners_dynamics_are_pinocchios(system, rng):
    dynamics = symbolic_dynamics(system)
    for _ in range(5):
        q, v, tau = rng.uniform(-3, 3, (3, system.n))
        terms = system.dynamics(q, v)
        np.testing.assert_allclose(np.array(dynamics.mass_matrix(q)), terms.M, rtol=0, atol=1e-10)
        np.testing.assert_allclose(np.array(dynamics.bias(q, v)).ravel(), terms.h + terms.phi, rtol=0, atol=1e-10)
        reference = pin.aba(system.model, system.data, system.to_pinocchio(q), v, tau - system.damping * v)
        np.testing.assert_allclose(np.array(dynamics.forward(q, v, tau)).ravel(), reference, rtol=0, atol=1e-10)


def rk4(system, q, v, tau, h):
    x = np.r_[q, v]
    n = system.n

    def f(z):
        return np.r_[z[n:], system.forward_dynamics(z[:n], z[n:], tau)]

    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_a_plan_is_feasible_within_its_limit_and_ends_upright_at_rest(realaigym_acrobot, plan):
    system = realaigym_acrobot
    assert plan.success and plan.tau.shape == (len(plan.t), system.n_active)  # no passive torque to set
    gaps = [np.max(np.abs(rk4(system, plan.q[k], plan.v[k], plan.tau[k], plan.step) - np.r_[plan.q[k + 1],
                                                                                             plan.v[k + 1]]))
            for k in range(len(plan.t) - 1)]
    assert max(gaps) < 1e-8  # each step of the plan is an RK4 step of System.forward_dynamics
    assert np.max(np.abs(plan.tau)) <= LIMIT + 1e-9
    np.testing.assert_allclose(system.wrap(plan.q[-1] - system.upright_configuration()), 0.0, atol=1e-8)
    np.testing.assert_allclose(plan.v[-1], 0.0, atol=1e-8)
    np.testing.assert_allclose(plan.tau[-1], system.dynamics(plan.q[-1], np.zeros(2)).phi2, atol=1e-8)
    np.testing.assert_allclose(plan.q[0], system.hanging_configuration(), atol=1e-12)


def test_an_open_loop_replay_drifts_off_the_unstable_upright(realaigym_acrobot, plan):
    """Reported, not asserted beyond 'it drifts': the upright is unstable."""
    system = realaigym_acrobot
    x = np.r_[plan.q[0], plan.v[0]]
    for k in range(len(plan.t) - 1):
        x = rk4(system, x[:2], x[2:], plan.tau[k], plan.step)
    end = np.max(np.abs(x - np.r_[plan.q[-1], plan.v[-1]]))
    print(f"open-loop replay ends {end:.3g} off the plan's last state")
    for _ in range(1500):  # 3 s more, holding the goal's torque
        x = rk4(system, x[:2], x[2:], plan.tau[-1], plan.step)
    assert np.max(np.abs(system.wrap(x[:2] - plan.q[-1]))) > 0.1


def test_a_saved_plan_loads_and_gives_the_same_run(realaigym_acrobot, plan, tmp_path):
    path = plan.save(tmp_path / "plan.npz")
    loaded = ua.SwingUpPlan.load(path)
    for name in ("t", "q", "v", "tau"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(plan, name))
    assert (loaded.status, loaded.iterations, loaded.joint_names) == (plan.status, plan.iterations, plan.joint_names)
    runs = [ua.simulate(realaigym_acrobot, ua.swing_up(realaigym_acrobot, method="optimized", plan=source),
                        np.zeros(2), np.zeros(2), duration=3.0, dt=plan.step) for source in (plan, path)]
    np.testing.assert_array_equal(runs[0].q, runs[1].q)


def test_a_given_plan_above_the_limit_is_refused_and_a_failed_one_warned_about(realaigym_acrobot, plan):
    """A plan saved under one limit and tracked under a tighter one would
    saturate from the start; a plan whose solve failed may not get there."""
    peak = float(plan.peak_torque[0])
    assert peak > 1.0  # premise: the tighter limit below cuts it
    with pytest.raises(ua.TorqueLimitError, match=rf"the plan needs \|tau\| up to \[{peak:.3f}\] N m, above "
                                                  r"the limit \[1\.0\]"):
        ua.swing_up(realaigym_acrobot, method="optimized", plan=plan, torque_limit=1.0)
    failed = dataclasses.replace(plan, success=False, status="Maximum_Iterations_Exceeded")
    with pytest.warns(ua.UnderactWarning, match=r"the plan's solve did not succeed \(Maximum_Iterations_Exceeded\)"):
        ua.swing_up(realaigym_acrobot, method="optimized", plan=failed, torque_limit=LIMIT)


def test_a_foreign_file_is_not_a_plan(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, t=np.zeros(3))
    with pytest.raises(ua.InputError, match="not a plan written by SwingUpPlan.save"):
        ua.SwingUpPlan.load(path)


@pytest.mark.parametrize("edit, message", [
    (lambda arrays, meta: arrays.update(t=arrays["t"] + 5.0), "times must run from 0, but they run from 5 s"),
    (lambda arrays, meta: meta.update(step=0.0), "step must be a positive number"),
    (lambda arrays, meta: meta.update(node_step=float("nan")), "node_step must be a positive number"),
    (lambda arrays, meta: meta.update(joint_names="se"), "joint_names must be a list of joint names"),
    (lambda arrays, meta: meta.update(active_joints=["wrist"]), "must be distinct and include its active joints"),
    (lambda arrays, meta: meta.update(success="false"), "success must be true or false"),
    (lambda arrays, meta: arrays.update(q=arrays["q"] + 0j), "q holds complex128 values"),
    (lambda arrays, meta: arrays.update(t=arrays["t"] * 1.5), "times must run every step"),
    (lambda arrays, meta: meta.update(step="0.002"), "step must be a number, got '0.002'"),
    (lambda arrays, meta: meta.update(iterations=float("inf")), "iterations must be a whole number >= 0, got inf"),
    (lambda arrays, meta: meta.update(iterations=3.7), "iterations must be a whole number >= 0, got 3.7"),
    (lambda arrays, meta: meta.update(status={"code": 0}), "status must be text"),
    (lambda arrays, meta: meta.update(costs={"effort": "1"}), "costs must map the cost's terms to numbers"),
    (lambda arrays, meta: meta.update(joint_names=[[[["x"]]]]), "joint_names must be a list of joint names"),
])
def test_a_file_that_does_not_describe_a_plan_is_refused(plan, tmp_path, edit, message):
    """Each an edit of a saved plan that loaded before, then did nothing or
    something else (a plan from t = 5 s tracked as if from 0)."""
    with np.load(plan.save(tmp_path / "plan.npz")) as data:
        arrays = {name: data[name] for name in ("t", "q", "v", "tau")}
        meta = json.loads(str(data["meta"]))
    edit(arrays, meta)
    np.savez(tmp_path / "edited.npz", **arrays, meta=np.array(json.dumps(meta)))
    with pytest.raises(ua.InputError, match=f"edited.npz: not a plan written by SwingUpPlan.save .*{message}"):
        ua.SwingUpPlan.load(tmp_path / "edited.npz")


def test_metadata_nested_past_pythons_stack_is_refused_by_name(plan, tmp_path):
    with np.load(plan.save(tmp_path / "plan.npz")) as data:
        arrays = {name: data[name] for name in ("t", "q", "v", "tau")}
    np.savez(tmp_path / "deep.npz", **arrays, meta=np.array("[" * 100_000))
    with pytest.raises(ua.InputError, match="deep.npz: not a plan written by SwingUpPlan.save"):
        ua.SwingUpPlan.load(tmp_path / "deep.npz")


def test_an_edited_plan_does_not_replace_a_saved_one(plan, tmp_path):
    path = plan.save(tmp_path / "plan.npz")
    before = path.read_bytes()
    edited = copy.deepcopy(plan)
    edited.tau[3, 0] = np.inf
    with pytest.raises(ua.InputError, match=re.escape("plan tau holds a non-finite value (inf at index (3, 0))")):
        edited.save(path)
    assert path.read_bytes() == before


def test_a_plan_built_in_code_is_checked_as_a_loaded_one(plan):
    fields = dict(plan.__dict__)
    for change, message in ((dict(q=plan.q.tolist()), "plan q must be a float array"),
                            (dict(tau=plan.tau + 0j), "plan tau must be a float array"),
                            (dict(step="0.1"), "plan step must be a positive number of seconds, got '0.1'"),
                            (dict(t=plan.t[:1], q=plan.q[:1], v=plan.v[:1], tau=plan.tau[:1]), "plan has 1 samples")):
        with pytest.raises(ua.InputError, match=re.escape(message)):
            ua.SwingUpPlan(**{**fields, **change})


@pytest.mark.parametrize("argument, message", [(dict(weights="x"), "weights must be a PlanWeights, got 'x'"),
                                               (dict(dynamics="x"), "dynamics must be the SymbolicDynamics"),
                                               (dict(progress="yes"), "progress must be True, False or None")])
def test_planning_arguments_of_the_wrong_kind_are_refused_by_name(realaigym_acrobot, argument, message):
    with pytest.raises(ua.InputError, match=message):
        ua.plan_swing_up(realaigym_acrobot, **argument)


def test_an_impossible_limit_is_refused_by_name(realaigym_acrobot):
    with pytest.raises(ua.TorqueLimitError, match="no swing-up in 0.3 s within"):
        ua.plan_swing_up(realaigym_acrobot, torque_limit=0.2, duration=0.3)
    pendubot = ua.load(ua.models.path("realaigym_pendubot"))
    with pytest.raises(ua.TorqueLimitError, match="holding the goal needs"):
        ua.plan_swing_up(pendubot, torque_limit=1e-3, goal=[np.pi / 2, -np.pi / 2])


def test_a_solve_that_gives_values_that_are_not_finite_is_a_failed_solve(realaigym_acrobot, monkeypatch):
    """IPOPT has not been seen to return nan, but if it did, planning reads
    it as a failed solve (no swing-up in that horizon, as the search does
    before it tries the next), not as a bad plan."""
    from underact.planning.optimizer import _Problem

    honest = _Problem._samples

    def nan_in_q(self, X, U):
        t, q, v, tau = honest(self, X, U)
        q[3, 0] = np.nan
        return t, q, v, tau

    monkeypatch.setattr(_Problem, "_samples", nan_in_q)
    with pytest.raises(ua.TorqueLimitError, match=r"no swing-up in 0.3 s within .*with values that are not finite"):
        ua.plan_swing_up(realaigym_acrobot, duration=0.3)


def test_without_a_limit_the_urdfs_effort_is_used_or_one_is_asked_for(realaigym_acrobot):
    with pytest.raises(ua.InputError, match="give torque_limit"):
        ua.plan_swing_up(ua.load(URDF / "acrobot.urdf", gravity=9.8))
    plan = ua.plan_swing_up(realaigym_acrobot, duration=2.0)  # the URDF's 6 N m
    assert np.max(np.abs(plan.tau)) <= 6.0 + 1e-9


def test_planning_shows_its_solves_on_request(realaigym_acrobot, capsys):
    ua.plan_swing_up(realaigym_acrobot, duration=2.0, progress=True)
    said = capsys.readouterr().err
    assert "planning (IPOPT)" in said and "2.00 s horizon: Solve_Succeeded" in said and "1/1" in said


def test_the_plan_does_not_depend_on_the_threads_that_evaluate_it(realaigym_acrobot):
    one, two = (ua.plan_swing_up(realaigym_acrobot, duration=2.0, threads=threads) for threads in (1, 2))
    assert one.iterations == two.iterations
    np.testing.assert_array_equal(one.tau, two.tau)
    np.testing.assert_array_equal(one.q, two.q)
    with pytest.raises(ua.InputError, match="threads"):
        ua.plan_swing_up(realaigym_acrobot, duration=2.0, threads=0)


def test_a_plan_given_for_another_model_is_warned_about(realaigym_acrobot, plan):
    """One RK4 step from each sample with its torque lands on the next sample
    for the plan's own model (to the solver's tolerance); under a gravity 20 %
    stronger it does not, and tracking that plan fights its torques."""
    import warnings

    stronger = ua.load(ua.models.path("realaigym_acrobot"), gravity=1.2 * realaigym_acrobot.gravity)
    assert plan.mismatch(realaigym_acrobot) < 1e-6
    assert plan.mismatch(stronger) > 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ua.swing_up(realaigym_acrobot, method="optimized", plan=plan, torque_limit=LIMIT)
    with pytest.warns(ua.UnderactWarning, match="the plan does not fit .*realaigym_acrobot.urdf.* plan again"):
        ua.swing_up(stronger, method="optimized", plan=plan, torque_limit=LIMIT)
