"""Reader utilities: hard-iron fit, GPS epochs, checksum and the channel checks (docs/theory/attitude-filters.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavtrack.conventions import STANDARD_GRAVITY
from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import fit_hard_iron, gps_epochs, sha256_of
from uavtrack.estimation.logs.utils import (
    as_channel,
    as_time,
    changed_rows,
    check_accel_units,
    check_gyro_units,
    get_channel,
    zero_rows_to_nan,
)


def _sphere(rng: np.random.Generator, n: int, centre: np.ndarray, radius: float, noise: float) -> np.ndarray:
    directions = rng.standard_normal((n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return centre + directions * (radius + noise * rng.standard_normal((n, 1)))


# --- fit_hard_iron ----------------------------------------------------------------------------------


def test_hard_iron_recovers_a_known_sphere(rng: np.random.Generator) -> None:
    centre = np.array([0.38, -0.16, 0.41])
    field = _sphere(rng, 4000, centre, 0.54, 0.005)
    offset, radius, residual = fit_hard_iron(field)
    assert np.allclose(offset, centre, atol=1e-3)
    assert radius == pytest.approx(0.54, abs=1e-3)
    assert residual == pytest.approx(0.005, rel=0.1)


def test_hard_iron_uses_only_the_masked_finite_rows(rng: np.random.Generator) -> None:
    good = _sphere(rng, 500, np.array([1.0, 2.0, 3.0]), 0.5, 0.0)
    other = _sphere(rng, 500, np.array([-4.0, 0.0, 0.0]), 2.0, 0.0)
    field = np.vstack([good, other, np.full((3, 3), np.nan)])
    mask = np.r_[np.ones(500, bool), np.zeros(500, bool), np.ones(3, bool)]
    offset, radius, residual = fit_hard_iron(field, mask)
    assert np.allclose(offset, [1.0, 2.0, 3.0]) and radius == pytest.approx(0.5) and residual < 1e-9


def test_hard_iron_errors(rng: np.random.Generator) -> None:
    with pytest.raises(LogFormatError, match="at least 4 finite"):
        fit_hard_iron(np.ones((3, 3)))
    planar = np.column_stack([rng.standard_normal(50), rng.standard_normal(50), np.zeros(50)])
    with pytest.raises(LogFormatError, match="rank-deficient"):
        fit_hard_iron(planar)
    with pytest.raises(LogFormatError, match=r"expected shape \(M, 3\)"):
        fit_hard_iron(np.ones((10, 2)))
    with pytest.raises(LogFormatError, match=r"mask: expected shape \(10,\)"):
        fit_hard_iron(np.ones((10, 3)), np.ones(9, bool))


# --- gps_epochs -------------------------------------------------------------------------------------


def _held(n: int = 10) -> dict[str, np.ndarray]:
    """Sample-and-hold GPS: position changes at samples 3 and 7, TOW at 3, 5 and 7."""
    lat = np.r_[np.full(3, 45.0), np.full(4, 45.1), np.full(3, 45.2)]
    return {
        "t": np.arange(n) * 0.1,
        "tow": np.r_[np.zeros(3), 1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 3.0],
        "lat": lat,
        "lon": np.full(n, -93.0),
        "alt": np.zeros(n),
        "vel": np.zeros((n, 3)),
    }


def test_epochs_follow_the_time_of_week() -> None:
    g = _held()
    idx = gps_epochs(g["t"], g["tow"], g["lat"], g["lon"], g["alt"], g["vel"], include_first=False)
    assert idx.tolist() == [3, 5, 7]  # 5 is a new epoch with a frozen position (the filter judges it)
    idx = gps_epochs(g["t"], g["tow"], g["lat"], g["lon"], g["alt"], g["vel"])
    assert idx.tolist() == [0, 3, 5, 7]


def test_epochs_without_tow_follow_any_field() -> None:
    g = _held()
    g["vel"][8:, 2] = 0.5  # a velocity change alone is a new epoch
    assert gps_epochs(g["t"], None, g["lat"], g["lon"], g["alt"], g["vel"]).tolist() == [0, 3, 7, 8]
    nan_tow = np.full(10, np.nan)
    assert gps_epochs(g["t"], nan_tow, g["lat"], g["lon"], g["alt"], g["vel"]).tolist() == [0, 3, 7, 8]


def test_epochs_nan_equals_nan() -> None:
    lat = np.array([np.nan, np.nan, 45.0, 45.0])
    idx = gps_epochs(np.arange(4.0), None, lat, np.zeros(4), np.zeros(4), np.zeros((4, 3)), include_first=False)
    assert idx.tolist() == [2]
    assert gps_epochs([], None, [], [], [], np.zeros((0, 3))).size == 0


def test_epochs_errors() -> None:
    g = _held()
    with pytest.raises(LogFormatError, match=r"gps\.tow.*length mismatch"):
        gps_epochs(g["t"], g["tow"][:-1], g["lat"], g["lon"], g["alt"], g["vel"])
    with pytest.raises(LogFormatError, match=r"gps\.lat.*length mismatch"):
        gps_epochs(g["t"], g["tow"], g["lat"][:-1], g["lon"], g["alt"], g["vel"])


# --- sha256, rows -----------------------------------------------------------------------------------


def test_sha256_of_the_standard_vector(tmp_path: Path) -> None:
    path = tmp_path / "abc"
    path.write_bytes(b"abc")  # FIPS 180-2 test vector
    assert sha256_of(path) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_changed_rows_and_zero_rows() -> None:
    values = np.array([[1.0, 2.0], [1.0, 2.0], [1.0, 3.0], [np.nan, 3.0], [np.nan, 3.0]])
    assert changed_rows(values).tolist() == [0, 2, 3]
    assert changed_rows(values, include_first=False).tolist() == [2, 3]
    assert changed_rows(np.zeros((0, 3))).size == 0
    rows = zero_rows_to_nan(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    assert np.all(np.isnan(rows[0])) and np.array_equal(rows[1], [0.0, 0.0, 1.0])


# --- channel checks (malformed logs) ----------------------------------------------------------------


def test_missing_channel_lists_what_was_found() -> None:
    with pytest.raises(LogFormatError, match=r"flight_data: missing channel 'hx'; found 2 channels: a, b"):
        get_channel({"a": 1, "b": 2, "__header__": 0}, "hx", "flight_data")
    assert get_channel({"hx": 5}, "hx", "x") == 5


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (np.zeros((4, 2)), r"t: expected a 1-D time vector \(N,\), found shape \(4, 2\)"),
        (np.float64(3.0), r"expected a 1-D time vector"),
        (np.zeros(0), r"expected at least one time stamp"),
        (np.full(3, np.nan), r"only NaN"),
        (np.array(["a", "b"]), r"t: expected a numeric channel"),
    ],
)
def test_bad_time(value: object, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        as_time("t", value)


def test_time_may_be_empty_when_allowed() -> None:
    assert as_time("gps.t", np.zeros(0), allow_empty=True).size == 0


@pytest.mark.parametrize(
    ("value", "columns", "message"),
    [
        (np.zeros(4), None, r"x: expected 5 samples to match its time vector, found 4 \(length mismatch\)"),
        (np.zeros((5, 2)), 3, r"x: expected shape \(5, 3\), found \(5, 2\)"),
        (np.zeros((5, 3)), None, r"x: expected shape \(5,\)"),
        (np.full(5, np.nan), None, r"x: expected numeric samples, found only NaN"),
        ("fast", None, r"x: expected a numeric channel, found values of type <U4"),
        (np.array([1, "a"], dtype=object), None, r"expected a numeric channel, found values of type object"),
    ],
)
def test_bad_channel(value: object, columns: int | None, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        as_channel("x", value, 5, columns)


def test_channel_conversions() -> None:
    assert as_channel("x", np.array([1, 2], dtype=np.uint8), 2).dtype == np.float64
    assert as_channel("x", np.float64(2.0), 1).shape == (1,)  # squeeze_me made a 1-sample channel a scalar
    assert as_channel("x", np.array([1.0, 2.0, 3.0]), 1, 3).shape == (1, 3)
    assert as_channel("x", np.array([1, 2.5], dtype=object), 2).tolist() == [1.0, 2.5]


def _at_rest(rng: np.random.Generator, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    gyro = 0.01 * rng.standard_normal((n, 3)) + [0.02, 0.0, 0.0]
    accel = np.tile([1.9, -0.7, -9.6], (n, 1)) + 0.02 * rng.standard_normal((n, 3))
    return gyro, accel


def test_accel_units(rng: np.random.Generator) -> None:
    _, accel = _at_rest(rng)
    check_accel_units("acc", accel)
    check_accel_units("acc", np.vstack([np.zeros((1, 3)), np.full((1, 3), np.nan), accel]))  # placeholders ignored
    with pytest.raises(LogFormatError, match=r"acc: expected specific force in m/s².*found 1(\.\d+)? \(units of g\?\)"):
        check_accel_units("acc", accel / STANDARD_GRAVITY)
    with pytest.raises(LogFormatError, match=r"a unit smaller than m/s²"):
        check_accel_units("acc", accel * 1000.0 / STANDARD_GRAVITY)  # milli-g


def test_gyro_units(rng: np.random.Generator) -> None:
    gyro, accel = _at_rest(rng)
    check_gyro_units("gyro", gyro, accel)
    moving = np.degrees(gyro * 5.0)  # a handled vehicle, logged in deg/s
    with pytest.raises(LogFormatError, match=r"gyro: expected rad/s.*found \d+\.?\d* \(degrees\?\)"):
        check_gyro_units("gyro", moving, accel)


def test_gyro_check_uses_the_samples_at_rest(rng: np.random.Generator) -> None:
    gyro, accel = _at_rest(rng, 50)
    flight_gyro = np.full((200, 3), 3.0)  # fast manoeuvres in rad/s, far from rest
    flight_accel = np.tile([0.0, 0.0, -20.0], (200, 1))
    check_gyro_units("gyro", np.vstack([gyro, flight_gyro]), np.vstack([accel, flight_accel]))
    # with no sample at rest, every sample counts
    with pytest.raises(LogFormatError, match="degrees"):
        check_gyro_units("gyro", flight_gyro, flight_accel)
