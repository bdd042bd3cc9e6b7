"""Issue 13: the log readers on damaged and wrong inputs, and the hard-iron fit's checks.

Each case is a small copy of a real log (or a few bytes written here); each message must name the file and
say what is wrong: a directory, a file that is no .npz archive, a truncated MATLAB file, a hard-iron fit
window outside the log, a magnetometer disturbed in the fit window.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import (
    detect_format,
    prepare_thor,
    read_inertialnav_mat,
    read_log,
    read_umn_thor,
    save_flight_log,
)
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, still

THOR = "flightlogs/umn_thor_flt75/thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
SWISS = "flightlogs/px4_fixedwing_swisslog1/SwissLog1.mat"


@pytest.fixture(scope="module")
def thor_raw(data_dir: Path):
    return read_umn_thor(data_dir / THOR)


def test_a_directory_is_reported_as_a_directory(tmp_path: Path) -> None:
    folder = tmp_path / "logs.mat"
    folder.mkdir()
    for call in (detect_format, read_log, read_inertialnav_mat):
        with pytest.raises(LogFormatError, match="is a directory") as caught:
            call(folder)
        assert "no such" not in str(caught.value)


def test_missing_file_still_says_no_such_file(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_log(tmp_path / "absent.mat")


@pytest.mark.parametrize("content", [b"hello, not an archive\n", b"", b"\x93NUMPY\x01\x00"])
def test_a_file_that_is_not_an_npz_gets_no_pickle_hint(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "flight.npz"
    path.write_bytes(content)
    with pytest.raises(LogFormatError, match=r"not a NumPy \.npz archive") as caught:
        read_log(path)
    text = str(caught.value)
    assert "pickle" not in text and str(path) in text


def test_a_truncated_npz_is_called_damaged(tmp_path: Path) -> None:
    log = generate_log(still(2.0, (0.0, 0.0, 0.0)), noise=SensorNoise(), rng=np.random.default_rng(1))
    path = save_flight_log(log, tmp_path / "log.npz")
    path.write_bytes(path.read_bytes()[:300])
    with pytest.raises(LogFormatError, match="truncated or damaged"):
        read_log(path)


@pytest.mark.parametrize(("log", "keep"), [(SWISS, 300_000), (THOR, 1_000_000), (SWISS, 100)])
def test_truncated_mat_is_reported_as_truncated(data_dir: Path, tmp_path: Path, log: str, keep: int) -> None:
    path = tmp_path / "cut.mat"
    from uavtrack.estimation.logs.utils import mat_truncation

    path.write_bytes((data_dir / log).read_bytes()[:keep])
    assert mat_truncation(path) is not None
    with pytest.raises(LogFormatError, match="truncated") as caught:
        read_log(path)
    assert "no known layout" not in str(caught.value)
    with pytest.raises(LogFormatError, match="truncated"):
        read_log(path, "thor" if log == THOR else "inertialnav")


def test_complete_mat_files_are_not_called_truncated(data_dir: Path) -> None:
    from uavtrack.estimation.logs.utils import mat_truncation

    assert mat_truncation(data_dir / SWISS) is None
    assert mat_truncation(data_dir / THOR) is None


def test_a_fit_window_the_log_does_not_cover_names_the_window_and_the_span(thor_raw) -> None:
    short = dataclasses.replace(thor_raw, mag=dataclasses.replace(
        thor_raw.mag, t=thor_raw.mag.t[thor_raw.mag.t < 200.0],
        field=thor_raw.mag.field[thor_raw.mag.t < 200.0]))
    with pytest.raises(LogFormatError) as caught:
        prepare_thor(short)
    text = str(caught.value)
    assert "213-380 s" in text and "found 0" in text and "spans 0.021-199.9" in text
    assert "widen" not in text
    # a window inside the log works
    prepared = prepare_thor(short, fit_window=(100.0, 199.0))
    assert prepared.meta["fit_window"] == [100.0, 199.0]


def test_a_magnetometer_spike_in_the_fit_window_warns_with_the_numbers(thor_raw) -> None:
    from uavtrack.estimation.logs import HardIronFitWarning

    field = np.array(thor_raw.mag.field)
    spike = (thor_raw.mag.t >= 250.0) & (thor_raw.mag.t < 280.0)
    field[spike] *= 10.0
    spiked = dataclasses.replace(thor_raw, mag=dataclasses.replace(thor_raw.mag, field=field))
    with pytest.warns(HardIronFitWarning, match=r"radius [45]\.\d{3} G outside the Earth field range 0\.22-0\.67 G"):
        prepared = prepare_thor(spiked)
    assert prepared.meta["hard_iron_radius"] > 4.0
    assert "radius" in prepared.meta["hard_iron_problem"]


def test_the_undisturbed_thor_fit_passes_its_check_silently(thor_raw) -> None:
    from uavtrack.estimation.logs import HardIronFitWarning

    with warnings.catch_warnings():
        warnings.simplefilter("error", HardIronFitWarning)
        prepared = prepare_thor(thor_raw)
    assert prepared.meta["hard_iron_problem"] is None
    assert 0.22 <= prepared.meta["hard_iron_radius"] <= 0.67


def test_hard_iron_fit_problem_units_and_residual() -> None:
    from uavtrack.estimation.logs.utils import hard_iron_fit_problem

    assert hard_iron_fit_problem(540.0, 11.0, "mG") is None
    assert hard_iron_fit_problem(54.0, 1.1, "uT") is None
    assert "RMS residual 0.200 G" in (hard_iron_fit_problem(0.5, 0.2, "G") or "")
    assert hard_iron_fit_problem(9.0, 9.0, "counts") is None  # unknown unit: no check


def test_save_flight_log_leaves_no_partial_archive_on_a_failed_write(tmp_path: Path, monkeypatch) -> None:
    """A disk that fills while the archive is written: no log.npz that looks complete, no temporary left."""
    import errno

    from uavtrack.errors import OutputPathError

    log = generate_log(still(2.0, (0.0, 0.0, 0.0)), noise=SensorNoise(), rng=np.random.default_rng(2))

    def full_disk(handle, **arrays) -> None:
        handle.write(b"PK\x03\x04 part of an archive")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full_disk)
    with pytest.raises(OutputPathError, match=r"log\.npz: No space left on device"):
        save_flight_log(log, tmp_path / "log.npz")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    save_flight_log(log, tmp_path / "log.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.json", "log.npz"]
