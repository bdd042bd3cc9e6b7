"""Error paths of uavtrack.linalg: an unsolvable DARE raises RiccatiError with its diagnosis."""

from __future__ import annotations

import re

import numpy as np
import pytest

from uavtrack.errors import InvalidValueError, RiccatiError, UavtrackError
from uavtrack.linalg import DareDiagnosis, solve_dare


def _unobservable_unit_circle_problem() -> tuple[np.ndarray, ...]:
    """(A, B) stabilizable, but the mode at 1 (state 0) is not seen through Q = diag(0, 1)."""
    A = np.array([[1.0, 0.0], [0.0, 0.5]])
    B = np.array([[1.0], [1.0]])
    Q = np.diag([0.0, 1.0])
    R = np.array([[1.0]])
    return A, B, Q, R


def test_unobservable_unit_circle_mode_raises_riccati_error_with_diagnosis() -> None:
    A, B, Q, R = _unobservable_unit_circle_problem()
    with pytest.raises(RiccatiError, match="DARE solvability diagnosis") as info:
        solve_dare(A, B, Q, R, state_names=("phi", "p"))
    err = info.value
    message = str(err)
    assert message.startswith("the DARE has no valid stabilizing solution")
    assert "UNOBSERVABLE through Q^1/2" in message
    assert "it lives on states phi" in message
    report = err.report
    assert isinstance(report, DareDiagnosis)
    assert report.solvable is False
    assert report.stabilizable is True
    (mode,) = report.unit_circle_modes
    assert mode.eigenvalue == pytest.approx(1.0)
    assert mode.observable is False
    assert mode.unseen_states == ("phi",)
    assert report.q_positive_definite is False
    assert "weight phi" in report.suggestion


def test_riccati_error_is_a_linalg_error_and_uses_the_what_argument() -> None:
    A, B, Q, R = _unobservable_unit_circle_problem()
    with pytest.raises(
        np.linalg.LinAlgError, match="the test DARE has no valid stabilizing solution"
    ) as info:
        solve_dare(A, B, Q, R, what="the test DARE")
    assert isinstance(info.value, RiccatiError)
    assert isinstance(info.value, UavtrackError)
    # default state names in the diagnosis
    assert info.value.report.unit_circle_modes[0].unseen_states == ("x0",)


def test_unstabilizable_pair_raises_riccati_error_naming_the_mode() -> None:
    A = np.diag([1.2, 0.5])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(
        RiccatiError, match=r"condition 1 FAILS: unstable or marginal modes not reachable: 1.2"
    ) as info:
        solve_dare(A, B, np.eye(2), np.eye(1))
    report = info.value.report
    assert report.solvable is False
    assert report.stabilizable is False
    assert report.unreachable_unstable_modes == pytest.approx((1.2,))
    assert "no weighting helps" in report.suggestion


def test_diagnosis_in_the_message_reports_the_tracking_structure() -> None:
    A, B, Q, R = _unobservable_unit_circle_problem()
    C_r, Q1, Q2 = np.array([[0.0, 1.0]]), np.diag([0.0, 0.0]), np.array([[1.0]])
    with pytest.raises(
        RiccatiError, match=re.escape("C_r has rank 1, nonzero columns [1]")
    ) as info:
        solve_dare(A, B, Q, R, C_r=C_r, Q1=Q1, Q2=Q2)
    assert "Theorem 1 (sufficient weighting) does not apply" in str(info.value)
    assert info.value.report.theorem1_applies is False


# --- issue 13: what failed numerically, negligible R, complex data ---------------------------------


def test_diagnosis_says_what_failed_numerically_when_the_conditions_hold() -> None:
    # an integrator weighted by Q = 1e-24: both conditions hold, but the stabilizing closed loop has its
    # pole at 1 - 1e-12, which the Schur margin refuses; the report must not just say "a solution exists"
    with pytest.raises(RiccatiError) as info:
        solve_dare(np.eye(1), np.eye(1), np.array([[1e-24]]), np.eye(1))
    message = str(info.value)
    report = info.value.report
    assert report.solvable is True
    assert "spectral radius" in report.numerical_failure
    assert "a stabilizing solution exists in exact arithmetic, but the computed one failed numerically" in message
    assert "both conditions hold: a stabilizing solution exists" not in message
    assert re.search(r"spectral radius 1 = 1 - 1e-12", message)


def test_failed_solver_is_named_in_the_suggestion() -> None:
    with pytest.raises(RiccatiError) as info:
        solve_dare(np.eye(1), np.eye(1), np.array([[1e-30]]), np.eye(1))
    assert "failed numerically: the solver failed" in info.value.report.suggestion


def test_negligible_input_weight_raises_naming_r_and_the_condition() -> None:
    A, B, Q = np.array([[1.1]]), np.array([[1.0]]), np.array([[1.0]])
    with pytest.raises(RiccatiError, match=r"^the DARE cannot be solved reliably: the input weight R is lost to "
                                           r"rounding next to B\^T P B \(eigenvalue of R 1e-20, against 1 from "
                                           r"B\^T P B.*condition number of R \+ B\^T P B 1\)") as info:
        solve_dare(A, B, Q, np.array([[1e-20]]))
    assert "\n" not in str(info.value)
    with pytest.raises(RiccatiError, match=r"the input weight V is lost to rounding"):
        solve_dare(A, B, Q, np.array([[1e-20]]), R_name="V")
    # a diagonal R names the entry that is lost
    with pytest.raises(RiccatiError, match=r"lost to rounding next to B\^T P B in R\[1, 1\]"):
        solve_dare(np.eye(2) * 1.1, np.eye(2), np.eye(2), np.diag([1.0, 1e-20]))
    # a small R that still counts is solved (cheap control): P -> Q, K -> A / B
    solution = solve_dare(A, B, Q, np.array([[1e-12]]))
    assert solution.K[0, 0] == pytest.approx(1.1, rel=1e-9)


@pytest.mark.parametrize("name", ["A", "B", "Q", "R"])
def test_complex_dare_data_is_refused(name: str) -> None:
    data = {"A": np.eye(2) * 0.5, "B": np.ones((2, 1)), "Q": np.eye(2), "R": np.eye(1)}
    data[name] = data[name] * (1.0 + 1e-3j)
    with pytest.raises(InvalidValueError, match=rf"^{name} must be real"):
        solve_dare(data["A"], data["B"], data["Q"], data["R"])
