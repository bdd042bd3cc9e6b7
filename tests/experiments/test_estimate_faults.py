"""Issue 13: `uavtrack estimate` on damaged logs, bad options, bad output folders, a full disk, two runs at once.

The damaged logs are small copies made here: SwissLog1 rewritten with scipy.io (its ``IMUtime`` reversed) and
short synthetic logs saved with the project's own ``.npz`` writer (a constant ``imu.t``). Every refusal is
exit 2 with one line that names the channel or option, what was expected and what was found.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

from faults.harness import invoke_with_file_size_limit
from uavtrack._files import FolderLock
from uavtrack.cli import app
from uavtrack.errors import InvalidValueError, LogFormatError
from uavtrack.estimation.logs import read_log, save_flight_log
from uavtrack.estimation.logs.types import ImuStream
from uavtrack.experiments.estimate import run_estimate
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, still

SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"
THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
runner = CliRunner()


def _error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, output
    assert "Traceback" not in output
    return lines[0]


@pytest.fixture(scope="module")
def swiss_variables(data_dir: Path) -> dict:
    mat = scipy.io.loadmat(str(data_dir / SWISS), squeeze_me=True)
    return {k: v for k, v in mat.items() if not k.startswith("__")}


def _still_npz(folder: Path, name: str = "log.npz", duration: float = 20.0, **imu_changes) -> Path:
    log = generate_log(still(duration, (0.0, 0.0, 0.5)), noise=SensorNoise(), rng=np.random.default_rng(11))
    if imu_changes:
        values = {"t": log.imu.t, "gyro": log.imu.gyro, "accel": log.imu.accel, **imu_changes}
        log = dataclasses.replace(log, imu=ImuStream(**values))
    return save_flight_log(log, folder / name)


# ------------------------------------------------------------------------------ fault 2: nothing estimated


def test_reversed_imutime_is_refused_naming_the_channel(swiss_variables: dict, tmp_path: Path) -> None:
    damaged = dict(swiss_variables, IMUtime=swiss_variables["IMUtime"][::-1].copy())
    path = tmp_path / "SwissLog1.mat"
    scipy.io.savemat(str(path), damaged)
    out = tmp_path / "out"
    result = runner.invoke(app, ["estimate", str(path), "--no-figures", "--quiet", "--out", str(out)])
    assert result.exit_code == 2, result.output
    line = _error_line(result.output)
    assert "IMUtime" in line and "no usable IMU samples" in line and "reversed" in line
    assert not (out / "targets.json").exists() and not (out / "attitude.csv").exists()


def test_constant_imu_time_of_an_npz_is_refused(tmp_path: Path) -> None:
    probe = generate_log(still(20.0, (0.0, 0.0, 0.5)), noise=SensorNoise(), rng=np.random.default_rng(11))
    path = _still_npz(tmp_path, t=np.full(probe.imu.t.size, 3.0))
    result = runner.invoke(app, ["estimate", str(path), "--no-figures", "--quiet", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    line = _error_line(result.output)
    assert "imu.t" in line and "constant" in line and "init_s = 10 s" in line


def test_a_log_shorter_than_the_initialization_is_refused(tmp_path: Path) -> None:
    path = _still_npz(tmp_path, duration=6.0)
    with pytest.raises(LogFormatError, match=r"imu\.t: too few IMU samples for the initialization.*spanning 6 s"):
        run_estimate(path, backend="numpy")


def test_a_log_where_mode_1_never_ends_is_refused(tmp_path: Path) -> None:
    """30 s with a gyro far noisier than the stillness limit: mode 1 restarts to the end, nothing is estimated."""
    log = generate_log(still(30.0, (0.0, 0.0, 0.5)), noise=SensorNoise(sigma_gyro=0.2),
                       rng=np.random.default_rng(5))
    path = save_flight_log(log, tmp_path / "shaky.npz")
    with pytest.raises(LogFormatError, match=r"nothing estimated: the filter stayed in mode 1"):
        run_estimate(path, backend="numpy")


# --------------------------------------------------------------------------------------- weak messages


@pytest.mark.parametrize(("option", "value", "allowed"), [
    ("--variant", "bogus", "one of additive, mekf"),
    ("--preset", "nope", "one of thesis, ref42"),
    ("--targets", "thorr", "one of auto, thor, swisslog1, generic"),
])
def test_bad_choice_options_give_one_line(tmp_path: Path, option: str, value: str, allowed: str) -> None:
    path = _still_npz(tmp_path)
    result = runner.invoke(app, ["estimate", str(path), option, value, "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    line = _error_line(result.output)
    assert option in line and allowed in line and repr(value) in line
    assert "pydantic" not in result.output and "validation error" not in result.output


def test_a_directory_as_log_says_it_is_a_directory(tmp_path: Path) -> None:
    result = runner.invoke(app, ["estimate", str(tmp_path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "is a directory" in _error_line(result.output)


def test_drop_gps_outside_the_log_is_refused_naming_the_span(tmp_path: Path) -> None:
    path = _still_npz(tmp_path)
    with pytest.raises(InvalidValueError, match=r"--drop-gps 900:960: removes no GPS epoch; .* span 0-\d"):
        run_estimate(path, backend="numpy", drop_gps=[(900.0, 960.0)])


def test_swisslog1_under_another_name_keeps_its_targets(data_dir: Path, tmp_path: Path) -> None:
    copy = tmp_path / "flight_2014.mat"
    shutil.copyfile(data_dir / SWISS, copy)
    result = runner.invoke(app, ["estimate", str(copy), "--no-figures", "--quiet", "--backend", "numpy",
                                 "--out", str(tmp_path / "o")])
    assert result.exit_code in (0, 1), result.output
    ids = {t["id"] for t in json.loads((tmp_path / "o" / "targets.json").read_text())}
    assert {"S1.finite", "S2.init_degraded", "S3.takeoff", "S4.final_mode"} <= ids
    meta = json.loads((tmp_path / "o" / "meta.json").read_text())
    assert meta["config"]["targets"] == "swisslog1"


def test_swisslog1_is_recognized_by_its_signature_when_its_bytes_changed(swiss_variables: dict,
                                                                          tmp_path: Path) -> None:
    from uavtrack.experiments.estimate.targets import is_swisslog1

    path = tmp_path / "renamed.mat"
    scipy.io.savemat(str(path), swiss_variables)  # same content, other bytes: the sha256 differs
    with pytest.warns(UserWarning, match="radians"):
        log = read_log(path)
    assert is_swisslog1(log)
    other = dataclasses.replace(log, meta={**log.meta, "harness": {**log.meta["harness"], "endTime": 50.0}})
    assert not is_swisslog1(other)


def test_targets_option_names_the_table(tmp_path: Path) -> None:
    path = _still_npz(tmp_path)
    run = run_estimate(path, backend="numpy", targets="swisslog1")
    assert run.target_set == "swisslog1" and run.targets[0].id == "S1.finite"
    with pytest.raises(InvalidValueError, match=r"--targets thor: .* this log is uavtrack-npz"):
        run_estimate(path, backend="numpy", targets="thor")


# ------------------------------------------------------------------------------ the hard-iron fit window


@pytest.fixture(scope="module")
def short_thor(data_dir: Path, tmp_path_factory) -> Path:
    """Thor flight 75 cut to its first 200 s: the default fit window (213-380 s) lies outside it."""
    mat = scipy.io.loadmat(str(data_dir / THOR), struct_as_record=False, squeeze_me=True)
    data = mat["flight_data"]
    keep = data.time < 200.0
    fields = {name: (np.asarray(getattr(data, name))[keep] if np.size(getattr(data, name)) == keep.size
                     else getattr(data, name)) for name in data._fieldnames}
    info = {name: getattr(mat["flight_info"], name) for name in mat["flight_info"]._fieldnames}
    path = tmp_path_factory.mktemp("thor") / "thor_short.mat"
    scipy.io.savemat(str(path), {"flight_data": fields, "flight_info": info})
    return path


def test_a_fit_window_outside_the_log_names_the_window_the_span_and_the_option(short_thor: Path,
                                                                              tmp_path: Path) -> None:
    result = runner.invoke(app, ["estimate", str(short_thor), "--no-figures", "--quiet", "--out", str(tmp_path)])
    assert result.exit_code == 2, result.output
    line = _error_line(result.output)
    assert "213-380 s" in line and "spans 0.021-199.9" in line and "--fit-window" in line


def test_fit_window_option_moves_the_fit_and_meta_records_it(short_thor: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["estimate", str(short_thor), "--fit-window", "30:190", "--no-figures", "--quiet",
                                 "--backend", "numpy", "--out", str(tmp_path)])
    assert result.exit_code in (0, 1), result.output  # the short log fails the flight targets, it was scored
    fit = json.loads((tmp_path / "meta.json").read_text())["config"]["hard_iron"]
    assert fit["window_s"] == [30.0, 190.0] and fit["samples"] > 1000 and len(fit["offset_G"]) == 3
    assert 0.22 <= fit["radius_G"] <= 0.67 and fit["problem"] is None
    bad = runner.invoke(app, ["estimate", str(short_thor), "--fit-window", "190:30", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "--fit-window" in _error_line(bad.output)


def test_fit_window_is_refused_for_a_format_without_a_fit(tmp_path: Path) -> None:
    path = _still_npz(tmp_path)
    with pytest.raises(InvalidValueError, match="--fit-window: applies to UMN Thor logs"):
        run_estimate(path, fit_window=(1.0, 5.0))


def test_a_magnetometer_spike_warns_and_is_recorded(short_thor: Path, tmp_path: Path) -> None:
    mat = scipy.io.loadmat(str(short_thor), struct_as_record=False, squeeze_me=True)
    data = mat["flight_data"]
    fields = {name: getattr(data, name) for name in data._fieldnames}
    spike = (data.time >= 100.0) & (data.time < 130.0)
    for name in ("hx", "hy", "hz"):
        fields[name] = np.where(spike, 10.0 * fields[name], fields[name])
    info = {name: getattr(mat["flight_info"], name) for name in mat["flight_info"]._fieldnames}
    path = tmp_path / "spike.mat"
    scipy.io.savemat(str(path), {"flight_data": fields, "flight_info": info})
    out = tmp_path / "o"
    result = runner.invoke(app, ["estimate", str(path), "--fit-window", "30:190", "--no-figures", "--quiet",
                                 "--backend", "numpy", "--out", str(out)])
    assert result.exit_code in (0, 1), result.output
    warning = [line for line in result.output.splitlines() if line.startswith("warning: hard-iron fit")]
    assert len(warning) == 1 and "outside the Earth field range" in warning[0], result.output
    fit = json.loads((out / "meta.json").read_text())["config"]["hard_iron"]
    assert fit["radius_G"] > 1.0 and "radius" in fit["problem"]


# ----------------------------------------------------------------------- output folder, full disk, lock


def test_out_that_is_a_file_is_refused_before_reading_the_log(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "below"):
        result = runner.invoke(app, ["estimate", str(tmp_path / "missing.mat"), "--out", str(out)])
        assert result.exit_code == 2
        line = _error_line(result.output)
        assert "--out" in line and "missing.mat" not in line  # the folder is checked first


def test_a_second_run_on_the_same_out_is_refused_naming_the_pid(tmp_path: Path) -> None:
    path = _still_npz(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    with FolderLock(out, "estimate"):
        result = runner.invoke(app, ["estimate", str(path), "--no-figures", "--quiet", "--out", str(out)])
    assert result.exit_code == 2
    line = _error_line(result.output)
    assert f"pid {os.getpid()}" in line and "in use" in line
    assert not (out / "attitude.csv").exists()
    again = runner.invoke(app, ["estimate", str(path), "--no-figures", "--quiet", "--out", str(out)])
    assert again.exit_code in (0, 1), again.output  # the lock went with its holder


def test_a_full_disk_leaves_no_attitude_csv_cut_mid_row(tmp_path: Path) -> None:
    """A file-size limit (EFBIG, as a full disk gives ENOSPC) while attitude.csv is written: one line, exit 2."""
    path = _still_npz(tmp_path, duration=30.0)
    out = tmp_path / "o"
    done = invoke_with_file_size_limit(["estimate", str(path), "--no-figures", "--quiet", "--backend", "numpy",
                                        "--out", str(out)], 40_000, tmp_path)
    assert done.exit_code == 2, done.stdout + done.stderr
    line = _error_line(done.stderr)
    assert "attitude.csv" in line and "File too large" in line
    assert not (out / "attitude.csv").exists()
    assert [p.name for p in out.iterdir() if p.name.startswith(".attitude")] == []  # no temporary left
