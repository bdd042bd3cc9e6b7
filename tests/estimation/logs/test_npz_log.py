"""The ``.npz`` + JSON sidecar flight-log format of ``uavtrack fly`` (docs/theory/nonlinear-flight.md, output).

Bitwise round trips of every stream (optional streams absent too), detection by content and ``read_log``,
the errors for foreign, corrupt and mismatched files, and an end-to-end run: a simulated flight through
the sensor models, saved, read back with ``read_log`` and estimated by the attitude EKF like a real log.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from uavtrack.conventions import DEG, quaternion_to_euler, wrap_angle
from uavtrack.errors import InvalidValueError, LogFormatError
from uavtrack.estimation.attitude import AttitudeEKFConfig, run_attitude_ekf
from uavtrack.estimation.logs import (
    FORMATS,
    NPZ_FORMAT,
    AirStream,
    FlightLog,
    GpsStream,
    ImuStream,
    MagStream,
    ReferenceStream,
    ThrottleStream,
    TimedChannel,
    TruthStream,
    detect_format,
    read_log,
    read_npz_log,
    save_flight_log,
    sidecar_path,
)
from uavtrack.estimation.logs.npz import FORMAT_VERSION, MARKER_KEY
from uavtrack.models.flight.sensors import FlightTruthRecord
from uavtrack.sim.logs.flight_log import sensor_log
from uavtrack.sim.logs.kinematic_flight import GPS_ORIGIN, generate_log, thesis_flight

STREAMS = ("imu", "mag", "gps", "air", "throttle", "reference", "truth")


def full_log(seed: int = 0) -> FlightLog:
    """A log with every stream and optional field, NaNs, signed zeros, extras of several shapes."""
    rng = np.random.default_rng(seed)
    t = np.arange(50) * 0.02
    g = np.arange(5) * 0.25
    gyro = rng.normal(size=(50, 3))
    gyro[3, 1] = -0.0
    gyro[4, 2] = np.nan
    tow = 345600.0 + g
    tow[2] = np.nan
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return FlightLog(
        imu=ImuStream(t, gyro, rng.normal(size=(50, 3))),
        mag=MagStream(t[::2], rng.normal(size=(25, 3)), "mG"),
        gps=GpsStream(g, 44.7 + rng.normal(size=5) * 1e-6, -93.0 + rng.normal(size=5) * 1e-6, 300 + rng.normal(size=5),
                      rng.normal(size=(5, 3)), tow=tow, fix=np.array([3.0, 3.0, 2.0, np.nan, 3.0])),
        air=AirStream(t, rng.normal(17, 1, 50), "TAS", aoa=rng.normal(size=50), aos=rng.normal(size=50)),
        throttle=ThrottleStream(t, rng.uniform(size=50)),
        reference=ReferenceStream(t, q, rng.uniform(size=50) > 0.3, "onboard"),
        truth=TruthStream(t, q, rng.normal(size=(50, 3)), rng.normal(size=(50, 3)), rng.normal(size=(50, 3)),
                          rng.normal(size=(50, 3)), rng.uniform(10, 20, 50), rng.uniform(size=50) > 0.5),
        extras={
            "cmd_aileron": TimedChannel(t[::5], rng.normal(size=10)),
            "matrix channel": TimedChannel(t[::10], rng.normal(size=(5, 2, 3))),
            "empty": TimedChannel(np.zeros(0), np.zeros(0)),
        },
        events={"liftoff": 0.3, "touchdown": 0.1 + 0.2, "stop": 0.98},
        meta={"source": "uavtrack fly", "seed": 3, "case": "N/B/W", "nested": {"sigmas": [0.1, 1e-300, -0.0]},
              "bias_step_time": None, "declination_deg": 0.0, "notes": "unicode ° ok"},
    )


def minimal_log() -> FlightLog:
    t = np.arange(4) * 0.02
    return FlightLog(imu=ImuStream(t, np.zeros((4, 3)), np.zeros((4, 3))), mag=MagStream(t, np.ones((4, 3))),
                     gps=GpsStream(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, 3))),
                     air=AirStream(t, np.ones(4)))


def assert_bitwise_equal(a: np.ndarray, b: np.ndarray, where: str) -> None:
    assert a.dtype == b.dtype and a.shape == b.shape, where
    assert a.tobytes() == b.tobytes(), where


def assert_logs_identical(read: FlightLog, saved: FlightLog) -> None:
    for stream in STREAMS:
        ours, theirs = getattr(read, stream), getattr(saved, stream)
        assert (ours is None) == (theirs is None), stream
        if theirs is None:
            continue
        assert type(ours) is type(theirs), stream
        for name, value in vars(theirs).items():
            other = getattr(ours, name)
            if isinstance(value, np.ndarray):
                assert_bitwise_equal(other, value, f"{stream}.{name}")
                assert not other.flags.writeable, f"{stream}.{name}"
            else:
                assert other == value, f"{stream}.{name}"
    assert list(read.extras) == list(saved.extras)
    for name, channel in saved.extras.items():
        assert_bitwise_equal(read.extras[name].t, channel.t, f"extras[{name}].t")
        assert_bitwise_equal(read.extras[name].value, channel.value, f"extras[{name}].value")
    assert read.events == saved.events and list(read.events) == list(saved.events)
    assert read.meta == saved.meta


# ------------------------------------------------------------------------------------------ round trip


def test_round_trip_is_bitwise_for_every_stream(tmp_path: Path):
    log = full_log()
    path = save_flight_log(log, tmp_path / "flight.npz")
    assert path == tmp_path / "flight.npz" and sidecar_path(path) == tmp_path / "flight.json"
    assert sidecar_path(path).is_file()
    read = read_npz_log(path)
    assert_logs_identical(read, log)
    assert np.isnan(read.imu.gyro[4, 2]) and np.signbit(read.imu.gyro[3, 1])
    assert read.reference is not None and read.reference.valid.dtype == bool
    assert read.mag.unit == "mG" and read.air is not None and read.air.kind == "TAS"
    assert read.extras["matrix channel"].value.shape == (5, 2, 3)


def test_round_trip_with_optional_streams_absent(tmp_path: Path):
    log = minimal_log()
    read = read_npz_log(save_flight_log(log, tmp_path / "min.npz"))
    assert_logs_identical(read, log)
    assert read.throttle is None and read.reference is None and read.truth is None and read.extras == {}
    assert read.air is not None and read.air.aoa is None and read.air.aos is None
    header = json.loads(sidecar_path(tmp_path / "min.npz").read_text())
    assert set(header["streams"]) == {"imu", "mag", "gps", "air"}
    assert header["streams"]["air"] == ["t", "speed"]
    with np.load(tmp_path / "min.npz") as archive:
        assert "throttle.t" not in archive.files and "air.aoa" not in archive.files


def test_sidecar_contents(tmp_path: Path):
    log = full_log()
    path = save_flight_log(log, tmp_path / "sub" / "dir" / "f.npz")
    header = json.loads(sidecar_path(path).read_text())
    assert header["format"] == NPZ_FORMAT == "uavtrack-npz" and header["version"] == FORMAT_VERSION == 1
    assert header["npz"] == "f.npz" and len(header["npz_sha256"]) == 64
    assert header["extras"] == ["cmd_aileron", "matrix channel", "empty"]
    assert header["events"] == log.events and header["meta"] == log.meta
    assert header["strings"] == {"mag.unit": "mG", "air.kind": "TAS", "reference.label": "onboard"}
    assert header["streams"]["truth"] == ["t", "q_wxyz", "bias", "wind_ned", "pos_ned", "vel_ned", "airspeed",
                                          "on_ground"]
    with np.load(path) as archive:
        assert str(archive[MARKER_KEY][()]) == "uavtrack-npz 1"


def test_numpy_scalars_in_meta_are_saved_as_numbers(tmp_path: Path):
    log = minimal_log()
    log = FlightLog(imu=log.imu, mag=log.mag, gps=log.gps, meta={"seed": np.int64(4), "x": np.float32(0.5),
                                                                 "v": np.arange(3)})
    read = read_npz_log(save_flight_log(log, tmp_path / "m.npz"))
    assert read.meta == {"seed": 4, "x": 0.5, "v": [0, 1, 2]}


# ------------------------------------------------------------------------------------ detect and read_log


def test_detect_format_and_read_log(tmp_path: Path):
    log = full_log(1)
    path = save_flight_log(log, tmp_path / "fly.npz")
    assert detect_format(path) == "uavtrack-npz"
    assert FORMATS["uavtrack-npz"] is read_npz_log
    assert_logs_identical(read_log(path), log)
    assert_logs_identical(read_log(str(path), format="uavtrack-npz"), log)


def test_foreign_npz_is_refused(tmp_path: Path):
    path = tmp_path / "other.npz"
    np.savez(path, t=np.zeros(3), x=np.ones(2))
    for call in (detect_format, read_log, read_npz_log):
        with pytest.raises(LogFormatError, match=r"a \.npz file that is not a uavtrack fly log: no __uavtrack_format__ "
                                                 r"entry \(found arrays t, x\)"):
            call(path)


def test_missing_sidecar(tmp_path: Path):
    path = save_flight_log(minimal_log(), tmp_path / "lonely.npz")
    sidecar_path(path).unlink()
    expected = r"lonely\.npz: a uavtrack-npz log needs its JSON sidecar lonely\.json; not found"
    for call in (detect_format, read_log, read_npz_log):
        with pytest.raises(LogFormatError, match=expected):
            call(path)


def _edit_sidecar(path: Path, **changes: object) -> None:
    sidecar = sidecar_path(path)
    header = json.loads(sidecar.read_text())
    header.update(changes)
    sidecar.write_text(json.dumps(header))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"version": 2}, r"expected uavtrack-npz version 1, found version 2"),
        ({"version": None}, r"expected uavtrack-npz version 1, found version None"),
        ({"format": "something"}, r"expected format 'uavtrack-npz', found 'something'"),
        ({"streams": []}, r"expected 'streams' as a JSON dict, found \[\]"),
        ({"meta": 3}, r"expected 'meta' as a JSON dict, found 3"),
    ],
)
def test_wrong_sidecar_header(tmp_path: Path, changes, message):
    path = save_flight_log(minimal_log(), tmp_path / "v.npz")
    _edit_sidecar(path, **changes)
    for call in (detect_format, read_npz_log):
        with pytest.raises(LogFormatError, match=message):
            call(path)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"streams": {"imu": ["t", "gyro", "accel"], "mag": ["t", "field"]}}, r"required streams gps are missing"),
        ({"streams": {"imu": ["t", "gyro"], "mag": ["t", "field"], "gps": []}}, r"stream 'imu' lacks the fields accel"),
        ({"streams": {"imu": ["t", "gyro", "accel"], "mag": ["t", "field"], "gps": ["t", "lat_deg", "lon_deg",
                      "alt_m", "vel_ned"], "wind": ["t"]}}, r"unknown streams wind"),
        ({"extras": ["ghost"]}, r"the sidecar lists the array 'extras\.0\.t', which the archive lacks"),
        ({"events": {"liftoff": "soon"}}, r"expected events as name -> time in s"),
    ],
)
def test_inconsistent_sidecar_streams(tmp_path: Path, changes, message):
    path = save_flight_log(minimal_log(), tmp_path / "s.npz")
    _edit_sidecar(path, **changes)
    with pytest.raises(LogFormatError, match=message):
        read_npz_log(path)


def test_sidecar_that_is_not_json(tmp_path: Path):
    path = save_flight_log(minimal_log(), tmp_path / "j.npz")
    sidecar_path(path).write_text("{not json")
    with pytest.raises(LogFormatError, match=r"j\.json: expected the JSON sidecar of j\.npz, could not parse it"):
        read_log(path)
    sidecar_path(path).write_text("[1, 2]")
    with pytest.raises(LogFormatError, match=r"j\.json: expected a JSON object, found list"):
        read_log(path)


def test_wrong_marker_version(tmp_path: Path):
    path = save_flight_log(minimal_log(), tmp_path / "m.npz")
    with np.load(path) as archive:
        arrays = {name: archive[name] for name in archive.files}
    arrays[MARKER_KEY] = np.array("uavtrack-npz 7")
    np.savez_compressed(path, **arrays)
    with pytest.raises(LogFormatError, match=r"expected the archive marker 'uavtrack-npz 1', found 'uavtrack-npz 7'"):
        detect_format(path)


def test_corrupt_archive(tmp_path: Path):
    path = save_flight_log(full_log(), tmp_path / "c.npz")
    data = bytearray(path.read_bytes())
    path.write_bytes(bytes(data[: len(data) // 2]))
    expected = r"c\.npz: expected a NumPy \.npz archive \(uavtrack-npz\), could not open"
    with pytest.raises(LogFormatError, match=expected):
        read_log(path)
    path.write_bytes(b"garbage, not a zip file at all")
    with pytest.raises(LogFormatError, match=r"not a NumPy \.npz archive"):
        detect_format(path)


def test_archive_changed_after_saving(tmp_path: Path):
    """A sidecar whose SHA-256 is not the archive's: the pair does not belong together."""
    path = save_flight_log(full_log(), tmp_path / "a.npz")
    sidecar = sidecar_path(path).read_text()
    save_flight_log(full_log(seed=5), path)
    sidecar_path(path).write_text(sidecar)
    expected = r"a\.json: the sidecar does not belong to a\.npz \(its npz_sha256 differs"
    with pytest.raises(LogFormatError, match=expected):
        read_npz_log(path)


