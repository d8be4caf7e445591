"""Property tests on random planar n-link chains built by underact.model.chains:
physical M, the PFL identities (13) and (33), the coupling check (30)
against a direct rank test, invariance to the passive/active numbering, and
the refusals of the non-collocated law."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import underact as ua
from support import TABLE1
from underact.model import chains as models

PROPERTY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: For properties that run the coupling check (1024 samples) on every example.
COUPLING_PROPERTY = settings(PROPERTY, max_examples=20)


def _floats(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def chain_parameters(draw, max_links: int = 8, more_passive: bool = False):
    """Physical parameters of a chain of 2..max_links links and a passive
    set: l <= m by default, l > m with ``more_passive``. Inertias are 0.1-2
    times a thin rod's."""
    n = draw(st.integers(3 if more_passive else 2, max_links))
    l = draw(st.integers(n // 2 + 1, n - 1) if more_passive else st.integers(1, n // 2))
    passive = sorted(draw(st.permutations(range(n)))[:l])

    def vector(lo, hi):
        return np.array(draw(st.lists(_floats(lo, hi), min_size=n, max_size=n)))

    masses, lengths = vector(0.2, 5.0), vector(0.2, 1.5)
    return dict(masses=masses, lengths=lengths, com=vector(0.0, 1.0) * lengths,
                inertias=vector(0.1, 2.0) * masses * lengths**2 / 12, passive=passive)


@st.composite
def states(draw, n: int):
    q = draw(st.lists(_floats(-np.pi, np.pi), min_size=n, max_size=n))
    v = draw(st.lists(_floats(-2.0, 2.0), min_size=n, max_size=n))
    return np.array(q), np.array(v)


def _sigma_min(matrix: np.ndarray) -> float:
    return float(np.linalg.svd(matrix, compute_uv=False)[-1])


# -- M, and the two partial feedback linearizations --------------------------


@PROPERTY
@given(data=st.data(), params=chain_parameters())
def test_mass_matrix_is_symmetric_positive_definite(data, params):
    system = models.planar_chain(**params)
    q, _ = data.draw(states(system.n))
    M = system.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    assert np.linalg.eigvalsh(M)[0] > 0
    np.linalg.cholesky(M)


@PROPERTY
@given(data=st.data(), params=chain_parameters())
def test_collocated_pfl_active_accelerations_equal_v2(data, params):
    """Eq. (13): under (11), q2dd = v2, checked through Pinocchio's ABA."""
    system = models.planar_chain(**params)
    q, v = data.draw(states(system.n))
    target = data.draw(st.lists(_floats(-1.0, 1.0), min_size=system.n_active, max_size=system.n_active))
    controller = ua.CollocatedPFL(system, ua.ConstantReference(target), kp=30.0, kd=8.0)
    qdd = system.forward_dynamics(q, v, controller(0.0, q, v))
    v2 = controller.last_v2
    np.testing.assert_allclose(qdd[system.active_index], v2, rtol=0,
                               atol=1e-8 * max(1.0, np.abs(qdd).max()))


@PROPERTY
@given(data=st.data(), params=chain_parameters(), posture=st.booleans())
def test_noncollocated_pfl_passive_accelerations_equal_v1(data, params, posture):
    """Eq. (33): under (35), q1dd = v1 wherever rank M12 = l, with or
    without the null-space posture term."""
    system = models.planar_chain(**params)
    q, v = data.draw(states(system.n))
    M = system.mass_matrix(q)
    assume(_sigma_min(M[np.ix_(system.passive_index, system.active_index)]) > 1e-2 * np.abs(M).max())
    target = data.draw(st.lists(_floats(-np.pi, np.pi), min_size=system.n_passive, max_size=system.n_passive))
    controller = ua.NonCollocatedPFL(
        system, ua.ConstantReference(target), kp=20.0, kd=6.0, check_coupling=False,
        posture=np.full(system.n_active, 0.2) if posture else None)
    qdd = system.forward_dynamics(q, v, controller(0.0, q, v))
    np.testing.assert_allclose(qdd[system.passive_index], controller.last_v1, rtol=0,
                               atol=1e-8 * max(1.0, np.abs(qdd).max()))


# -- strong inertial coupling (30) -----------------------------------------


@COUPLING_PROPERTY
@given(params=chain_parameters(max_links=6), seed=st.integers(0, 2**32 - 1))
def test_coupling_report_agrees_with_a_direct_rank_test(params, seed):
    system = models.planar_chain(**params)
    report = ua.inertial_coupling(system)
    l = system.n_passive
    # At the configuration it reports: the same sigma_min and verdict from
    # the SVD of the M12 block that system.dynamics partitions.
    M12 = system.dynamics(report.worst_configuration, np.zeros(system.n)).M12
    assert _sigma_min(M12) == pytest.approx(report.min_singular_value, rel=1e-9, abs=1e-15)
    assert (np.linalg.matrix_rank(M12, tol=report.tolerance) == l) == report.holds
    # By sampling: a rank loss found by sampling is never missed, and where
    # coupling holds no sampled configuration is worse than the reported one.
    rng = np.random.default_rng(seed)
    sampled = min(_sigma_min(system.dynamics(q, np.zeros(system.n)).M12)
                  for q in rng.uniform(-np.pi, np.pi, (200, system.n)))
    if sampled < report.tolerance:
        assert not report.holds
    if report.holds:
        assert report.min_singular_value <= sampled * (1 + 1e-6)


@PROPERTY
@given(m2=_floats(0.2, 5.0), l1=_floats(0.2, 1.5), lc2_fraction=_floats(0.05, 1.0),
       I2=_floats(0.005, 2.0))
def test_two_link_coupling_matches_the_papers_condition(m2, l1, lc2_fraction, I2):
    """Section 3.3: the Acrobot is strongly inertially coupled iff
    I2 > m2 lc2 (l1 - lc2), since min over q2 of m12 = I2 + m2 lc2^2 - m2 l1 lc2."""
    lc2 = lc2_fraction * l1
    margin = I2 + m2 * lc2**2 - m2 * l1 * lc2
    system = models.acrobot(m1=1.0, m2=m2, l1=l1, l2=l1, lc1=0.5 * l1, lc2=lc2, I1=0.1, I2=I2)
    report = ua.inertial_coupling(system)
    assume(abs(margin) > 10 * report.tolerance)
    assert report.holds == (I2 > m2 * lc2 * (l1 - lc2))
    if report.holds:
        # to the accuracy of the local minimizer around q2 = pi (~3e-3 rad)
        assert report.min_singular_value == pytest.approx(margin, rel=1e-9, abs=1e-5 * m2 * l1 * lc2)


@PROPERTY
@given(params=chain_parameters(more_passive=True))
def test_noncollocated_pfl_refuses_more_passive_than_active_joints(params):
    system = models.planar_chain(**params)
    with pytest.raises(ua.CouplingError, match=r"needs l <= m") as error:
        ua.NonCollocatedPFL(system)
    assert f"l = {system.n_passive} passive" in str(error.value)
    assert f"m = {system.n_active} active" in str(error.value)
    report = ua.inertial_coupling(system)
    assert not report.holds and "exceed" in report.reason


@COUPLING_PROPERTY
@given(params=chain_parameters(max_links=4))
def test_noncollocated_pfl_refuses_chains_without_strong_coupling(params):
    system = models.planar_chain(**params)
    if ua.inertial_coupling(system).holds:
        ua.NonCollocatedPFL(system)
    else:
        with pytest.raises(ua.CouplingError, match=r"strong inertial coupling \(30\).*loses rank"):
            ua.NonCollocatedPFL(system)


def test_weakly_coupled_acrobot_is_refused_with_the_reason():
    weak = models.acrobot(I2=0.1)  # I2 < m2 lc2 (l1 - lc2) = 0.25: m12 vanishes at cos q2 = -0.7
    with pytest.raises(ua.CouplingError, match="M12 loses rank"):
        ua.NonCollocatedPFL(weak)


# -- numbering -------------------------------------------------------------


@PROPERTY
@given(data=st.data(), params=chain_parameters())
def test_dynamics_do_not_depend_on_the_partition(data, params):
    """One chain, two passive sets: the same M, h, phi, and each partition's
    blocks are the index-selected blocks of the other's full matrices."""
    first = models.planar_chain(**params)
    n = first.n
    other = sorted(data.draw(st.permutations(range(n)))[: data.draw(st.integers(1, n // 2))])
    second = models.planar_chain(**{**params, "passive": other})
    q, v = data.draw(states(n))
    a, b = first.dynamics(q, v), second.dynamics(q, v)
    for name in ("M", "h", "phi"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    p, s = second.passive_index, second.active_index
    np.testing.assert_array_equal(b.M11, a.M[np.ix_(p, p)])
    np.testing.assert_array_equal(b.M12, a.M[np.ix_(p, s)])
    np.testing.assert_array_equal(b.M21, a.M[np.ix_(s, p)])
    np.testing.assert_array_equal(b.M22, a.M[np.ix_(s, s)])
    np.testing.assert_array_equal(b.h1, a.h[p])
    np.testing.assert_array_equal(b.phi2, a.phi[s])
    np.testing.assert_allclose(first.forward_dynamics(q, v, np.zeros(first.n_active)),
                               second.forward_dynamics(q, v, np.zeros(second.n_active)), rtol=1e-12, atol=1e-12)


# -- the models themselves ---------------------------------------------------


def test_acrobot_model_is_table_1(acrobot, rng):
    built = models.acrobot(gravity=TABLE1["g"])
    assert built.passive_joints == ("shoulder",) and built.active_joints == ("elbow",)
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        a, b = acrobot.dynamics(q, v), built.dynamics(q, v)
        for name in ("M", "h", "phi"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-14, atol=1e-14)


def test_pendubot_is_the_acrobot_with_the_other_joint_passive(pendubot, rng):
    built = models.acrobot(passive=1)
    assert built.passive_joints == ("elbow",) and built.active_joints == ("shoulder",)
    for _ in range(5):  # the same dynamics as the bundled urdf/pendubot.urdf, partitioned the other way
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        a, b = pendubot.dynamics(q, v), built.dynamics(q, v)
        for name in ("M", "h", "phi", "M11", "M12", "M22", "h1", "phi2"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(b.M11, [[b.M[1, 1]]], rtol=1e-15)


def test_urdf_text_marks_the_active_joints_with_transmissions(tmp_path, rng):
    params = dict(masses=[1.0, 2.0, 0.5, 1.5], lengths=[0.5, 0.4, 0.3, 0.6], passive=[1, 3],
                  damping=[0.0, 0.1, 0.2, 0.3], joint_names=["a", "b", "c", "d"], name="four")
    path = tmp_path / "four.urdf"
    path.write_text(models.planar_chain_urdf(**params))
    loaded, built = ua.load(path), models.planar_chain(**params)
    assert loaded.passive_joints == built.passive_joints == ("b", "d")
    assert loaded.active_joints == built.active_joints == ("a", "c")
    np.testing.assert_array_equal(loaded.damping, [0.0, 0.1, 0.2, 0.3])
    q, v = rng.uniform(-np.pi, np.pi, 4), rng.uniform(-2, 2, 4)
    np.testing.assert_array_equal(loaded.dynamics(q, v).h, built.dynamics(q, v).h)
    # q = 0 lies along +x, q1 = -pi/2 hangs: the lowest potential energy.
    np.testing.assert_allclose(built.hanging_configuration(), [-np.pi / 2, 0, 0, 0], atol=1e-8)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(lengths=[1.0, 1.0]), "lengths has 2 entries but masses has 3"),
        (dict(masses=[1.0, 0.0, 1.0]), r"masses must be positive.*links \[1\]"),
        (dict(masses=[1.0]), "at least 2 links"),
        (dict(lengths=[1.0, -1.0, 1.0]), "lengths must be positive"),
        (dict(inertias=[0.1, 0.1, 0.0]), "inertias must be positive"),
        (dict(com=[0.5, np.nan, 0.5]), "com = .* is not finite"),
        (dict(passive=[3]), "passive index 3 is not a joint of this 3-link chain"),
        (dict(passive=[0, 0]), "passive lists a joint twice"),
        (dict(passive=[0, 1, 2]), "needs an active joint"),
        (dict(passive=[]), "needs a passive joint"),
        (dict(passive=[0.5]), "joint indices"),
        (dict(damping=[-0.1, 0.0, 0.0]), "damping must be non-negative"),
        (dict(damping=[0.1, 0.1]), "damping has 2 entries"),
        (dict(joint_names=["a", "b"]), "joint_names has 2 names"),
        (dict(joint_names=["a", "a", "b"]), "must be distinct"),
    ],
)
def test_invalid_chains_are_refused_with_the_reason(change, message):
    params = {**dict(masses=[1.0, 1.0, 1.0], lengths=[1.0, 1.0, 1.0], passive=[0]), **change}
    with pytest.raises(ua.InputError, match=message):
        models.planar_chain(**params)


def test_names_with_xml_characters_are_names_not_markup():
    """A quote, an ampersand or a bracket in a name stays in the name: the
    second joint below would otherwise turn floating."""
    system = models.planar_chain([1.0, 1.0], [1.0, 1.0], joint_names=["a<b", 'c" type="floating'], name='R&D "x"')
    assert system.joint_names == ("a<b", 'c" type="floating')
    assert [joint.kind for joint in system.joints] == ["continuous", "continuous"]
    assert system.model.name == 'R&D "x"'
    with pytest.raises(ua.InputError, match="a joint name must be a non-empty string, got 3"):
        models.planar_chain([1.0, 1.0], [1.0, 1.0], joint_names=["a", 3])
