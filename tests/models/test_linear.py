"""LinearSystem: validation, discretization, composition and python-control interop."""

from __future__ import annotations

import control
import numpy as np
import scipy.signal

from uavtrack.models import LinearSystem, append_output_filter, first_order_washout, pade_delay, series


def _frequency_response(system: LinearSystem, s: complex) -> np.ndarray:
    return system.C @ np.linalg.solve(s * np.eye(system.n) - system.A, system.B) + system.D


def test_arrays_are_read_only_and_names_default():
    system = LinearSystem(A=[[0.0, 1.0], [-2.0, -3.0]], B=[[0.0], [1.0]], C=[[1.0, 0.0]])
    assert not system.A.flags.writeable
    assert system.state_names == ("x0", "x1") and system.q == 0
    assert system.D.shape == (1, 1) and system.G.shape == (2, 0)


def test_discretize_holds_inputs_and_disturbances_together(rng):
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 2))
    G = rng.normal(size=(3, 1))
    system = LinearSystem(A=A, B=B, C=np.eye(3), G=G)
    discrete = system.discretize(0.04)
    Ad, BGd, *_ = scipy.signal.cont2discrete((A, np.hstack([B, G]), np.eye(3), np.zeros((3, 3))), 0.04)
    np.testing.assert_allclose(discrete.A, Ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(discrete.B, BGd[:, :2], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(discrete.G, BGd[:, 2:], rtol=1e-12, atol=1e-14)
    assert discrete.dt == 0.04


def test_control_round_trip(rng):
    system = LinearSystem(A=rng.normal(size=(3, 3)), B=rng.normal(size=(3, 2)), C=rng.normal(size=(2, 3)),
                          G=rng.normal(size=(3, 1)), dt=0.1, input_names=("a", "b"), disturbance_names=("w",))
    converted = system.to_control(include_disturbances=True)
    assert converted.ninputs == 3 and converted.dt == 0.1
    back = LinearSystem.from_control(converted, disturbance_inputs=1)
    for name in "ABCDG":
        np.testing.assert_array_equal(getattr(back, name), getattr(system, name))
    assert back.input_names == ("a", "b") and back.disturbance_names == ("w",)


def test_series_matches_python_control(rng):
    first = LinearSystem(A=-np.eye(2) + 0.1 * rng.normal(size=(2, 2)), B=rng.normal(size=(2, 1)),
                         C=rng.normal(size=(2, 2)), D=rng.normal(size=(2, 1)))
    second = LinearSystem(A=-2 * np.eye(3), B=rng.normal(size=(3, 2)), C=rng.normal(size=(1, 3)))
    ours = series(first, second)
    theirs = control.series(first.to_control(), second.to_control())
    for s in (0.3j, 2.0j, 1.0 + 5.0j):
        np.testing.assert_allclose(_frequency_response(ours, s), theirs(s).reshape(1, 1), rtol=1e-10)


def test_pade_delay_and_washout_chain():
    delay = pade_delay(0.2, ["u"])
    washout = first_order_washout(15.0, "u", "u_bar")
    chain = append_output_filter(delay, washout, ["u"])
    s = 2.0j
    H = _frequency_response(chain, s)
    pade = (1 - s * 0.1 + (s * 0.2) ** 2 / 12) / (1 + s * 0.1 + (s * 0.2) ** 2 / 12)
    np.testing.assert_allclose(H[:, 0], [pade, pade * s / (s + 15.0)], rtol=1e-12)


def test_reorder_and_select():
    system = LinearSystem(A=np.diag([1.0, 2.0, 3.0]), B=np.eye(3)[:, :1], C=np.eye(3),
                          state_names=("a", "b", "c"), output_names=("ya", "yb", "yc"))
    reordered = system.reorder_states(("c", "a", "b"))
    np.testing.assert_array_equal(np.diag(reordered.A), [3.0, 1.0, 2.0])
    np.testing.assert_array_equal(reordered.B[:, 0], [0.0, 1.0, 0.0])
    selected = system.select_outputs(["yc"])
    np.testing.assert_array_equal(selected.C, [[0.0, 0.0, 1.0]])
