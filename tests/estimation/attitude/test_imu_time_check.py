"""Issue 13 fault 2: IMU time stamps that leave the filter nothing to estimate are refused, naming the channel."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.errors import LogFormatError


def _check(t: np.ndarray, **options) -> None:
    from uavtrack.estimation.attitude.samples import check_imu_time

    check_imu_time(t, **{"init_s": 10.0, "channel": "IMUtime", **options})


def test_usable_steps_follow_the_loops_rule() -> None:
    from uavtrack.estimation.attitude.samples import usable_imu_steps

    t = np.array([0.0, 0.1, 0.1, 0.05, 0.2, 0.15, 0.3])
    assert usable_imu_steps(t).tolist() == [True, True, False, False, True, False, True]
    assert usable_imu_steps(np.zeros(0)).tolist() == []


@pytest.mark.parametrize(("t", "words"), [
    (np.arange(0.0, 30.0, 0.01)[::-1], ("no usable IMU samples", "decreasing from 29.99 to 0 s", "reversed")),
    (np.full(3000, 7.5), ("no usable IMU samples", "3000 equal time stamps", "constant")),
    (np.array([4.0]), ("no usable IMU samples", "found 1 time stamp")),
    (np.arange(0.0, 6.0, 0.02), ("too few IMU samples", "spanning 5.98 s", "init_s = 10 s")),
])
def test_unusable_time_vectors_are_refused(t: np.ndarray, words: tuple[str, ...]) -> None:
    with pytest.raises(LogFormatError) as caught:
        _check(t)
    text = str(caught.value)
    assert text.startswith("IMUtime: ")
    for word in words:
        assert word in text


def test_a_few_backward_steps_in_a_long_log_are_accepted() -> None:
    t = np.arange(0.0, 60.0, 0.01)
    t[1000:1010] = t[999]  # repeated stamps: skipped by the loop, the rest is usable
    _check(t)


def test_the_window_follows_init_s() -> None:
    t = np.arange(0.0, 6.0, 0.02)
    _check(t, init_s=5.0)
    with pytest.raises(LogFormatError, match="init_s = 8 s"):
        _check(t, init_s=8.0)
