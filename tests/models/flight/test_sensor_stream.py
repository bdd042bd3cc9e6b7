"""The in-flight sensors equal the post-flight sampling of the same record, seed and flags."""

from __future__ import annotations

import numpy as np
import pytest
from test_flight_sensors import make_record

from uavtrack.errors import InvalidValueError
from uavtrack.models.flight.sensor_stream import OnboardSensors
from uavtrack.models.flight.sensors import SensorConfig, simulate_sensors


def _read_all(record, sensors: OnboardSensors):
    imu, gps = [], []
    for k in range(record.size):
        reading, epoch = sensors.read(k, record.t[k], record.q_wxyz[k], record.omega_body[k],
                                      record.specific_force_body[k], record.airspeed[k], record.pos_ned[k],
                                      record.vel_ned[k])
        if reading is not None:
            imu.append(reading)
        if epoch is not None:
            gps.append(epoch)
    return imu, gps


@pytest.mark.parametrize(("noise", "bias", "wind"), [(True, True, True), (False, False, False), (True, False, True)])
def test_in_flight_readings_equal_the_post_flight_sampling(noise, bias, wind) -> None:
    record = make_record(30.0)  # 6001 steps: more than one noise block of every stream
    config = SensorConfig(gps_dropouts=((7.0, 3.0),), gyro_bias_step_s=12.0, pitot_scale=1.05)
    whole = simulate_sensors(record, config=config, noise=noise, bias=bias, wind=wind, seed=11, repetition=2)
    imu, gps = _read_all(record, OnboardSensors(record.dt, config=config, noise=noise, bias=bias, wind=wind,
                                                seed=11, repetition=2, origin=record.origin))
    np.testing.assert_array_equal([r.t for r in imu], whole.imu_t)
    for name, expected in (("gyro", whole.gyro), ("accel", whole.accel), ("mag", whole.mag_field)):
        np.testing.assert_array_equal(np.array([getattr(r, name) for r in imu]), expected, err_msg=name)
    np.testing.assert_array_equal([r.ias for r in imu], whole.ias)
    np.testing.assert_array_equal(np.array([r.bias for r in imu]), whole.bias[whole.imu_index])
    np.testing.assert_array_equal([e.t for e in gps], whole.gps_t)
    assert not any(7.0 <= e.t < 10.0 for e in gps)  # the dropout removed, the later epochs' noise unshifted
    np.testing.assert_array_equal(np.array([e.vel_ned for e in gps]), whole.gps_vel_ned)
    for name, expected in (("lat_deg", whole.lat_deg), ("lon_deg", whole.lon_deg), ("alt_m", whole.alt_m),
                           ("tow", whole.tow), ("fix", whole.fix)):
        np.testing.assert_array_equal([getattr(e, name) for e in gps], expected, err_msg=name)


def test_another_seed_gives_other_noise() -> None:
    record = make_record(2.0)
    first = _read_all(record, OnboardSensors(record.dt, noise=True, bias=True, wind=False, seed=1))[0]
    second = _read_all(record, OnboardSensors(record.dt, noise=True, bias=True, wind=False, seed=2))[0]
    assert not np.allclose(first[5].gyro, second[5].gyro)


@pytest.mark.parametrize(("changes", "message"), [
    ({"record_dt": 0.0}, "record_dt: expected the integration step > 0 s, found 0.0"),
    ({"record_dt": 0.003}, "SensorConfig.imu_rate_hz = 50 Hz must be the record rate"),
    ({"config": {"imu_rate_hz": 50}}, "config: expected a SensorConfig or None, found dict"),
])
def test_bad_arguments_name_themselves(changes, message) -> None:
    arguments = {"record_dt": 0.005, "noise": True, "bias": True, "wind": False, "seed": 0} | changes
    with pytest.raises(InvalidValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        OnboardSensors(**arguments)
