"""Zero dynamics (27) and (50) against the paper's closed forms (54), (57)
and its claims about Figures 5, 6 and 8; the `underact paper` reproduction."""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest

import underact as ua
from support import TABLE1
from underact.analysis import (
    CollocatedZeroDynamics,
    NonCollocatedZeroDynamics,
    classify,
    find_equilibria,
    integrate,
    phase_portrait,
)
from underact.apps.cli import main
from underact.exceptions import CouplingError, InputError

P = TABLE1
FIGURES = ("fig4", "fig5", "fig6", "fig7", "fig8", "fig9")


# -- closed forms from the paper's eqs. (51)-(52), Table 1 ----------------


def m11(q2):
    return (P["m1"] * P["lc1"] ** 2 + P["m2"] * (P["l1"] ** 2 + P["lc2"] ** 2 + 2 * P["l1"] * P["lc2"] * np.cos(q2))
            + P["I1"] + P["I2"])


def m12(q2):
    return P["m2"] * (P["lc2"] ** 2 + P["l1"] * P["lc2"] * np.cos(q2)) + P["I2"]


def h1(q2, q1dot, q2dot):
    return -P["m2"] * P["l1"] * P["lc2"] * np.sin(q2) * (q2dot**2 + 2 * q2dot * q1dot)


def phi1(q1, q2):
    return ((P["m1"] * P["lc1"] + P["m2"] * P["l1"]) * P["g"] * np.cos(q1)
            + P["m2"] * P["lc2"] * P["g"] * np.cos(q1 + q2))


def elbow_acceleration_57(q2, q2dot):
    """Eq. (57) solved for q2ddot; the same as (51) at q1 = pi/2, q1dot = q1ddot = 0."""
    b = P["m2"] * P["l1"] * P["lc2"]
    return (b * np.sin(q2) * q2dot**2 + P["m2"] * P["lc2"] * P["g"] * np.sin(q2)) / m12(q2)


def jerk_54(q1, q1dot, q1ddot, alpha):
    """Eq. (54) solved for the jerk, with the factor c = 2 alpha / pi of (53)
    that the printed (54) leaves out."""
    c = 2 * alpha / np.pi
    s = 1 / (1 + q1dot**2)
    q2d, q2d_dot = c * np.arctan(q1dot), c * s * q1ddot
    rest = (m11(q2d) * q1ddot - 2 * c * m12(q2d) * q1dot * s**2 * q1ddot**2
            + h1(q2d, q1dot, q2d_dot) + phi1(q1, q2d))
    return -rest / (m12(q2d) * c * s)


@pytest.fixture(scope="module")
def upright_zd(acrobot):
    return NonCollocatedZeroDynamics(acrobot, ua.ConstantReference(np.pi / 2))


@pytest.fixture(scope="module")
def arctan_zd(acrobot):
    return CollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=1.0))


# -- the vector fields -----------------------------------------------------


def test_noncollocated_zero_dynamics_equal_57(upright_zd, rng):
    assert upright_zd.state_names == ("elbow", "elbow_dot")
    for x in rng.uniform([-2 * np.pi, -8.0], [2 * np.pi, 8.0], size=(50, 2)):
        expected = [x[1], elbow_acceleration_57(*x)]
        np.testing.assert_allclose(upright_zd(0.0, x), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0])
def test_collocated_arctan_zero_dynamics_equal_54(acrobot, rng, alpha):
    zd = CollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=alpha))
    assert zd.state_names == ("shoulder", "shoulder_dot", "shoulder_ddot")
    for x in rng.uniform([-np.pi, -5.0, -10.0], [np.pi, 5.0, 10.0], size=(30, 3)):
        expected = [x[1], x[2], jerk_54(*x, alpha)]
        np.testing.assert_allclose(zd(0.0, x), expected, rtol=1e-10, atol=1e-9)


def test_an_escaping_state_stops_with_an_error_that_names_the_escape(arctan_zd):
    """Backward from Fig. 5's start the arctan zero dynamics escape in finite
    time (q1dot grows until the reference's gain on it vanishes): an error
    naming where, not numpy's "Singular matrix"."""
    with pytest.raises(ua.SimulationError, match=r"are not defined near t = -0\.5\d* s, .* the state escapes there; "
                                                 r"pass bound= to stop"):
        integrate(arctan_zd, [-1.35, 0.0, 0.0], -2.0)
    stopped = integrate(arctan_zd, [-1.35, 0.0, 0.0], -2.0, bound=50.0)  # what the message offers
    assert stopped.t[-1] > -0.6 and np.max(np.abs(stopped.x[-1, 1:])) == pytest.approx(50.0, rel=1e-6)


