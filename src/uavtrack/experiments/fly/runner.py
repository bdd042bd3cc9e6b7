"""``uavtrack fly``: fly the plan, write the logs, the truth, the figures and ``flight.json``.

The flight, autopilot, sensors and wind are described in docs/theory/nonlinear-flight.md.

:func:`run_fly` flies the plan once per wind setting the requested cases need (once per case with
``--feedback estimate``: each case's sensors and the attitude filter in the loop), writes one log per case
(``log_<case>.npz`` + its JSON sidecar, readable by ``uavtrack estimate``), the 200 Hz truth per flight,
the figures, ``flight.json`` and ``meta.json``, and scores our EKF on each log (RMS against the truth,
mode switches). :func:`run_fly_campaign` flies NW and W and runs the synthetic estimator campaign, and with
``--feedback estimate`` the closed-loop rows (:mod:`.closed_loop`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..._files import atomic_write_text, prepare_output_dir
from ...analysis.attitude_campaign import window_masks
from ...analysis.attitude_scores import angle_errors, reference_at
from ...errors import LogFormatError
from ...estimation.attitude import AttitudeEKFConfig, run_attitude_ekf
from ...estimation.attitude.samples import check_imu_time
from ...estimation.logs.npz import save_flight_log
from ...models.flight import Turbulence
from ...models.flight.sensors import SensorConfig
from ...option_errors import option_error
from ...sim.fixed_wing.record import FlightRecord
from ..estimate.runner import require_estimate
from ..outputs import write_meta
from .campaign import NOISY_SEEDS, CampaignResult, Claim, campaign_backend, score_campaign
from .cases import ESTIMATOR_CASES, parse_case
from .closed_loop import ClosedLoopResult, run_closed_loop, write_closed_loop
from .flights import FlightSetup, case_log, fly_case, fly_wind_setting
from .outputs import flight_summary_json, save_truth, write_campaign
from .plan_file import load_plan

__all__ = ["FLY_OPTIONS", "FlyConfig", "FlyRun", "fly_config", "run_fly", "run_fly_campaign"]

Progress = Callable[[str], None]


class FlyConfig(BaseModel):
    """Settings of ``uavtrack fly`` (docs/theory/nonlinear-flight.md; docs/theory/attitude-filters.md)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    plan: str | None = Field(default=None, description="flight-plan TOML file (default: the packaged plan)")
    cases: tuple[str, ...] = ("N/NB/W",)
    controller: str = "lq-tracker"
    seed: int = Field(default=0, ge=0)
    wind_speed_mps: float = Field(default=6.0, ge=0, le=20)
    wind_from_deg: float = Field(default=277.0, ge=0, lt=360)
    turbulence: Literal["none", "light", "moderate", "severe"] = "none"
    pitot_scale: float = Field(default=1.0, gt=0.5, lt=2.0)
    gps_dropouts: tuple[tuple[float, float], ...] = ()
    seeds: int = Field(default=NOISY_SEEDS, ge=1, description="seeds per noisy case of --campaign")
    feedback: Literal["truth", "estimate"] | None = Field(
        default=None, description="what the roll channel measures (default: the plan's feedback key)")

    def to_json(self) -> dict[str, Any]:
        """The settings as plain JSON types (tuples become lists): the ``config`` of the ``meta.json`` written.

        Returns
        -------
        dict of str to JSON values
            Every field by name.

        Examples
        --------
        >>> data = FlyConfig(gps_dropouts=((100.0, 130.0),)).to_json()
        >>> data["cases"], data["gps_dropouts"]
        (['N/NB/W'], [[100.0, 130.0]])
        """
        return self.model_dump(mode="json")

    def setup(self) -> FlightSetup:
        """The flight setup: the plan read, the wind, the sensors (the sideslip vane on with a plan that has an
        identification manoeuvre)."""
        severity = {"none": None, "light": 1, "moderate": 3, "severe": 5}[self.turbulence]
        plan = load_plan(self.plan)
        if self.feedback is not None:
            plan = replace(plan, feedback=self.feedback)
        # a plan with an identification manoeuvre logs the sideslip vane as well (air.aos)
        sensors = SensorConfig(pitot_scale=self.pitot_scale, gps_dropouts=self.gps_dropouts, vane=plan.identifies)
        return FlightSetup(plan=plan, controller=self.controller, seed=self.seed,
                           wind_speed_mps=self.wind_speed_mps, wind_from_deg=self.wind_from_deg,
                           turbulence=None if severity is None else Turbulence(severity=severity), sensors=sensors)


