"""Error tables of the synthetic estimator campaign (thesis Tables 4.3-4.5; docs/theory/attitude-filters.md).

For each estimator run on a simulated log with truth: the signed minimum and maximum of
``wrap(estimate − truth)`` and the mean of its absolute value, per Euler angle, over two windows: the
whole run from the end of mode 1 to the end of the log, and its airborne part (the truth's
``on_ground`` flag false). Pure functions; the campaign that flies and writes them is
:mod:`uavtrack.experiments.fly.campaign`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from uavtrack._types import FloatArray
from uavtrack.errors import InvalidValueError
from uavtrack.estimation.attitude.result import AttitudeResult
from uavtrack.estimation.logs.types import FlightLog

from .attitude_scores import angle_errors, reference_at

__all__ = ["ANGLES", "CAMPAIGN_COLUMNS", "WINDOWS", "CampaignRow", "campaign_rows", "mean_rows", "window_masks"]

ANGLES = ("phi", "theta", "psi")
WINDOWS = ("whole", "airborne")
CAMPAIGN_COLUMNS = ("estimator", "case", "seed", "window",
                    *(f"{angle}_{stat}_deg" for angle in ANGLES for stat in ("min", "max", "mean_abs")))
"""Columns of ``campaign.csv`` (docs/theory/nonlinear-flight.md, outputs)."""


@dataclass(frozen=True)
class CampaignRow:
    """One estimator, case, seed and window: signed min / max and mean |error| in degrees, per angle."""

    estimator: str
    case: str
    seed: str
    window: str
    minimum_deg: tuple[float, float, float]
    maximum_deg: tuple[float, float, float]
    mean_abs_deg: tuple[float, float, float]
    samples: int

    def as_record(self) -> dict[str, object]:
        """The row as a mapping over :data:`CAMPAIGN_COLUMNS`."""
        record: dict[str, object] = {"estimator": self.estimator, "case": self.case, "seed": self.seed,
                                     "window": self.window}
        for j, angle in enumerate(ANGLES):
            record[f"{angle}_min_deg"] = self.minimum_deg[j]
            record[f"{angle}_max_deg"] = self.maximum_deg[j]
            record[f"{angle}_mean_abs_deg"] = self.mean_abs_deg[j]
        return record


def _truth_on_ground(log: FlightLog, t: FloatArray) -> np.ndarray:
    truth = log.truth
    assert truth is not None
    index = np.clip(np.searchsorted(truth.t, t), 0, truth.t.size - 1)
    return np.asarray(truth.on_ground[index], dtype=bool)


def window_masks(result: AttitudeResult, log: FlightLog) -> dict[str, np.ndarray]:
    """Masks over ``result.t`` of the two windows: from the end of mode 1 on, and its airborne part.

    The end of mode 1 is ``result.init["t_end_s"]`` (for ``ahrs``, started from our initialization, its start).
    """
    if log.truth is None:
        raise InvalidValueError("log: the campaign tables need a simulated log with truth (log.truth is None)")
    # the end of mode 1 (a baseline started from our initialization reports its own start there)
    end_of_init = result.init.get("t_end_s")
    if end_of_init is None or not np.isfinite(end_of_init):
        raise InvalidValueError(f"result {result.label!r}: no end of mode 1 (init['t_end_s']) to start the window")
    after_init = result.t >= float(end_of_init)
    airborne = after_init & ~_truth_on_ground(log, result.t)
    return {"whole": after_init, "airborne": airborne}


def campaign_rows(results: Mapping[str, AttitudeResult], log: FlightLog, *, case: str, seed: str
                  ) -> list[CampaignRow]:
    """Rows of every estimator in ``results`` on ``log`` for both windows (thesis Tables 4.3-4.5).

    Parameters
    ----------
    results
        Estimator id -> its run on ``log``.
    log
        The simulated log; its ``reference`` (the true attitude) is what the errors are taken against.
    case, seed
        Labels of the rows (``"N/B/W"``, ``"3"``).
    """
    if log.reference is None:
        raise InvalidValueError("log: the campaign tables need the true attitude as log.reference")
    rows = []
    for name, result in results.items():
        truth = reference_at(result.t, log.reference, max_gap_s=0.011)
        masks = window_masks(result, log)
        for window in WINDOWS:
            errors = angle_errors(result.euler, truth, masks[window])
            rows.append(CampaignRow(
                estimator=name, case=case, seed=seed, window=window,
                minimum_deg=_degrees(errors.minimum), maximum_deg=_degrees(errors.maximum),
                mean_abs_deg=_degrees(errors.mean_abs), samples=errors.samples))
    return rows


def _degrees(values: FloatArray) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in np.degrees(values))
    return a, b, c


def mean_rows(rows: Sequence[CampaignRow]) -> list[CampaignRow]:
    """The ``mean`` row over seeds of each (estimator, case, window): the mean of each statistic."""
    groups: dict[tuple[str, str, str], list[CampaignRow]] = {}
    for row in rows:
        groups.setdefault((row.estimator, row.case, row.window), []).append(row)
    out = []
    for (estimator, case, window), members in groups.items():
        def average(field: str, members: list[CampaignRow] = members) -> tuple[float, float, float]:
            stacked = np.array([getattr(m, field) for m in members])
            a, b, c = (float(v) for v in stacked.mean(axis=0))
            return a, b, c

        out.append(CampaignRow(estimator, case, "mean", window, average("minimum_deg"), average("maximum_deg"),
                               average("mean_abs_deg"), int(sum(m.samples for m in members))))
    return out

