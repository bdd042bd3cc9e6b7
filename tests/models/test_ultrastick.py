"""The Ultrastick models: embedded constants against the cited data, model structure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavtrack.models import ultrastick as us


def test_embedded_constants_equal_the_shared_data(data_dir):
    data = json.loads((data_dir / "ultrastick25e" / "ultrastick25e_lateral_models.json").read_text())
    sets = data["proposed_MOD_set"]
    for embedded, key in ((us.MOD1, "MOD1_16mps"), (us.MOD2, "MOD2_18mps"), (us.NOMINAL, "NOMINAL"),
                          (us.MOD3, "MOD3_synthetic")):
        source = sets[key]
        for name in ("Lp", "Lr", "Np", "Nr", "Ldr", "Ndr"):
            assert getattr(embedded, name) == pytest.approx(source[name], abs=1e-4)
        # uavtrack flips the UMN aileron sign
        assert embedded.Lda == pytest.approx(-source["Lda"], abs=1e-4)
        assert embedded.Nda == pytest.approx(-source["Nda"], abs=1e-4)
    np.testing.assert_allclose(us.DISTURBANCE_MATRIX, data["G_2x2_inverse_inertia"], atol=1e-5)
    four = data["derived_models"]["17_linearization"]
    np.testing.assert_allclose(us.SIDESLIP_A, four["A4"], atol=1e-6)
    flipped = np.array(four["B4"]) * np.array([-1.0, 1.0])
    np.testing.assert_allclose(us.SIDESLIP_B, flipped, atol=1e-6)


def test_nominal_is_the_mean_of_mod1_and_mod2():
    for name in ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr"):
        mean = (getattr(us.MOD1, name) + getattr(us.MOD2, name)) / 2
        assert getattr(us.NOMINAL, name) == pytest.approx(mean, abs=1e-4)


def test_disturbance_matrix_from_inertias():
    gamma = us.IX * us.IZ - us.IXZ**2
    np.testing.assert_allclose(us.DISTURBANCE_MATRIX @ np.array([[us.IX, -us.IXZ], [-us.IXZ, us.IZ]]),
                               np.eye(2) * 1.0, atol=1e-12)
    assert us.DISTURBANCE_MATRIX[0, 0] == pytest.approx(us.IZ / gamma)


def test_aileron_sign_convention():
    # positive aileron -> positive roll rate, positive rudder -> negative yaw rate
    model = us.lateral_model()
    assert model.B[0, 0] > 0 and model.B[1, 1] < 0


def test_design_model_structure(model):
    assert model.n == 8 and model.m == 2 and model.p == 2 and model.q == 2 and model.dt == 0.04
    eigenvalues = np.linalg.eigvals(model.A)
    assert np.sum(np.abs(eigenvalues - 1.0) < 1e-9) == 1  # the roll integrator
    assert np.all(np.abs(eigenvalues[np.abs(eigenvalues - 1.0) > 1e-9]) < 1.0)
    assert model.output_names == ("phi", "r_bar")
    # C_r: phi and r_bar = r - 15 xF
    expected = np.zeros((2, 8))
    expected[0, 2] = 1.0
    expected[1, 1], expected[1, 7] = 1.0, -15.0
    np.testing.assert_array_equal(model.C, expected)
    # DC gain from the commands equals the plant's (Padé delay has unit DC gain)
    assert np.allclose(model.G[3:7], 0.0)  # disturbances do not enter the delay model


def test_truth_plants_measure_p_r_phi():
    for kind in us.TRUTH_PLANTS:
        plant = us.truth_plant(kind)
        assert plant.system.output_names == ("p", "r", "phi")
        assert plant.input_delay == (0 if kind == "design" else 5)
        np.testing.assert_allclose(plant.input_limits, np.deg2rad([25.0, 10.0]))


def test_sideslip_model_has_the_dutch_roll():
    eigenvalues = np.linalg.eigvals(us.sideslip_model().A)
    dutch = eigenvalues[np.argmax(eigenvalues.imag)]
    assert abs(dutch) == pytest.approx(5.6, abs=0.05)
    assert -dutch.real / abs(dutch) == pytest.approx(0.33, abs=0.01)
