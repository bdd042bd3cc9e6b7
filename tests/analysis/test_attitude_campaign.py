"""The error tables of the synthetic estimator campaign (thesis Tables 4.3-4.5; docs/theory/attitude-filters.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uavtrack.analysis.attitude_campaign import CAMPAIGN_COLUMNS, CampaignRow, campaign_rows, mean_rows
from uavtrack.conventions import DEG, quaternion_to_euler, wrap_angle
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.attitude import AttitudeEKFConfig, run_attitude_ekf
from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log, thesis_flight


@pytest.fixture(scope="module")
def flight():
    log = generate_log(thesis_flight(), noise=SensorNoise(), gyro_bias=(0.01, 0.008, 0.011),
                       rng=np.random.default_rng(11))
    return log, run_attitude_ekf(log, AttitudeEKFConfig(), backend="numpy")


def test_rows_are_the_signed_extremes_and_mean_absolute_error(flight) -> None:
    log, result = flight
    rows = {r.window: r for r in campaign_rows({"ours": result}, log, case="N/B/NW", seed="0")}
    assert set(rows) == {"whole", "airborne"}
    # independent computation: truth at the IMU times, errors wrapped, windows from the modes and the truth
    truth_index = np.searchsorted(log.truth.t, result.t)
    truth = quaternion_to_euler(log.truth.q_wxyz[truth_index])
    error = wrap_angle(result.euler - truth)
    whole = np.asarray(result.mode) > 1
    airborne = whole & ~np.asarray(log.truth.on_ground)[truth_index]
    for name, mask in (("whole", whole), ("airborne", airborne)):
        e = error[mask]
        np.testing.assert_allclose(rows[name].minimum_deg, e.min(axis=0) / DEG, atol=1e-9)
        np.testing.assert_allclose(rows[name].maximum_deg, e.max(axis=0) / DEG, atol=1e-9)
        np.testing.assert_allclose(rows[name].mean_abs_deg, np.abs(e).mean(axis=0) / DEG, atol=1e-9)
        assert rows[name].samples == int(mask.sum())
    assert rows["airborne"].samples < rows["whole"].samples
    assert tuple(rows["whole"].as_record()) == CAMPAIGN_COLUMNS


def test_mean_rows_average_each_statistic_over_seeds() -> None:
    base = CampaignRow("ours", "N/NB/W", "0", "whole", (-1.0, -2.0, -3.0), (1.0, 2.0, 3.0), (0.5, 0.6, 0.7), 10)
    other = dataclasses.replace(base, seed="1", minimum_deg=(-3.0, -2.0, -1.0), mean_abs_deg=(0.7, 0.6, 0.5),
                                samples=12)
    calm = dataclasses.replace(base, case="N/NB/NW")
    means = {r.case: r for r in mean_rows([base, other, calm])}
    assert means["N/NB/W"].seed == "mean"
    assert means["N/NB/W"].minimum_deg == (-2.0, -2.0, -2.0)
    assert means["N/NB/W"].mean_abs_deg == pytest.approx((0.6, 0.6, 0.6))
    assert means["N/NB/W"].samples == 22
    assert means["N/NB/NW"].mean_abs_deg == base.mean_abs_deg


def test_a_log_without_truth_is_refused(flight) -> None:
    log, result = flight
    with pytest.raises(InvalidValueError, match="need a simulated log with truth"):
        campaign_rows({"ours": result}, dataclasses.replace(log, truth=None), case="x", seed="0")
    with pytest.raises(InvalidValueError, match=r"true attitude as log\.reference"):
        campaign_rows({"ours": result}, dataclasses.replace(log, reference=None), case="x", seed="0")
