"""Figures of ``uavtrack estimate``: files are written, wind is optional, NaN is tolerated.

See docs/theory/attitude-filters.md.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uavtrack.estimation.attitude.flags import Mode, Sensor, Submode
from uavtrack.estimation.attitude.loop import INNOVATION_COLUMNS
from uavtrack.estimation.attitude.result import AttitudeResult, ModeEvent, WindTrack, innovation_array
from uavtrack.reporting.attitude_plots import write_estimate_figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
N = 400
DT = 0.1
ALL_FIGURES = ("attitude.png", "errors.png", "modes.png", "nis.png", "wind.png")


def _innovations(rng: np.random.Generator, t: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """A few rows per sensor: mag vector (dof 2), gravity (dof 2) and course (dof 1), some rejected."""
    rows = []
    col = {name: j for j, name in enumerate(INNOVATION_COLUMNS)}
    for k in range(0, N, 7):
        m = int(mode[k])
        if m == Mode.INIT:
            continue
        sensors = [(Sensor.MAG_VECTOR, 2)]
        sensors.append((Sensor.COURSE, 1) if m == Mode.AIR_GPS else (Sensor.GRAVITY, 2))
        for sensor, dof in sensors:
            row = np.zeros(len(INNOVATION_COLUMNS))
            nis = float(rng.chisquare(dof)) * (8.0 if k % 70 == 0 else 1.0)
            row[col["t_s"]] = t[k]
            row[col["sensor"]] = sensor.value
            row[col["mode"]] = m
            row[col["submode"]] = Submode.A if sensor is Sensor.COURSE else Submode.NONE
            row[col["dof"]] = dof
            row[col["nu_0"]] = rng.normal()
            row[col["s_0"]] = 1.0
            row[col["nis"]] = nis
            row[col["test_ratio"]] = nis / (13.8 if dof == 2 else 10.8)
            row[col["accepted"]] = float(row[col["test_ratio"]] <= 1.0)
            row[col["recovery"]] = float(k == 210)
            rows.append(row)
    rows.append(np.zeros(len(INNOVATION_COLUMNS)))  # a zero NIS, which the log scale must still show
    rows[-1][col["sensor"]], rows[-1][col["mode"]], rows[-1][col["dof"]] = Sensor.MAG_VECTOR.value, 2, 2
    return innovation_array(np.array(rows))


def _result(rng: np.random.Generator) -> AttitudeResult:
    """Modes 1 -> 2 -> 3 -> 5 with events, NaN Euler angles in mode 1, a wind track that converges."""
    t = np.arange(N) * DT
    mode = np.full(N, int(Mode.INIT))
    mode[50:150] = Mode.GROUND
    mode[150:350] = Mode.AIR_GPS
    mode[350:] = Mode.LANDED
    submode = np.where(mode == Mode.AIR_GPS, int(Submode.B), int(Submode.NONE))
    submode[150:350:10] = Submode.A
    euler = np.column_stack([0.3 * np.sin(0.2 * t), 0.1 * np.cos(0.3 * t), np.mod(0.05 * t * 10, 2 * np.pi) - np.pi])
    euler[mode == Mode.INIT] = np.nan
    sigma = np.column_stack([np.full((N, 3), np.deg2rad(1.0)), np.full((N, 3), 1e-3)])
    wind_on = t >= t[150]
    speed = np.where(wind_on, 4.0 + 0.1 * rng.normal(size=N), np.nan)
    direction = np.where(wind_on, np.pi - 0.2 + 0.01 * t, np.nan)  # crosses the 0/360° seam of "from"
    scale = np.where(wind_on, 1.02, np.nan)
    wind_sigma = np.where(wind_on[:, None], np.array([0.5, np.deg2rad(10.0), 0.02]), np.nan)
    events = (
        ModeEvent(float(t[50]), 1, 2, "init_complete"),
        ModeEvent(float(t[150]), 2, 3, "takeoff"),
        ModeEvent(float(t[350]), 3, 5, "landing"),
    )
    return AttitudeResult(
        label="ekf",
        t=t,
        q_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (N, 1)),
        euler=euler,
        bias=np.zeros((N, 3)),
        sigma=sigma,
        mode=mode,
        submode=submode,
        flags=np.zeros(N, dtype=np.int64),
        wind=WindTrack(speed, direction, scale, wind_sigma, t >= t[300]),
        events=events,
        innovations=_innovations(rng, t, mode),
    )


def _assert_pngs(paths: list[Path], names: tuple[str, ...]) -> None:
    assert sorted(p.name for p in paths) == sorted(names)
    for path in paths:
        assert path.is_file()
        data = path.read_bytes()
        assert len(data) > len(PNG_MAGIC) and data.startswith(PNG_MAGIC), path.name


@pytest.fixture
def result(rng: np.random.Generator) -> AttitudeResult:
    return _result(rng)


def test_all_figures_written(tmp_path: Path, result: AttitudeResult, rng: np.random.Generator) -> None:
    reference = np.asarray(result.euler) + np.deg2rad(0.5) * rng.normal(size=(N, 3))
    reference[:80] = np.nan  # no valid reference at the start
    t_other = np.asarray(result.t)[::2] + 0.01  # another time base: the reference is looked up per sample
    compared = {
        "ref42": (np.asarray(result.t), np.asarray(result.euler) + np.deg2rad(1.0)),
        "ahrs": (t_other, np.asarray(result.euler)[::2] - np.deg2rad(2.0)),
    }
    out = tmp_path / "figures"
    paths = write_estimate_figures(out, result, reference, compared, title="synthetic.mat")
    _assert_pngs(paths, ALL_FIGURES)
    assert all(p.parent == out for p in paths)


def test_wind_figure_skipped_without_wind(tmp_path: Path, result: AttitudeResult) -> None:
    paths = write_estimate_figures(tmp_path, replace(result, wind=None), np.asarray(result.euler), {})
    _assert_pngs(paths, ALL_FIGURES[:4])
    assert not (tmp_path / "wind.png").exists()


def test_wind_figure_skipped_when_wind_never_updates(tmp_path: Path, result: AttitudeResult) -> None:
    assert result.wind is not None
    nan = np.full(N, np.nan)
    silent = WindTrack(nan, nan, nan, np.full((N, 3), np.nan), np.zeros(N, dtype=bool))
    paths = write_estimate_figures(tmp_path, replace(result, wind=silent), None, None)
    _assert_pngs(paths, ALL_FIGURES[:4])


def test_all_nan_result_without_reference_or_innovations(tmp_path: Path, result: AttitudeResult) -> None:
    nan = np.full(N, np.nan)
    empty = replace(
        result,
        euler=np.full((N, 3), np.nan),
        sigma=np.full((N, 6), np.nan),
        mode=np.full(N, int(Mode.INIT)),
        submode=np.zeros(N, dtype=int),
        events=(),
        innovations=innovation_array(np.zeros((0, len(INNOVATION_COLUMNS)))),
        wind=WindTrack(nan, nan, nan, np.full((N, 3), np.nan), np.zeros(N, dtype=bool)),
    )
    paths = write_estimate_figures(tmp_path, empty, np.full((N, 3), np.nan), {})
    _assert_pngs(paths, ALL_FIGURES[:4])
