"""Error paths of uavtrack.linalg: an unsolvable DARE raises RiccatiError with its diagnosis."""

from __future__ import annotations

import re

import numpy as np
import pytest

from uavtrack.errors import RiccatiError, UavtrackError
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
