"""Format detection by content and read_log dispatch (``uavtrack estimate --format auto``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from uavtrack.errors import LogFormatError
from uavtrack.estimation.logs import FORMATS, detect_format, read_log


def _mat(path: Path, **variables: object) -> Path:
    scipy.io.savemat(str(path), variables)
    return path


@pytest.mark.parametrize(
    ("variables", "expected"),
    [
        ({"flight_data": {"time": np.zeros(3)}, "flight_info": {"aircraft": "thor"}}, "thor"),
        ({"IMUtime": np.zeros(3), "angRate": np.zeros((3, 3)), "accel": np.zeros((3, 3))}, "inertialnav"),
        ({"IMU": np.zeros((3, 2)), "IMU_label": np.array(["LineNo", "TimeMS"], dtype=object)}, "apm-mat"),
    ],
)
def test_mat_layouts(tmp_path: Path, variables: dict[str, object], expected: str) -> None:
    assert detect_format(_mat(tmp_path / "log.mat", **variables)) == expected


def test_ulg_by_name_and_by_magic(tmp_path: Path) -> None:
    named = tmp_path / "log.ulg"
    named.write_bytes(b"")
    assert detect_format(named) == "ulog"
    magic = tmp_path / "log.bin"
    magic.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8))
    assert detect_format(magic) == "ulog"


def test_real_logs(data_dir: Path) -> None:
    thor_name = "thor_flight75_WaypointTracker_150squareWaypointNew_2012_10_10.mat"
    thor = data_dir / "flightlogs" / "umn_thor_flt75" / thor_name
    swiss = data_dir / "flightlogs" / "px4_fixedwing_swisslog1" / "SwissLog1.mat"
    if not (thor.is_file() and swiss.is_file()):
        pytest.skip("flight logs not present")
    assert detect_format(thor) == "thor"
    assert detect_format(swiss) == "inertialnav"


def test_unknown_mat_says_what_was_looked_for(tmp_path: Path) -> None:
    path = _mat(tmp_path / "other.mat", flight_data={"time": np.zeros(3)}, IMU=np.zeros(3))
    with pytest.raises(LogFormatError, match=r"looked for flight_data and flight_info \(thor\).*IMUtime and angRate"):
        detect_format(path)
    with pytest.raises(LogFormatError, match=r"found variables IMU, flight_data"):
        detect_format(path)


def test_not_a_log(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("hello")
    with pytest.raises(LogFormatError, match=r"not a known flight log.*not readable as a MATLAB v5 file"):
        detect_format(path)


def test_npz_that_is_not_a_fly_log(tmp_path: Path) -> None:
    path = tmp_path / "fly.npz"
    np.savez(path, t=np.zeros(3))
    with pytest.raises(LogFormatError, match=r"a \.npz file that is not a uavtrack fly log"):
        detect_format(path)
    with pytest.raises(LogFormatError, match=r"\.npz"):
        read_log(path)


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    path = tmp_path / "absent.mat"
    with pytest.raises(LogFormatError, match=r"absent\.mat: no such flight-log file"):
        detect_format(path)
    with pytest.raises(LogFormatError, match="no such flight-log file"):
        read_log(path, format="apm-mat")


def test_unknown_format_name(tmp_path: Path) -> None:
    path = _mat(tmp_path / "log.mat", IMUtime=np.zeros(3), angRate=np.zeros((3, 3)))
    expected = r"expected 'auto' or one of thor, inertialnav, apm-mat, ulog, uavtrack-npz, found 'csv'"
    with pytest.raises(LogFormatError, match=expected):
        read_log(path, format="csv")
    assert set(FORMATS) == {"thor", "inertialnav", "apm-mat", "ulog", "uavtrack-npz"}


def test_explicit_format_overrides_detection(tmp_path: Path) -> None:
    path = _mat(tmp_path / "log.mat", IMUtime=np.zeros(3), angRate=np.zeros((3, 3)))
    with pytest.raises(LogFormatError, match=r"missing table IMU"):
        read_log(path, format="apm-mat")