def test_missing_file(tmp_path: Path):
    with pytest.raises(LogFormatError, match=r"absent\.npz: no such flight-log file"):
        read_npz_log(tmp_path / "absent.npz")


def test_bad_save_arguments(tmp_path: Path):
    with pytest.raises(InvalidValueError, match=r"log must be a FlightLog; got dict"):
        save_flight_log({}, tmp_path / "x.npz")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match=r"path must name a \.npz file .*got '.*x\.npy'"):
        save_flight_log(minimal_log(), tmp_path / "x.npy")
    bad = FlightLog(imu=minimal_log().imu, mag=minimal_log().mag, gps=minimal_log().gps, meta={"f": object()})
    with pytest.raises(InvalidValueError, match=r"log.meta and log.events must be JSON-serializable"):
        save_flight_log(bad, tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()


# ------------------------------------------------------------------------------------------ end to end


@cache
def _kinematic_record() -> tuple[FlightTruthRecord, dict[str, float], np.ndarray]:
    """The thesis flight of the kinematic generator sampled at 200 Hz, as a simulator truth record."""
    profile = thesis_flight()
    t = np.arange(int(round(profile.t[-1] * 200.0)) + 1) / 200.0
    ideal = generate_log(profile, imu_times=t)  # noiseless, unbiased: gyro = ω, accel = f exactly
    truth = ideal.truth
    assert truth is not None
    record = FlightTruthRecord(
        t=truth.t, pos_ned=truth.pos_ned, vel_ned=truth.vel_ned, q_wxyz=truth.q_wxyz, omega_body=ideal.imu.gyro,
        specific_force_body=ideal.imu.accel, airspeed=truth.airspeed, wind_ned=truth.wind_ned,
        on_ground=truth.on_ground, origin_lat_deg=GPS_ORIGIN[0], origin_lon_deg=GPS_ORIGIN[1],
        origin_alt_m=GPS_ORIGIN[2],
    )
    events = {name: profile.phases[name] for name in ("liftoff", "touchdown", "stop")}
    return record, events, np.interp(t, profile.t, profile.throttle)


def test_fly_log_is_estimated_like_a_real_log(tmp_path: Path):
    """sensor_log -> save -> read_log(auto) -> run_attitude_ekf: the thesis timeline and a small error."""
    record, events, throttle = _kinematic_record()
    log = sensor_log(record, noise=True, bias=True, wind=False, label="N/B/NW", seed=2024, throttle=throttle,
                     events=events, commands={"cmd_throttle": (record.t[::8], throttle[::8])})
    path = save_flight_log(log, tmp_path / "fly" / "log.npz")
    assert detect_format(path) == "uavtrack-npz"
    read = read_log(path)
    assert_logs_identical(read, log)
    result = run_attitude_ekf(read, AttitudeEKFConfig(), backend="numpy")
    switches = [(event.from_mode, event.to_mode, event.reason) for event in result.events]
    assert switches == [(1, 2, "init_complete"), (2, 3, "takeoff"), (3, 5, "landing")]
    init, takeoff, landing = result.events
    assert takeoff.t < events["liftoff"] and landing.t > events["touchdown"]
    assert read.reference is not None and read.reference.label == "truth"
    truth = quaternion_to_euler(read.reference.q_wxyz[np.searchsorted(read.reference.t, result.t)])
    error = wrap_angle(result.euler - truth)[result.t >= init.t]
    rms = np.sqrt(np.mean(error**2, axis=0)) / DEG
    assert np.all(np.isfinite(rms)) and rms[0] < 1.0 and rms[1] < 1.0 and rms[2] < 3.0, rms
    # the gyro bias of case B is found
    np.testing.assert_allclose(result.bias[-1], (0.010, 0.008, 0.011), atol=0.002)