def test_collocated_set_point_is_the_locked_pendulum(acrobot, rng):
    """q2d = 0 held exactly: link 1 swings as one rigid body, m11(0) q1dd + phi1 = 0."""
    zd = CollocatedZeroDynamics(acrobot, ua.ConstantReference(0.0))
    assert zd.dimension == 2
    for x in rng.uniform([-np.pi, -5.0], [np.pi, 5.0], size=(20, 2)):
        np.testing.assert_allclose(zd(0.0, x), [x[1], -phi1(x[0], 0.0) / m11(0.0)], atol=1e-9)


class _Opaque(ua.Reference):
    """The arctan law behind an interface underact knows nothing about, so
    its derivatives come from finite differences."""

    has_derivatives = False

    def __init__(self, inner):
        self.inner, self.size = inner, inner.size

    def __call__(self, t, q, v):
        return self.inner(t, q, v)


def test_finite_difference_derivatives_match_the_analytic_arctan(acrobot, arctan_zd, rng):
    fd = CollocatedZeroDynamics(acrobot, _Opaque(arctan_zd.reference))
    for x in rng.uniform([-np.pi, -5.0, -10.0], [np.pi, 5.0, 10.0], size=(20, 3)):
        np.testing.assert_allclose(fd(0.0, x), arctan_zd(0.0, x), rtol=1e-5, atol=1e-5)


def test_robot_state_round_trip(arctan_zd):
    x = np.array([-1.2, 0.7, -2.5])
    q, v = arctan_zd.robot_state(0.0, x)
    np.testing.assert_allclose(q[1], 2 / np.pi * np.arctan(0.7))
    np.testing.assert_allclose(arctan_zd.from_robot_state(0.0, q, v), x, atol=1e-12)
    # at rest on the manifold the shoulder starts with no acceleration
    np.testing.assert_allclose(arctan_zd.from_robot_state(0.0, [-1.35, 0.0], [0.0, 0.0]), [-1.35, 0, 0])


# -- equilibria ------------------------------------------------------------


def test_equilibria_of_57_are_a_saddle_and_a_center(upright_zd):
    saddle, center = find_equilibria(upright_zd)
    g_term = P["m2"] * P["lc2"] * P["g"]
    np.testing.assert_allclose(saddle.state, [0.0, 0.0], atol=1e-9)
    assert saddle.kind == "saddle" and saddle.hyperbolic and not saddle.inconclusive
    rate = np.sqrt(g_term / m12(0.0))
    np.testing.assert_allclose(saddle.eigenvalues, [-rate, rate], atol=1e-6)

    np.testing.assert_allclose(center.state, [np.pi, 0.0], atol=1e-9)
    assert center.kind == "center" and center.inconclusive and not center.hyperbolic
    assert "linearization inconclusive" in center.label
    frequency = np.sqrt(g_term / m12(np.pi))
    np.testing.assert_allclose(center.eigenvalues.real, 0.0, atol=1e-6)
    np.testing.assert_allclose(sorted(center.eigenvalues.imag), [-frequency, frequency], rtol=1e-6)


def test_57_conserves_its_first_integral(upright_zd):
    """(57) is d/dt(m12 q2dot) = m2 lc2 g sin q2, so
    H = (m12 q2dot)^2 / 2 + m2 lc2 g (a cos q2 + b cos^2 q2 / 2) is constant:
    the center is a true center and the separatrices are homoclinic."""
    a = P["m2"] * P["lc2"] ** 2 + P["I2"]
    b = P["m2"] * P["l1"] * P["lc2"]

    def H(x):
        q2, w = x[:, 0], x[:, 1]
        return 0.5 * (m12(q2) * w) ** 2 + P["m2"] * P["lc2"] * P["g"] * (a * np.cos(q2) + 0.5 * b * np.cos(q2) ** 2)

    portrait = phase_portrait(upright_zd, [(2.5, 0.0), (0.5, 3.0)], 3.0)
    assert {c.kind for c in portrait.separatrices} == {"stable manifold", "unstable manifold"}
    assert repr(portrait) == (f"PhasePortrait(4 trajectories, {len(portrait.separatrices)} separatrices, "
                              "2 equilibria (saddle, center))")  # one line, not every sample
    assert repr(portrait.trajectories[0]) == ("ZeroDynamicsResponse(trajectory, 400 samples, t = 0..3 s, "
                                              "state=['elbow', 'elbow_dot'])")
    for curve in [*portrait.trajectories, *portrait.separatrices]:
        energy = H(curve.x)
        assert np.ptp(energy) < 1e-6 * max(1.0, np.abs(energy).max())


