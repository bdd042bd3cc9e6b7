"""Lateral linearization of the trimmed JSBSim Ultrastick against the package's NOMINAL model.

docs/theory/nonlinear-flight.md (aircraft definition): agreement within 20 % is expected for the roll mode,
Lp, Lda and Ndr in the package's signs.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from uavtrack.errors import InvalidValueError
from uavtrack.models.ultrastick import NOMINAL

pytest.importorskip("jsbsim")

from uavtrack.models.flight.linearize import (
    DerivativeComparison,
    LateralLinearization,
    compare_lateral,
    linearize_lateral,
)


@pytest.fixture(scope="module")
def linearization() -> LateralLinearization:
    return linearize_lateral(airspeed_mps=17.0)


def test_roll_and_control_derivatives_within_20_percent_of_nominal(linearization):
    rows = {row.name: row for row in compare_lateral(linearization)}
    for name in ("Lp", "Lda", "Ndr", "roll_mode"):
        assert abs(rows[name].relative_error) < 0.2, rows[name]


def test_all_eight_derivatives_have_nominal_signs(linearization):
    for row in compare_lateral(linearization):
        assert np.sign(row.value) == np.sign(row.reference), row


def test_product_of_inertia_sign_gives_negative_ldr(linearization):
    # docs/theory/ultrastick-model.md (data provenance): the wrong Ixz sign turns Ldr from about -5 into about +28
    assert -10.0 < linearization.parameters.Ldr < 0.0


def test_four_state_model_has_a_damped_dutch_roll(linearization):
    eigenvalues = np.linalg.eigvals(linearization.A4)
    complex_pair = eigenvalues[np.abs(eigenvalues.imag) > 1e-6]
    assert complex_pair.size == 2
    assert np.all(complex_pair.real < 0.0)
    assert linearization.roll_mode < -5.0
    assert linearization.roll_mode_3state < -5.0


def test_result_is_frozen_and_read_only(linearization):
    with pytest.raises(ValueError, match="read-only"):
        linearization.A4[0, 0] = 1.0
    with pytest.raises(AttributeError):
        linearization.roll_mode = 0.0  # type: ignore[misc]


def test_comparison_relative_error():
    row = DerivativeComparison("Lp", -12.0, -16.0)
    assert row.relative_error == pytest.approx(0.25)


def test_bad_step_and_arguments():
    with pytest.raises(InvalidValueError, match=re.escape("step must be in (0, 0.05] (rad, rad/s, m/s); got 0.1")):
        linearize_lateral(step=0.1)
    with pytest.raises(InvalidValueError, match=re.escape("step must be a finite positive number; got 0.0")):
        linearize_lateral(step=0.0)
    with pytest.raises(InvalidValueError, match=re.escape("linearization must be a LateralLinearization; got dict")):
        compare_lateral({})  # type: ignore[arg-type]


def test_compare_against_another_reference(linearization):
    rows = compare_lateral(linearization, NOMINAL.scaled(Lp=2.0))
    lp = next(row for row in rows if row.name == "Lp")
    assert lp.reference == pytest.approx(2.0 * NOMINAL.Lp)