FLY_OPTIONS: Mapping[str, str] = {
    "plan": "--plan", "cases": "--case", "controller": "--controller", "seed": "--seed", "seeds": "--seeds",
    "wind_speed_mps": "--wind-speed", "wind_from_deg": "--wind-from-deg", "turbulence": "--turbulence",
    "pitot_scale": "--pitot-scale", "gps_dropouts": "--drop-gps", "feedback": "--feedback",
}
"""FlyConfig field -> the ``uavtrack fly`` option it comes from (for messages)."""


def fly_config(**settings: Any) -> FlyConfig:
    """A :class:`FlyConfig`; a refused value raises a one-line :class:`InvalidValueError` naming its option.

    Examples
    --------
    >>> fly_config(wind_speed_mps=50.0)
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --wind-speed: expected 0 <= value <= 20, found 50.0
    """
    try:
        return FlyConfig(**settings)
    except ValidationError as exc:
        raise option_error(exc, FlyConfig, FLY_OPTIONS) from None


@dataclass(frozen=True)
class FlyRun:
    """What :func:`run_fly` / :func:`run_fly_campaign` produced: the flights, the summary and the files."""

    flights: dict[str, FlightRecord]
    summary: dict[str, Any]
    files: tuple[Path, ...]
    campaign: CampaignResult | None = None
    closed_loop: ClosedLoopResult | None = None


def _slug(case: str) -> str:
    return case.replace("/", "-")


def _fly_all(setup: FlightSetup, settings: list[str], progress: Progress | None) -> dict[str, FlightRecord]:
    flights = {}
    for setting in settings:
        if progress is not None:
            progress(f"flying the plan ({setting})")
        flights[setting] = fly_wind_setting(setup, setting == "W")
    return flights


def _fly_cases(setup: FlightSetup, cases: list[str], progress: Progress | None) -> dict[str, FlightRecord]:
    """One flight per case with the case's sensors and the filter in the loop, by the case's file slug."""
    flights = {}
    for case in cases:
        if progress is not None:
            progress(f"flying the plan on the estimate ({case})")
        flights[_slug(case)] = fly_case(setup, case)
    return flights


def _estimate_summary(record: FlightRecord, case: str, setup: FlightSetup, log_path: Path) -> dict[str, Any]:
    """Save the case's log and score our EKF on it; a log the filter cannot initialize on is not scored.

    A flight that ended early (blown over while standing, crashed) can be shorter than the filter's
    initialization: the entry then has ``estimated = False`` and the ``reason``.
    """
    log = case_log(record, case, seed=setup.seed, sensors=setup.sensors)
    save_flight_log(log, log_path)
    cfg = AttitudeEKFConfig()
    try:
        check_imu_time(log.imu.t, init_s=cfg.init_s, channel="imu.t")
        result = run_attitude_ekf(log, cfg)
        require_estimate(result, log, cfg, log_path.name)
    except LogFormatError as exc:
        return {"log": log_path.name, "estimated": False, "reason": str(exc), "rms_deg": None,
                "airborne_rms_deg": None, "mode_switches": []}
    truth = reference_at(result.t, log.reference, max_gap_s=0.011)
    masks = window_masks(result, log)
    whole = angle_errors(result.euler, truth, masks["whole"])
    airborne = angle_errors(result.euler, truth, masks["airborne"])
    return {
        "log": log_path.name,
        "estimated": True,
        "reason": "",
        "rms_deg": [round(float(v), 4) for v in np.degrees(whole.rms)],
        "airborne_rms_deg": [round(float(v), 4) for v in np.degrees(airborne.rms)],
        "mode_switches": [{"t_s": round(e.t, 3), "from": int(e.from_mode), "to": int(e.to_mode)}
                          for e in result.events],
    }


