"""Every attitude estimator by its canonical name: one protocol, one registry (docs/theory/attitude-filters.md).

``uavtrack estimate --compare`` and the ``fly`` campaign take their names from :data:`ESTIMATORS`:

=================  ==========================================================================
``thesis``         the multi-mode EKF of thesis Chapter 4, with the wind-corrected GPS course
``thesis-no-wind`` the same without the wind correction of the course (thesis Table 4.3)
``thesis-mekf``    the same with the multiplicative (MEKF) error state
``ref42``          the thesis' ref. [42] baseline on the same engine (thesis Section 4.5)
``ahrs``           the ``ahrs`` package's EKF, started from a ``thesis`` run (``[compare]`` extra)
=================  ==========================================================================

An estimator runs a whole log (``run``) and, where it has one, gives its step form (``filter``, an
:class:`~.streaming.AttitudeFilter`); one may need another's run to start from (``needs_base``: ``ahrs``
takes our end of mode 1, initial attitude and field). Adding an estimator is one module with a class
that follows :class:`Estimator` and one entry in :data:`ESTIMATORS`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from uavtrack.errors import InvalidValueError
from uavtrack.estimation.logs.types import FlightLog

from .ahrs_adapter import AHRS_TUNED_NOISES, ahrs_missing_reason, run_ahrs_ekf
from .config import AttitudeEKFConfig
from .result import AttitudeResult
from .runner import Backend, run_attitude_ekf
from .streaming import AttitudeFilter, Calibration

__all__ = ["ESTIMATORS", "AhrsEstimator", "Estimator", "ThesisEstimator", "estimator", "run_estimators"]


class Estimator(Protocol):
    """What an attitude estimator of the registry offers (read-only attributes, so frozen records follow it)."""

    @property
    def name(self) -> str:
        """Its canonical name, the registry key."""

    @property
    def summary(self) -> str:
        """One line for ``--help`` and the docs."""

    @property
    def needs_base(self) -> bool:
        """Whether it starts from another estimator's run (``run``'s ``base``)."""

    def missing(self) -> str | None:
        """Why it cannot run here (a missing extra), or None."""

    def run(self, log: FlightLog, cfg: AttitudeEKFConfig, *, base: AttitudeResult | None = None,
            backend: Backend = "auto", drop_gps: Sequence[tuple[float, float]] | None = None) -> AttitudeResult:
        """Run the whole log; ``base`` is the run it starts from when ``needs_base``."""

    def filter(self, cfg: AttitudeEKFConfig, *, calibration: Calibration | None = None, log: FlightLog | None = None,
               backend: Backend = "auto") -> AttitudeFilter | None:
        """Its step form, or None when it has none."""


@dataclass(frozen=True)
class ThesisEstimator:
    """Our step with a configuration change (``overrides`` applied to the caller's configuration)."""

    name: str
    summary: str
    overrides: tuple[tuple[str, Any], ...] = ()
    needs_base: bool = False

    def config(self, cfg: AttitudeEKFConfig) -> AttitudeEKFConfig:
        """``cfg`` with this estimator's changes.

        Examples
        --------
        >>> ESTIMATORS["thesis-mekf"].config(AttitudeEKFConfig()).variant
        'mekf'
        """
        return cfg.model_copy(update=dict(self.overrides)) if self.overrides else cfg

    def missing(self) -> str | None:
        """Nothing is missing: the step is part of the package."""
        return None

    def run(self, log: FlightLog, cfg: AttitudeEKFConfig, *, base: AttitudeResult | None = None,
            backend: Backend = "auto", drop_gps: Sequence[tuple[float, float]] | None = None) -> AttitudeResult:
        """:func:`~.runner.run_attitude_ekf` with this estimator's configuration (``base`` is not used)."""
        return run_attitude_ekf(log, self.config(cfg), drop_gps=drop_gps, backend=backend)

    def filter(self, cfg: AttitudeEKFConfig, *, calibration: Calibration | None = None, log: FlightLog | None = None,
               backend: Backend = "auto") -> AttitudeFilter | None:
        """An :class:`~.streaming.AttitudeFilter` with this estimator's configuration."""
        return AttitudeFilter(self.config(cfg), calibration=calibration, log=log, backend=backend)


@dataclass(frozen=True)
class AhrsEstimator:
    """The ``ahrs`` EKF (:mod:`.ahrs_adapter`), started from a run of ours at its tuned noises."""

    name: str = "ahrs"
    summary: str = "the ahrs package's EKF, started from the thesis filter's run"
    needs_base: bool = True

    def missing(self) -> str | None:
        """Why ``ahrs`` cannot be imported, or None."""
        return ahrs_missing_reason()

    def run(self, log: FlightLog, cfg: AttitudeEKFConfig, *, base: AttitudeResult | None = None,
            backend: Backend = "auto", drop_gps: Sequence[tuple[float, float]] | None = None) -> AttitudeResult:
        """The ``ahrs`` EKF over ``log`` from ``base`` (its end of mode 1, initial attitude and field)."""
        if base is None:
            raise InvalidValueError("base: the ahrs estimator starts from a run of ours; none was given")
        return run_ahrs_ekf(log, base, noises=AHRS_TUNED_NOISES)

    def filter(self, cfg: AttitudeEKFConfig, *, calibration: Calibration | None = None, log: FlightLog | None = None,
               backend: Backend = "auto") -> AttitudeFilter | None:
        """None: the adapter runs ``ahrs``'s batch API only."""
        return None


ESTIMATORS: Mapping[str, Estimator] = {e.name: e for e in (
    ThesisEstimator("thesis", "the multi-mode EKF of thesis Chapter 4, wind-corrected course"),
    ThesisEstimator("thesis-no-wind", "the same without the wind correction of the course",
                    (("wind_correction", False),)),
    ThesisEstimator("thesis-mekf", "the same with the multiplicative error state", (("variant", "mekf"),)),
    ThesisEstimator("ref42", "the thesis' ref. [42] gravity-assumption acc/mag EKF", (("preset", "ref42"),)),
    AhrsEstimator(),
)}
"""The registry: canonical name -> estimator."""


def estimator(name: str, option: str = "estimator") -> Estimator:
    """The estimator called ``name``; an unknown name raises naming ``option`` and the known ones.

    Examples
    --------
    >>> estimator("ref42").name
    'ref42'
    >>> estimator("kalman9", "--compare")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --compare: expected names from thesis, ..., ahrs, found 'kalman9'
    """
    try:
        return ESTIMATORS[name]
    except (KeyError, TypeError):
        raise InvalidValueError(f"{option}: expected names from {', '.join(ESTIMATORS)}, found {name!r}") from None


def run_estimators(log: FlightLog, names: Sequence[str], cfg: AttitudeEKFConfig | None = None, *,
                   base: AttitudeResult | None = None, backend: Backend = "auto") -> dict[str, AttitudeResult]:
    """Run the estimators ``names`` over ``log``, in that order, each run once.

    ``base`` is the run an estimator that ``needs_base`` starts from; when omitted it is the ``thesis`` run
    (made once, and reused when ``thesis`` is among ``names``).

    Examples
    --------
    >>> import numpy as np
    >>> from uavtrack.sim.logs.kinematic_flight import SensorNoise, generate_log
    >>> from uavtrack.sim.logs.kinematic_profiles import still
    >>> log = generate_log(still(12.0), noise=SensorNoise(), rng=np.random.default_rng(0))
    >>> sorted(run_estimators(log, ["ref42", "thesis"], backend="numpy"))
    ['ref42', 'thesis']
    """
    cfg = cfg or AttitudeEKFConfig()
    chosen = [estimator(name) for name in names]
    results: dict[str, AttitudeResult] = {}
    made: AttitudeResult | None = None  # the thesis run made here as a base, reused if thesis is asked for later
    for entry in chosen:
        if entry.name == "thesis" and made is not None:
            results[entry.name] = made
            continue
        if entry.needs_base and base is None:
            made = base = results.get("thesis") or ESTIMATORS["thesis"].run(log, cfg, backend=backend)
        results[entry.name] = entry.run(log, cfg, base=base, backend=backend)
    return results
