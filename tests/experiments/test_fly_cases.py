"""The estimator case names of the fly campaign (thesis Section 4.5; docs/theory/nonlinear-flight.md, sensors).

Parsing ``NOISE/BIAS/WIND`` names, the six campaign cases, the spawn code of a case and the flags it hands
to the sensor models (the models below the experiments layer take plain flags).
"""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.errors import InvalidValueError
from uavtrack.experiments.fly.cases import ESTIMATOR_CASES, EstimatorCase, parse_case
from uavtrack.models.flight.sensors import FlightTruthRecord, sensor_streams, stream_code
from uavtrack.models.flight.wind import case_wind_ned
from uavtrack.sim.logs.flight_log import sensor_log


def test_case_names_and_the_six_campaign_cases():
    assert parse_case("N/NB/W") == EstimatorCase(noise=True, bias=False, wind=True)
    assert parse_case(" nn / b / nw ") == EstimatorCase(noise=False, bias=True, wind=False)
    assert [case.label for case in ESTIMATOR_CASES] == [
        "NN/NB/NW", "NN/NB/W", "N/NB/NW", "N/NB/W", "N/B/NW", "N/B/W"
    ]
    for case in ESTIMATOR_CASES:
        assert parse_case(case.label) == case and parse_case(case) is case and str(case) == case.label
    assert len({case.code for case in ESTIMATOR_CASES}) == 6


def test_case_codes_and_flags_match_the_sensor_models():
    assert parse_case("N/B/W").code == 7 and parse_case("NN/NB/NW").code == 0 and parse_case("N/NB/W").code == 5
    for noise in (False, True):
        for bias in (False, True):
            for wind in (False, True):
                case = EstimatorCase(noise=noise, bias=bias, wind=wind)
                assert case.flags() == {"noise": noise, "bias": bias, "wind": wind}
                assert case.code == stream_code(**case.flags()) == 4 * noise + 2 * bias + wind
                assert parse_case(case.label) == case
    # the streams of a case are those of its flags: the spawn key (code, repetition, k)
    streams = sensor_streams(1234, **parse_case("N/B/W").flags(), repetition=3)
    chain = np.random.SeedSequence(1234).spawn(8)[7].spawn(4)[3].spawn(6)
    assert np.array_equal(streams["gyro"].standard_normal(5), np.random.default_rng(chain[0]).standard_normal(5))
    assert not np.any(case_wind_ned(parse_case("N/NB/NW").wind)) and np.any(case_wind_ned(parse_case("N/NB/W").wind))


def test_the_case_label_goes_into_the_log():
    n = 201
    t = np.arange(n) / 200.0
    record = FlightTruthRecord(
        t=t, pos_ned=np.zeros((n, 3)), vel_ned=np.zeros((n, 3)), q_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        omega_body=np.zeros((n, 3)), specific_force_body=np.tile([0.0, 0.0, -9.80665], (n, 1)),
        airspeed=np.zeros(n), wind_ned=np.zeros((n, 3)), on_ground=np.ones(n, dtype=bool),
        origin_lat_deg=44.7, origin_lon_deg=-93.0, origin_alt_m=300.0,
    )
    case = parse_case("N/B/NW")
    log = sensor_log(record, **case.flags(), label=case.label, seed=1)
    assert log.meta["case"] == "N/B/NW" and "case N/B/NW" in log.meta["notes"]
    assert log.meta["applied_gyro_bias"] == [0.010, 0.008, 0.011]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("N/NB", r"three '/'-separated parts NOISE/BIAS/WIND .*got 'N/NB' \(2 parts\)"),
        ("N/NB/W/X", r"\(4 parts\)"),
        ("", r"\(1 part\)"),
        ("X/NB/W", r"case 'X/NB/W': the noise part must be 'N' or 'NN'; got 'X'"),
        ("N/W/NB", r"the bias part must be 'B' or 'NB'; got 'W'"),
        ("N/NB/B", r"the wind part must be 'W' or 'NW'; got 'B'"),
        (3, r"case must be a string NOISE/BIAS/WIND such as 'N/NB/W'; got 3"),
    ],
)
def test_bad_case_names(text, message):
    with pytest.raises(InvalidValueError, match=message):
        parse_case(text)


def test_case_fields_must_be_bool():
    with pytest.raises(InvalidValueError, match=r"EstimatorCase.bias must be a bool; got 1"):
        EstimatorCase(noise=True, bias=1, wind=False)  # type: ignore[arg-type]
    assert EstimatorCase(noise=np.bool_(True), bias=False, wind=False).noise is True  # type: ignore[arg-type]
