"""Aircraft model files: the packaged Ultrastick files against the embedded constants, the format's checks."""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import tomli_w

from uavtrack.errors import DimensionError, InvalidValueError, NotStabilizableError
from uavtrack.models import ultrastick as us
from uavtrack.models.aircraft_file import PACKAGED_MODELS, load_aircraft_model, model_from_text, packaged_model_text
from uavtrack.models.aircraft_model import beta_to_v_form, uncontrollable_modes

ROOT = Path(__file__).resolve().parents[2]
SYSTEM_FIELDS = ("A", "B", "C", "D", "G")


def _nominal() -> dict[str, Any]:
    return tomllib.loads(packaged_model_text("NOMINAL"))


def _load(data: dict[str, Any]) -> Any:
    return model_from_text(tomli_w.dumps(data), "test.toml")


def _assert_same_system(first, second) -> None:
    for name in SYSTEM_FIELDS:
        a, b = getattr(first, name), getattr(second, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert first.state_names == second.state_names and first.input_names == second.input_names
    assert first.output_names == second.output_names and first.dt == second.dt


# --- the packaged files ------------------------------------------------------------------------------


def test_packaged_names_are_the_embedded_parameter_sets():
    assert set(PACKAGED_MODELS) == set(us.PARAMETER_SETS)
    for name, filename in PACKAGED_MODELS.items():
        assert filename == f"ultrastick-{name.lower()}.toml"
        assert tomllib.loads(packaged_model_text(name))["name"] == name


@pytest.mark.parametrize("name", sorted(us.PARAMETER_SETS))
def test_packaged_file_equals_the_embedded_constants_bitwise(name):
    """Fails when a shipped file and ultrastick.py disagree in any bit."""
    model = load_aircraft_model(name)
    embedded = us.PARAMETER_SETS[name]
    assert model.parameters == embedded
    assert np.array_equal(np.array(dataclasses.astuple(model.parameters)), np.array(dataclasses.astuple(embedded)))
    assert np.array_equal(model.disturbance_matrix, us.DISTURBANCE_MATRIX)
    assert np.array_equal(model.sideslip_A, us.SIDESLIP_A) and np.array_equal(model.sideslip_B, us.SIDESLIP_B)
    assert np.array_equal(model.actuator.input_limits, us.INPUT_LIMITS)
    assert model.actuator.natural_frequency == us.ACTUATOR_NATURAL_FREQUENCY
    assert model.actuator.damping == us.ACTUATOR_DAMPING and model.actuator.order == 2
    assert model.sample_time == us.SAMPLE_TIME and model.input_delay == us.INPUT_DELAY
    assert model.input_delay_steps == us.INPUT_DELAY_STEPS and model.washout_corner == us.WASHOUT_CORNER
    assert model.inertia_kg_m2 == {"Ix": us.IX, "Iz": us.IZ, "Ixz": us.IXZ}


@pytest.mark.parametrize("name", sorted(us.PARAMETER_SETS))
def test_packaged_file_builds_the_same_models(name):
    model = load_aircraft_model(name)
    params = us.PARAMETER_SETS[name]
    _assert_same_system(model.lateral_model(), us.lateral_model(params))
    _assert_same_system(model.sideslip_model(), us.sideslip_model())
    _assert_same_system(model.design_model(), us.design_model(params))


@pytest.mark.parametrize("kind", us.TRUTH_PLANTS)
@pytest.mark.parametrize("name", sorted(us.PARAMETER_SETS))
def test_packaged_file_builds_the_same_truth_plants(name, kind):
    loaded = load_aircraft_model(name).truth_plant(kind)
    embedded = us.truth_plant(kind, us.PARAMETER_SETS[name])
    _assert_same_system(loaded.system, embedded.system)
    assert loaded.input_delay == embedded.input_delay and loaded.name == embedded.name
    assert np.array_equal(loaded.input_limits, embedded.input_limits)


@pytest.mark.parametrize("spelling", ["nominal", "Nominal", "NOMINAL", "mod1", "Mod3"])
def test_names_are_case_insensitive(spelling):
    assert load_aircraft_model(spelling).name == spelling.upper()


def test_package_data_is_found_and_declared():
    folder = resources.files("uavtrack.models") / "data"
    found = sorted(entry.name for entry in folder.iterdir() if entry.name.endswith(".toml"))
    assert found == sorted(PACKAGED_MODELS.values())
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "models/data/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["uavtrack"]


def test_a_user_file_is_read_by_path(tmp_path):
    target = tmp_path / "copy.toml"
    target.write_text(packaged_model_text("MOD2"))
    for given in (target, str(target)):
        model = load_aircraft_model(given)
        assert model.parameters == us.MOD2 and model.origin == str(target)


def test_model_is_frozen_with_readonly_arrays():
    model = load_aircraft_model("NOMINAL")
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.name = "other"  # type: ignore[misc]
    for array in (model.disturbance_matrix, model.sideslip_A, model.sideslip_B):
        assert not array.flags.writeable


def test_to_json_is_plain_json():
    import json

    payload = load_aircraft_model("MOD1").to_json()
    assert json.loads(json.dumps(payload)) == payload
    assert payload["three_state"]["Lda"] == us.MOD1.Lda and payload["input_delay_steps"] == 5


# --- forms and conventions ---------------------------------------------------------------------------


def _beta_table(V: float) -> dict[str, float]:
    """The packaged 4-state model rewritten in [beta, p, r, phi] (T^-1 A T, T = diag(V, 1, 1, 1))."""
    scale = np.array([V, 1.0, 1.0, 1.0])
    A = us.SIDESLIP_A / scale[:, None] * scale[None, :]
    B = us.SIDESLIP_B / scale[:, None]
    return {"Ybeta": A[0, 0], "Yp": A[0, 1], "Yr": A[0, 2], "Yphi": A[0, 3], "Lbeta": A[1, 0], "Lp": A[1, 1],
            "Lr": A[1, 2], "Nbeta": A[2, 0], "Np": A[2, 1], "Nr": A[2, 2], "phi_r": A[3, 2], "Yda": B[0, 0],
            "Ydr": B[0, 1], "Lda": B[1, 0], "Ldr": B[1, 1], "Nda": B[2, 0], "Ndr": B[2, 1]}


def test_beta_form_is_converted_with_the_trim_airspeed():
    data = _nominal()
    V = data["trim"]["airspeed_mps"]
    del data["four_state"]
    data["four_state_beta"] = {key: float(value) for key, value in _beta_table(V).items()}
    model = _load(data)
    np.testing.assert_allclose(model.sideslip_A, us.SIDESLIP_A, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(model.sideslip_B, us.SIDESLIP_B, rtol=1e-14, atol=1e-14)
    assert model.sideslip_A[1, 0] == pytest.approx(data["four_state_beta"]["Lbeta"] / V)


def test_v_equals_airspeed_times_beta_along_a_response():
    """Both forms give the same motion, with v = V beta (small sideslip)."""
    V = 17.0
    table = _beta_table(V)
    A_beta = np.array([[table["Ybeta"], table["Yp"], table["Yr"], table["Yphi"]],
                       [table["Lbeta"], table["Lp"], table["Lr"], 0.0],
                       [table["Nbeta"], table["Np"], table["Nr"], 0.0], [0.0, 1.0, table["phi_r"], 0.0]])
    B_beta = np.array([[table["Yda"], table["Ydr"]], [table["Lda"], table["Ldr"]], [table["Nda"], table["Ndr"]],
                       [0.0, 0.0]])
    A_v, B_v = beta_to_v_form(A_beta, B_beta, V)
    x_beta = np.array([0.02, 0.1, -0.05, 0.03])  # 0.02 rad of sideslip
    u = np.array([0.01, -0.02])
    for t in (0.1, 0.5, 2.0):
        def step(A, B, x0, t=t):
            n = A.shape[0]
            block = scipy.linalg.expm(np.block([[A, B], [np.zeros((2, n + 2))]]) * t)
            return block[:n, :n] @ x0 + block[:n, n:] @ u
        beta_path = step(A_beta, B_beta, x_beta)
        v_path = step(A_v, B_v, x_beta * np.array([V, 1.0, 1.0, 1.0]))
        np.testing.assert_allclose(v_path, beta_path * np.array([V, 1.0, 1.0, 1.0]), rtol=1e-12, atol=1e-12)


def test_beta_conversion_refuses_a_bad_airspeed():
    with pytest.raises(InvalidValueError, match="airspeed"):
        beta_to_v_form(np.zeros((4, 4)), np.zeros((4, 2)), 0.0)


def test_umn_sign_conventions_are_converted():
    data = _nominal()
    data["conventions"]["aileron"] = "negative_roll"
    data["conventions"]["rudder"] = "trailing_edge_right"
    for table in ("three_state", "four_state"):
        for key in ("Lda", "Nda", "Yda", "Ldr", "Ndr", "Ydr"):
            if key in data[table]:
                data[table][key] = -data[table][key]
    model = _load(data)
    assert model.parameters == us.NOMINAL
    assert np.array_equal(model.sideslip_B, us.SIDESLIP_B)


def test_only_the_four_state_form():
    data = _nominal()
    del data["three_state"]
    model = _load(data)
    assert model.states == "4"
    assert model.parameters.Lp == us.SIDESLIP_A[1, 1] and model.parameters.Nda == us.SIDESLIP_B[2, 0]


def test_only_the_three_state_form_has_no_sideslip_plant():
    data = _nominal()
    del data["four_state"]
    model = _load(data)
    assert model.states == "3"
    with pytest.raises(InvalidValueError, match="no 4-state form"):
        model.truth_plant("sideslip")
    _assert_same_system(model.truth_plant("thesis").system, us.truth_plant("thesis").system)


def test_disturbance_matrix_given_directly():
    data = _nominal()
    data["disturbance"] = {"matrix_per_kg_m2": us.DISTURBANCE_MATRIX.tolist()}
    model = _load(data)
    assert np.array_equal(model.disturbance_matrix, us.DISTURBANCE_MATRIX) and model.inertia_kg_m2 is None


def test_first_order_actuator():
    data = _nominal()
    data["actuator"] = {"order": 1, "natural_frequency_hz": 8.0, "aileron_limit_deg": 25.0,
                        "rudder_limit_deg": 25.0, "rate_limit_deg_s": 150.0}
    plant = _load(data).truth_plant("thesis")
    assert plant.system.n == 5 and plant.system.state_names[3:] == ("delta_a_act", "delta_r_act")
    # unit DC gain: a held command settles at the same surface deflection
    assert np.allclose(plant.system.A[3, 3], np.exp(-2.0 * np.pi * 8.0 * 0.04))


def test_standard_errors_and_covariance():
    data = _nominal()
    data["uncertainty"] = {"standard_errors": {"Lp": 1.5, "Np": 0.25}}
    model = _load(data)
    assert model.standard_errors == {"Lp": 1.5, "Np": 0.25}
    data["uncertainty"] = {"names": ["Lp", "Lr"], "covariance": [[4.0, 1.0], [1.0, 1.0]]}
    model = _load(data)
    assert model.standard_errors == {"Lp": 2.0, "Lr": 1.0}
    assert not model.covariance.flags.writeable


# --- refused files: one line, typed, naming the key ----------------------------------------------------


def _refused(data: dict[str, Any], error: type[Exception] = InvalidValueError) -> str:
    with pytest.raises(error) as caught:
        _load(data)
    text = str(caught.value)
    assert "\n" not in text and "Input should" not in text and "pydantic" not in text, text
    assert text.startswith("test.toml"), text
    return text


def _edit(path: str, value: Any) -> dict[str, Any]:
    data = _nominal()
    *tables, key = path.split(".")
    target = data
    for table in tables:
        target = target[table]
    if value is _DELETE:
        del target[key]
    else:
        target[key] = value
    return data


_DELETE = object()


def test_missing_derivative_is_named():
    assert "three_state.Lda: expected a value, found no value" in _refused(_edit("three_state.Lda", _DELETE))
    assert "four_state.Nv" in _refused(_edit("four_state.Nv", _DELETE))


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_derivative_is_named(value):
    text = _refused(_edit("three_state.Np", value))
    assert "three_state.Np: expected a finite number" in text


def test_quoted_number_is_refused():
    assert "three_state.Lp: expected a number, found '-16.0'" in _refused(_edit("three_state.Lp", "-16.0"))


@pytest.mark.parametrize("path", ["colour", "actuator.bandwidth_hz", "three_state.Lbeta"])
def test_unknown_key_is_named(path):
    text = _refused(_edit(path, 1.0))
    assert f"{path}: unknown key; expected one of" in text


@pytest.mark.parametrize(("path", "value", "words"), [
    ("trim.airspeed_mps", 0.0, "trim.airspeed_mps: expected a number > 0, found 0.0"),
    ("sampling.sample_time_s", -0.04, "sampling.sample_time_s: expected a number > 0"),
    ("actuator.order", 3, "actuator.order: expected one of 1 or 2, found 3"),
    ("actuator.damping", _DELETE, "actuator.damping: expected a number > 0 for order = 2"),
    ("actuator.aileron_limit_deg", 120.0, "actuator.aileron_limit_deg: expected a number <= 90"),
    ("conventions.aileron", "left", "conventions.aileron: expected one of 'positive_roll' or 'negative_roll'"),
    ("delay.input_delay_s", 0.21, "delay.input_delay_s must be a whole number"),
    ("disturbance.inertia_kg_m2.Ixz", 1.0, "expected Ix Iz - Ixz^2 > 0"),
    ("disturbance.matrix_per_kg_m2", [[1.0, 0.0], [0.0, 1.0]], "exactly one of inertia_kg_m2 and matrix_per_kg_m2"),
    ("provenance.date", "yesterday", "provenance.date: expected a TOML date"),
    ("name", "two words", "name: expected letters, digits"),
])
def test_bad_values_are_named(path, value, words):
    assert words in _refused(_edit(path, value))


def test_format_version_is_checked_first():
    assert "format_version: expected 1, found 2" in _refused(_edit("format_version", 2))
    assert "format_version: expected 1, found no value" in _refused(_edit("format_version", _DELETE))


def test_forms_are_checked():
    data = _nominal()
    data["four_state_beta"] = {key: float(v) for key, v in _beta_table(17.0).items()}
    assert "at most one 4-state form" in _refused(data)
    data = _nominal()
    del data["three_state"], data["four_state"]
    assert "found none" in _refused(data)


def test_three_state_not_stabilizable():
    data = _nominal()
    for key in ("Lda", "Ldr", "Nda", "Ndr"):
        data["three_state"][key] = 0.0
    text = _refused(data, NotStabilizableError)
    assert "three_state: (A, B) must be stabilizable" in text and "0+0j" in text


def test_four_state_not_stabilizable():
    data = _nominal()
    for key in ("Yda", "Ydr", "Lda", "Ldr", "Nda", "Ndr"):
        data["four_state"][key] = 0.0
    data["four_state"]["Lp"] = 20.0  # the open loop is stable, so an unreached mode must be made unstable
    assert "four_state: (A, B) must be stabilizable" in _refused(data, NotStabilizableError)


def test_stable_uncontrollable_mode_is_accepted():
    A = np.diag([-1.0, -2.0])
    assert uncontrollable_modes(A, np.zeros((2, 1))) == []
    assert uncontrollable_modes(np.diag([1.0, -2.0]), np.array([[0.0], [1.0]])) == [1 + 0j]


@pytest.mark.parametrize(("uncertainty", "error", "words"), [
    ({"names": ["Lp", "Lr"], "covariance": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, DimensionError,
     "uncertainty.covariance must be 2 x 2"),
    ({"names": ["Lp", "Lr"], "covariance": [[1.0, 0.0], [0.5, 1.0]]}, InvalidValueError, "must be symmetric"),
    ({"names": ["Lp", "Lr"], "covariance": [[1.0, 2.0], [2.0, 1.0]]}, InvalidValueError,
     "must be positive semidefinite"),
    ({"names": ["Lp", "Lp"], "covariance": [[1.0, 0.0], [0.0, 1.0]]}, InvalidValueError, "must be distinct"),
    ({"names": ["Lp", "Xx"], "covariance": [[1.0, 0.0], [0.0, 1.0]]}, InvalidValueError, "must be distinct names"),
    ({"names": ["Lp", "Lr"], "covariance": [[1.0, 0.0], [0.0]]}, InvalidValueError, "must be square"),
    ({"names": ["Lp"], "covariance": [[float("nan")]]}, InvalidValueError,
     "uncertainty.covariance.0.0: expected a finite number"),
    ({"standard_errors": {"Lp": -1.0}}, InvalidValueError, "uncertainty.standard_errors.Lp: expected a number >= 0"),
    ({"standard_errors": {"Zz": 1.0}}, InvalidValueError, "must be distinct names"),
    ({"names": ["Lp"]}, InvalidValueError, "names together with covariance"),
])
def test_bad_uncertainty_is_refused(uncertainty, error, words):
    data = _nominal()
    data["uncertainty"] = copy.deepcopy(uncertainty)
    assert words in _refused(data, error)


# --- files that cannot be read -------------------------------------------------------------------------


def test_damaged_toml(tmp_path):
    target = tmp_path / "cut.toml"
    target.write_text(packaged_model_text("NOMINAL")[:300])
    with pytest.raises(InvalidValueError, match=f"model file {target} is not valid TOML"):
        load_aircraft_model(target)


def test_binary_file(tmp_path):
    target = tmp_path / "binary.toml"
    target.write_bytes(bytes(range(128, 256)))
    with pytest.raises(InvalidValueError, match="cannot be read as UTF-8 text"):
        load_aircraft_model(target)


def test_folder_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(InvalidValueError, match=f"model file {tmp_path} is a folder, not a file"):
        load_aircraft_model(tmp_path)
    with pytest.raises(InvalidValueError, match="does not exist"):
        load_aircraft_model(tmp_path / "absent.toml")
    with pytest.raises(InvalidValueError, match="expected one of NOMINAL, MOD1, MOD2, MOD3"):
        load_aircraft_model("MOD4")
    with pytest.raises(InvalidValueError, match="expected one of NOMINAL"):
        packaged_model_text("MOD4")