def test_a_continuum_of_equilibria_is_named_not_sampled_as_isolated_points(gymnast):
    """The gymnast's hands held at q1 = pi/2 by two active joints: one
    equation (the hands' gravity torque) in two positions, so the equilibria
    form a curve. Each point found must say so, not be a saddle or a center
    decided by round-off eigenvalues, and each must be an equilibrium."""
    zd = NonCollocatedZeroDynamics(gymnast, ua.ConstantReference([np.pi / 2]))
    with pytest.warns(ua.UnderactWarning, match="the equilibria are not isolated"):
        equilibria = find_equilibria(zd, starts=4)
    assert len(equilibria) > 2 and {(e.kind, e.stability, e.isolated) for e in equilibria} == {
        ("non-isolated", "inconclusive", False)}
    for e in equilibria:
        np.testing.assert_allclose(zd(0.0, e.state), 0.0, atol=1e-8)


def test_isolated_equilibria_are_not_flagged(upright_zd):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ua.UnderactWarning)
        assert all(e.isolated for e in find_equilibria(upright_zd))


def test_hanging_equilibrium_of_54_is_unstable(arctan_zd):
    """Figure 5: 'the equilibrium q1 = -pi/2 is unstable'."""
    equilibria = find_equilibria(arctan_zd)
    positions = sorted(round(float(eq.state[0]), 6) for eq in equilibria)
    assert positions == [round(-np.pi / 2, 6), round(np.pi / 2, 6)]
    hanging = next(eq for eq in equilibria if np.isclose(eq.state[0], -np.pi / 2))
    assert hanging.stability == "unstable" and np.max(hanging.eigenvalues.real) > 0
    # and the response from q1(0) = -1.35 swings ever wider
    response = integrate(arctan_zd, [-1.35, 0.0, 0.0], 10.0, samples=1001)
    swing = np.abs(response.x[:, 0] + np.pi / 2)
    assert swing[700:].max() > 2 * swing[:300].max()


@pytest.mark.parametrize("eigenvalues, kind, stability", [
    ([-1.0, -2.0], "stable node", "asymptotically stable"),
    ([-1 + 2j, -1 - 2j], "stable focus", "asymptotically stable"),
    ([1.0, 3.0], "unstable node", "unstable"),
    ([-1.0, 2.0], "saddle", "unstable"),
    ([-3.0, 0.2 + 1j, 0.2 - 1j], "saddle-focus", "unstable"),
    ([2j, -2j], "center", "inconclusive"),
    ([0.0, -1.0], "non-hyperbolic", "inconclusive"),
    ([0.0, 1.0], "non-hyperbolic saddle", "unstable"),
])
def test_classify(eigenvalues, kind, stability):
    assert classify(eigenvalues)[:2] == (kind, stability)


# -- the paper's claim below Figure 6 --------------------------------------


def test_realizable_loop_approaches_the_ideal_zero_dynamics_as_gains_grow(acrobot, arctan_zd):
    q0, v0 = np.array([-1.1, 0.0]), np.zeros(2)
    ideal = integrate(arctan_zd, arctan_zd.from_robot_state(0.0, q0, v0), 5.0, samples=5001)
    errors = []
    for omega in (5.0, 10.0, 20.0, 40.0):
        controller = ua.CollocatedPFL(acrobot, arctan_zd.reference, kp=omega**2, kd=1.4 * omega,
                                      outer_loop="realizable")
        trajectory = ua.simulate(acrobot, controller, q0, v0, duration=5.0, dt=1e-3)
        errors.append(np.max(np.abs(trajectory.q[:, 0] - ideal.x[:, 0])))
    assert np.all(np.diff(errors) < 0), errors
    assert errors[-1] < 0.25 * errors[0]


# -- bad input -------------------------------------------------------------


def test_reference_of_the_wrong_size(acrobot):
    with pytest.raises(InputError, match="2 outputs"):
        CollocatedZeroDynamics(acrobot, ua.ConstantReference([0.0, 0.0]))
    with pytest.raises(InputError, match="2 outputs"):
        NonCollocatedZeroDynamics(acrobot, ua.ConstantReference([1.0, 1.0]))

    class Lying(_Opaque):  # declares one output, returns two
        def __call__(self, t, q, v):
            return np.zeros(2), np.zeros(2), np.zeros(2)

    with pytest.raises(InputError, match=r"returned shape \(2,\)"):
        CollocatedZeroDynamics(acrobot, Lying(ua.ConstantReference(0.0)))


