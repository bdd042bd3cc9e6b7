"""SampleAligner: readings fed as they arrive are attached as prepare_samples attaches a whole log."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from flights import thesis_log

from uavtrack.estimation.attitude.aligner import SampleAligner, gps_code
from uavtrack.estimation.attitude.samples import gps_validity, prepare_samples
from uavtrack.estimation.logs.types import FlightLog, MagStream


def _fed(log: FlightLog, delay: float) -> list:
    """Every IMU instant's StepSample, each reading added once its own time stamp has passed."""
    aligner = SampleAligner(delay)
    streams = [("mag", log.mag.t, lambda i: aligner.add_mag(log.mag.t[i], log.mag.field[i])),
               ("gps", log.gps.t, lambda i: aligner.add_gps(log.gps.t[i], log.gps.lat_deg[i], log.gps.lon_deg[i],
                                                          log.gps.alt_m[i], log.gps.vel_ned[i],
                                                          math.nan if log.gps.fix is None else log.gps.fix[i]))]
    if log.air is not None:
        sideslip = log.air.aos if log.air.aos is not None else np.full(log.air.t.size, np.nan)
        streams.append(("air", log.air.t, lambda i: aligner.add_air(log.air.t[i], log.air.speed[i], sideslip[i])))
    if log.throttle is not None:
        streams.append(("throttle", log.throttle.t,
                        lambda i: aligner.add_throttle(log.throttle.t[i], log.throttle.value[i])))
    cursor = dict.fromkeys([name for name, _, _ in streams], 0)
    out = []
    for k, t in enumerate(log.imu.t):
        for name, times, add in streams:
            while cursor[name] < times.size and times[cursor[name]] <= t:
                add(cursor[name])
                cursor[name] += 1
        out.append(aligner.sample(t, log.imu.gyro[k], log.imu.accel[k]))
    return out


def _shifted_mag(log: FlightLog) -> FlightLog:
    """Every other magnetometer reading, 7 ms after its IMU instant (so it lands on the next one)."""
    mag = MagStream(log.mag.t[::2] + 0.007, log.mag.field[::2], log.mag.unit)
    return dataclasses.replace(log, mag=mag)


@pytest.mark.parametrize("delay", [0.0, 0.13])
def test_fed_readings_give_the_prepared_rows(delay) -> None:
    log = _shifted_mag(thesis_log())
    prepared = prepare_samples(log, gps_delay_s=delay)
    samples = _fed(log, delay)
    mag = np.array([np.full(3, np.nan) if s.mag is None else s.mag for s in samples])
    np.testing.assert_array_equal([s.mag is not None for s in samples], prepared.mag_new)
    np.testing.assert_array_equal(mag, prepared.mag)
    codes = np.array([0 if s.gps_vel is None else s.gps_code for s in samples])
    np.testing.assert_array_equal(codes, prepared.gps_code)
    assert (codes == 1).sum() > 100  # the flight's epochs are there
    vel = np.array([np.full(3, np.nan) if s.gps_vel is None else s.gps_vel for s in samples])
    np.testing.assert_array_equal(vel, prepared.gps_vel)
    for name in ("ias", "throttle", "sideslip"):
        np.testing.assert_array_equal([getattr(s, name) for s in samples], getattr(prepared, name), err_msg=name)


def test_gps_code_matches_the_whole_log_validity() -> None:
    gps = thesis_log().gps
    lat, lon = gps.lat_deg.copy(), gps.lon_deg.copy()
    lat[5], lon[5] = lat[4], lon[4]  # a frozen receiver
    vel = gps.vel_ned.copy()
    vel[9] = [120.0, 0.0, 0.0]  # implausible speed
    lat[12] = np.nan
    fix = np.full(gps.t.size, 3.0)
    fix[15] = 1.0
    changed = dataclasses.replace(thesis_log(), gps=dataclasses.replace(gps, lat_deg=lat, lon_deg=lon, vel_ned=vel,
                                                                         fix=fix))
    expected = gps_validity(changed)
    previous = None
    got = []
    for i in range(gps.t.size):
        got.append(gps_code(lat[i], lon[i], gps.alt_m[i], vel[i], fix[i], previous))
        previous = (lat[i], lon[i])
    np.testing.assert_array_equal(got, expected)
    assert {int(expected[5]), int(expected[9]), int(expected[12]), int(expected[15])} == {2, 3}


def test_an_epoch_before_the_first_imu_instant_is_dropped_and_two_on_one_instant_keep_the_later() -> None:
    aligner = SampleAligner()
    aligner.add_gps(-0.1, 44.0, -93.0, 0.0, [1.0, 0.0, 0.0])
    first = aligner.sample(0.0, [0, 0, 0], [0, 0, -9.8])
    aligner.add_gps(0.005, 44.0, -93.1, 0.0, [2.0, 0.0, 0.0])
    aligner.add_gps(0.015, 44.0, -93.2, 0.0, [3.0, 0.0, 0.0])
    second = aligner.sample(0.02, [0, 0, 0], [0, 0, -9.8])
    assert first.gps_vel is None
    assert second.gps_vel.tolist() == [3.0, 0.0, 0.0] and second.gps_code == 1


def test_readings_of_the_instant_itself_equal_adding_them_first() -> None:
    queued, direct = SampleAligner(), SampleAligner()
    for k in range(5):
        t = 0.02 * k
        field, ias, throttle = [0.2 + k, 0.0, 0.4], 10.0 + k, 0.1 * k
        for aligner in (queued, direct):
            aligner.add_gps(t - 0.005, 44.0 + 1e-5 * k, -93.0, 0.0, [1.0 + k, 0.0, 0.0])
        queued.add_mag(t, field)
        queued.add_air(t, ias)
        queued.add_throttle(t, throttle)
        a = queued.sample(t, [0, 0, 0], [0, 0, -9.8])
        b = direct.sample(t, [0, 0, 0], [0, 0, -9.8], mag=np.array(field), ias=ias, throttle=throttle)
        assert a.mag.tolist() == b.mag.tolist() and (a.ias, a.throttle) == (b.ias, b.throttle)
        assert math.isnan(a.sideslip) and math.isnan(b.sideslip)
        assert (a.gps_vel is None) == (b.gps_vel is None) and a.gps_code == b.gps_code
