"""ZOH discretization, the Padé delay and the structural tests against SciPy / python-control."""

from __future__ import annotations

import control
import numpy as np
import scipy.signal

from uavtrack.linalg import (
    is_reachable,
    is_schur_stable,
    is_stabilizable,
    pade2_matrices,
    pbh_uncontrollable_modes,
    pbh_unobservable_modes,
    reachability_matrix,
    zoh,
)


def test_zoh_matches_scipy(rng):
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 3))
    Ad, Bd = zoh(A, B, 0.05)
    Ad_ref, Bd_ref, *_ = scipy.signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 3))), 0.05, method="zoh")
    np.testing.assert_allclose(Ad, Ad_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-14)


def test_pade2_frequency_response_is_the_formula():
    T = 0.2
    A, B, C, D = pade2_matrices(T)
    s = 1j * np.logspace(-1, 2, 30)
    realised = np.array([(C @ np.linalg.solve(z * np.eye(2) - A, B) + D)[0, 0] for z in s])
    formula = (1 - s * T / 2 + (s * T) ** 2 / 12) / (1 + s * T / 2 + (s * T) ** 2 / 12)
    np.testing.assert_allclose(realised, formula, rtol=1e-12)
    np.testing.assert_allclose(np.abs(realised), 1.0, rtol=1e-12)  # all-pass
    # steady state z1 = u, z2 = 0
    z_ss = np.linalg.solve(-A, B[:, 0])
    np.testing.assert_allclose(z_ss, [1.0, 0.0], atol=1e-14)


def test_pade2_matches_python_control_pade():
    num, den = control.pade(0.2, 2)
    s = 1j * np.array([0.5, 3.0, 20.0])
    A, B, C, D = pade2_matrices(0.2)
    ours = np.array([(C @ np.linalg.solve(z * np.eye(2) - A, B) + D)[0, 0] for z in s])
    theirs = np.polyval(num, s) / np.polyval(den, s)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10)


def test_reachability_and_pbh_agree_with_python_control(rng):
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 1))
    np.testing.assert_allclose(reachability_matrix(A, B), control.ctrb(A, B), rtol=1e-12)
    assert is_reachable(A, B)
    # make one mode unreachable: block-diagonal with a decoupled unstable mode
    A2 = np.block([[A, np.zeros((4, 1))], [np.zeros((1, 4)), np.array([[1.5]])]])
    B2 = np.vstack([B, [[0.0]]])
    assert np.linalg.matrix_rank(control.ctrb(A2, B2)) == 4
    assert not is_reachable(A2, B2)
    assert not is_stabilizable(A2, B2)
    np.testing.assert_allclose(pbh_uncontrollable_modes(A2, B2), [1.5])
    # a decoupled stable mode keeps the pair stabilizable
    A3 = A2.copy()
    A3[4, 4] = 0.5
    assert is_stabilizable(A3, B2) and not is_reachable(A3, B2)


def test_unobservable_modes():
    A = np.diag([1.0, 0.5, -0.2])
    C = np.array([[0.0, 1.0, 1.0]])
    np.testing.assert_allclose(pbh_unobservable_modes(A, C), [1.0])
    assert pbh_unobservable_modes(A, np.ones((1, 3))).size == 0


def test_schur_stability():
    assert is_schur_stable(np.diag([0.9, -0.5]))
    assert not is_schur_stable(np.diag([1.0, 0.5]))