def test_references_the_zero_dynamics_cannot_use(acrobot):
    energy = ua.EnergyShapingReference(acrobot, alpha=1.0, goal=acrobot.upright_configuration())
    with pytest.raises(InputError, match="t, q1 and q1dot"):
        CollocatedZeroDynamics(acrobot, energy)  # reads the elbow's state, which is q2d itself
    with pytest.raises(InputError, match="is made for the active joints, but this law takes one for the passive"):
        NonCollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=1.0))  # (53) is a law for q2


def test_state_of_the_wrong_size(upright_zd):
    with pytest.raises(InputError, match=r"expected \(2,\)"):
        upright_zd(0.0, [0.0, 0.0, 0.0])


def test_noncollocated_needs_strong_inertial_coupling(weak_acrobot):
    with pytest.raises(CouplingError, match="strong inertial coupling"):
        NonCollocatedZeroDynamics(weak_acrobot)


# -- the reproduction ------------------------------------------------------


def test_paper_command_writes_every_figure(tmp_path, capsys):
    from matplotlib.image import imread

    assert main(["paper", "--out", str(tmp_path), "--quick"]) == 0
    out = capsys.readouterr().out
    assert "fig8" in out and "center" in out
    for name in FIGURES:
        path = tmp_path / f"{name}.png"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert path.stat().st_size > 20_000, name
        pixels = imread(path)
        assert pixels.shape[0] > 300 and pixels.shape[1] > 300, name
        assert len(np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)) > 10, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["figures"]) == set(FIGURES)
    kinds = [e["kind"] for e in summary["figures"]["fig8"]["equilibria"]]
    assert kinds == ["saddle", "center"]
    assert summary["figures"]["fig5"]["hanging_equilibrium_unstable"]
    assert summary["figures"]["fig6"]["error_decreases_with_gain"]
    for name in ("fig7", "fig9"):
        assert {"switch_time_s", "swing_up_time_s", "peak_torque_Nm", "controller"} <= set(summary["figures"][name])
    assert "alpha" in summary["settings"] and "our choices" in summary["settings_note"]


@pytest.mark.parametrize("call, message", [
    (lambda zd: integrate(zd, [0.1, 0.0], np.nan), "t_final must be finite"),
    (lambda zd: integrate(zd, [0.1, 0.0], np.inf), "t_final must be finite"),
    (lambda zd: integrate(zd, [0.1, np.nan], 1.0), r"x0 = \['shoulder', 'shoulder_dot'\] must be finite"),
    (lambda zd: integrate(zd, [0.1], 1.0), r"x0 = .* has shape \(1,\), expected \(2,\)"),
    (lambda zd: integrate(zd, [0.1, 0.0], 1.0, samples=0), "samples must be a positive integer"),
    (lambda zd: find_equilibria(zd, starts=2.5), "starts must be a positive integer"),
    (lambda zd: phase_portrait(zd, [[0.1, 0.0]], duration=0.0), "duration must be positive"),
    (lambda zd: zd.robot_state(0.0, [0.1]), r"zero-dynamics state has shape \(1,\), expected \(2,\)"),
    (lambda zd: classify([]), "non-empty list of finite numbers"),
])
def test_zero_dynamics_arguments_are_checked(acrobot, call, message):
    """A NaN or infinite end time used to hang the solver."""
    with pytest.raises(InputError, match=message):
        call(ua.CollocatedZeroDynamics(acrobot, ua.ConstantReference([0.0])))


def test_paper_command_refuses_before_writing_anything(tmp_path, capsys):
    """A Pendubot's non-collocated figures cannot be made, nor figures of an
    unknown format: refused before the first figure, so a folder of an
    earlier run is not left half replaced."""
    from underact.apps.paper import reproduce

    out = tmp_path / "figures"
    assert main(["paper", "--out", str(out), "--quick", "--urdf", "pendubot"]) == 1
    said = capsys.readouterr().err
    assert re.search(r"pendubot.urdf: the paper's Section 3 is about the Acrobot, .* passive \['elbow'\]", said)
    assert not out.exists()
    with pytest.raises(ua.InputError, match="use .png, .svg or .pdf"):
        reproduce(out, quick=True, fmt="jpg")
    assert not out.exists()
    (out / "fig6.png").mkdir(parents=True)  # a file of the set that cannot be written
    with pytest.raises(ua.InputError, match="fig6.png: it is a folder"):
        reproduce(out, quick=True, settings=None)
    assert [p.name for p in out.iterdir()] == ["fig6.png"]