def _not_completed(flights: Mapping[str, FlightRecord]) -> dict[str, str]:
    """Flight name -> why it did not complete (its status and reason), for the flights that did not."""
    out = {}
    for name, record in flights.items():
        summary = record.summary
        if not summary.completed:
            reason = summary.reason or (f"{summary.waypoints_passed} of {summary.waypoints_total} waypoints, "
                                        f"lifted off {summary.lifted_off}, landed {summary.landed}, "
                                        f"stopped {summary.stopped}")
            out[name] = f"{summary.status}: {reason}"
    return out


def _write_flights(flights: dict[str, FlightRecord], out: Path, figures: bool) -> list[Path]:
    files = []
    for name, record in flights.items():
        files.append(save_truth(record, out / f"truth_{name}.npz"))
        if figures:
            from ...reporting.flight_plots import write_flight_figures

            files.extend(write_flight_figures(record, out / "figures" / name))
    return files


def run_fly(config: FlyConfig, out: Path, *, progress: Progress | None = None, figures: bool = True) -> FlyRun:
    """Fly the plan for ``config.cases`` and write the logs, truth, figures, ``flight.json``, ``meta.json``.

    A flight that does not complete (``flight.json``: ``completed`` false, each flight's ``status`` and
    ``reason``) is still written with its logs; a case whose log is too short for the estimator has
    ``estimated`` false and the reason. Every file is written atomically.
    """
    prepare_output_dir(out)
    setup = config.setup()
    cases = [parse_case(c).label for c in config.cases]
    on_estimate = setup.plan.feedback == "estimate"
    if on_estimate:  # each case flies its own trajectory, on its own sensors
        flights = _fly_cases(setup, cases, progress)
    else:
        settings = sorted({"W" if parse_case(c).wind else "NW" for c in cases}, key=["NW", "W"].index)
        flights = _fly_all(setup, settings, progress)
    files = _write_flights(flights, out, figures)
    estimates = {}
    for case in cases:
        if progress is not None:
            progress(f"log and estimate {case}")
        record = flights[_slug(case) if on_estimate else "W" if parse_case(case).wind else "NW"]
        path = out / f"log_{_slug(case)}.npz"
        estimates[case] = _estimate_summary(record, case, setup, path)
        files.extend([path, path.with_suffix(".json")])
    failures = _not_completed(flights)
    summary = {**flight_summary_json(flights), "feedback": setup.plan.feedback, "completed": not failures,
               "not_completed": failures, "cases": estimates}
    files.append(atomic_write_text(out / "flight.json", json.dumps(summary, indent=2)))
    files.append(write_meta(out, "fly", config.to_json(), seed=config.seed))
    return FlyRun(flights, summary, tuple(files))


def run_fly_campaign(config: FlyConfig, out: Path, *, progress: Progress | None = None,
                     figures: bool = True) -> FlyRun:
    """Fly NW and W and run the six cases of thesis Section 4.5; write the campaign tables and the flights."""
    prepare_output_dir(out)
    setup = config.setup()
    flights = _fly_all(setup, ["NW", "W"], progress)
    files = _write_flights(flights, out, figures)
    failures = _not_completed(flights)
    if failures:  # the tables compare whole flights: with one cut short there is nothing to compare
        detail = "; ".join(f"{name}: {why}" for name, why in failures.items())
        result = CampaignResult((), (), (Claim("flights completed", False, detail),), ())
    else:
        result = score_campaign(flights, setup, seeds=config.seeds, progress=progress)
    files.extend(write_campaign(result, flights, out, config.seeds))
    summary = {**flight_summary_json(flights), "feedback": setup.plan.feedback, "completed": not failures,
               "not_completed": failures, "cases": [c.label for c in ESTIMATOR_CASES],
               "claims": {c.name: c.holds for c in result.claims}}
    closed = None
    if setup.plan.feedback == "estimate" and not failures:
        closed = run_closed_loop(setup, flights, backend=campaign_backend(), progress=progress)
        files.extend(write_closed_loop(closed, out))
        summary["closed_loop"] = closed.to_json()
        summary["completed"] = all(r.summary.completed for r in closed.flights.values())
    files.append(atomic_write_text(out / "flight.json", json.dumps(summary, indent=2)))
    files.append(write_meta(out, "fly --campaign", config.to_json(), seed=config.seed))
    return FlyRun(flights, summary, tuple(files), result, closed)
