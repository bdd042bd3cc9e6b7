"""Lateral-directional identification from a flight log (docs/theory/identification.md).

:func:`identify_lateral` runs the whole method on the channels of one log:

1. checks the segments (inside the log, at least ``min_segment_s`` long, finite channels, excited
   surfaces) and holds the derivatives of a surface that no segment excites at their base values;
2. for each input delay of the grid (or the one given), equation-error start values and an output-error
   fit on re-initialised windows (:mod:`.output_error`); the delay with the least weighted output error
   is kept;
3. standard errors from the Fisher information, corrected for coloured residuals (:mod:`.covariance`);
   a derivative whose estimate is within ``significance`` standard errors of zero is not determined by
   the data: it is held at its base value and the others are fitted again;
4. the NRMSE fit of every output on the identification and the validation windows, the nuisance
   parameters of the validation windows fitted with the model held.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..._types import FloatArray
from ...errors import InvalidValueError
from .actuator import ActuatorSpec, actuator_run
from .channels import LateralChannels, used_channels
from .covariance import ParameterCovariance, parameter_covariance
from .equation_error import equation_error
from .output_error import DAMPING, OutputErrorFit, fit_output_error, model_fit, plausible_ranges
from .structure import LateralStructure
from .windows import WindowData, WindowFit, nrmse_fit_percent, window_data

__all__ = ["ActuatorSpec", "IdentificationOptions", "LateralIdentification", "identify_lateral"]

EXCITATION_RAD = 0.02 * np.pi / 180.0
"""A surface whose command varies by less than this standard deviation (0.02 deg) is not excited."""
_LEAD_S = 1.0
_FEEDBACK_HISTORY_S = 0.5
"""History of the outputs in the feedback regression of a surface command [s]."""
_DELAY_STEP_S = 0.04
"""Step of the coarse delay grid [s]; the best coarse delay is then refined to the log's sample."""


@dataclass(frozen=True)
class IdentificationOptions:
    """Settings of :func:`identify_lateral`.

    Attributes
    ----------
    sideslip : bool or None
        Fit the 4-state model (needs the vane); None: when the log has a sideslip channel.
    window_s : float
        Length of the re-initialised windows [s].
    delay_s : float or None
        The input delay [s]; None estimates it on the grid ``0 ... max_delay_s`` in log samples.
    max_delay_s : float
        Largest delay of the grid [s].
    significance : float
        Estimates within this many standard errors of zero are not determined by the data.
    max_correlation : float
        Of two estimates that correlate beyond this, one is not determined by the data.
    max_feedback_share : float
        A surface command explained beyond this ``R^2`` by the last 0.5 s of the measured outputs is a pure
        feedback on these data: its derivatives are held (:func:`feedback_share`).
    min_segment_s : float
        Shortest segment [s].
    """

    sideslip: bool | None = None
    window_s: float = 4.0
    delay_s: float | None = None
    max_delay_s: float = 0.3
    significance: float = 2.0
    max_correlation: float = 0.98
    max_feedback_share: float = 0.95
    min_segment_s: float = 10.0


@dataclass(frozen=True)
class SegmentsFit:
    """Measured and simulated windows of a set of segments."""

    data: WindowData
    fit: WindowFit
    fit_percent: FloatArray
    times: FloatArray


@dataclass(frozen=True)
class LateralIdentification:
    """The identified lateral model and how well it is determined.

    Attributes
    ----------
    structure : LateralStructure
        The fitted structure (4- or 3-state) with its trim kinematics.
    estimates : dict
        Every derivative of the structure (fitted or held).
    standard_errors, white_standard_errors : dict
        Coloured-residual and Cramér-Rao standard errors of the fitted ones (held ones: absent).
    correlation : ndarray
        Correlation matrix of :attr:`fitted_names`.
    held : dict
        Derivative -> reason it was held at its base value.
    start : dict
        The equation-error estimates at the chosen delay.
    delay_s : float
        Input delay [s].
    delay_costs : dict
        Delay [s] -> weighted output-error cost of the grid (a single entry when given).
    identification, validation : SegmentsFit or None
        The windows and fits (validation None without validation segments).
    outputs : tuple of str
        Output names (``p, r, phi[, v]``).
    segments, validation_segments : tuple of (float, float)
        The time ranges used.
    """

    structure: LateralStructure
    estimates: dict[str, float]
    standard_errors: dict[str, float]
    white_standard_errors: dict[str, float]
    correlation: FloatArray
    fitted_names: tuple[str, ...]
    held: dict[str, str]
    start: dict[str, float]
    delay_s: float
    delay_costs: dict[float, float]
    identification: SegmentsFit
    validation: SegmentsFit | None
    outputs: tuple[str, ...]
    segments: tuple[tuple[float, float], ...]
    validation_segments: tuple[tuple[float, float], ...]
    weights: FloatArray
    covariance: ParameterCovariance
    surface_rule: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def fit_table(self) -> dict[str, dict[str, float]]:
        """``{"identification"|"validation": {output: NRMSE fit %}}``."""
        table = {"identification": dict(zip(self.outputs, map(float, self.identification.fit_percent), strict=True))}
        if self.validation is not None:
            table["validation"] = dict(zip(self.outputs, map(float, self.validation.fit_percent), strict=True))
        return table


def _check_segments(channels: LateralChannels, segments: list[tuple[float, float]], label: str,
                    min_s: float, signals: dict[str, FloatArray]) -> list[tuple[int, int]]:
    t = channels.t
    ranges = []
    for t0, t1 in segments:
        text = f"{label} {t0:g}:{t1:g}"
        if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
            raise InvalidValueError(f"{text}: expected T0:T1 with T0 < T1 (s)")
        if t0 < t[0] - 0.5 * channels.dt or t1 > t[-1] + 0.5 * channels.dt:
            raise InvalidValueError(f"{text} lies outside the log ({t[0]:.2f} to {t[-1]:.2f} s)")
        if t1 - t0 < min_s:
            raise InvalidValueError(f"{text} is {t1 - t0:.3g} s long; a segment needs at least {min_s:g} s")
        start, stop = channels.indices(t0, t1)
        for name, values in signals.items():
            bad = int(np.sum(~np.isfinite(values[start:stop])))
            if bad:
                raise InvalidValueError(f"{text}: channel {name} has {bad} non-finite samples (NaN) in the segment")
        ranges.append((start, stop))
    return ranges


def _excitation(structure: LateralStructure, channels: LateralChannels, ranges: list[tuple[int, int]],
                segments: list[tuple[float, float]], label: str) -> dict[str, str]:
    """Refuse a segment whose surfaces are both constant; the derivatives of a surface no segment excites."""
    surfaces = {"delta_a": channels.delta_a, "delta_r": channels.delta_r}
    excited = dict.fromkeys(surfaces, False)
    for (start, stop), (t0, t1) in zip(ranges, segments, strict=True):
        moving = {name: float(np.std(values[start:stop])) >= EXCITATION_RAD for name, values in surfaces.items()}
        if not any(moving.values()):
            names = ", ".join(structure.control_names("delta_a") + structure.control_names("delta_r"))
            raise InvalidValueError(
                f"{label} {t0:g}:{t1:g} has no excitation: delta_a and delta_r are constant (std < 0.02 deg), so "
                f"{names} cannot be identified from it (and no derivative can: nothing moves the aircraft)")
        for name, value in moving.items():
            excited[name] = excited[name] or value
    return {derivative: f"not identified: {surface} is constant on every segment"
            for surface, moving in excited.items() if not moving for derivative in structure.control_names(surface)}


def feedback_share(command: FloatArray, outputs: FloatArray, ranges: list[tuple[int, int]], lags: int) -> float:
    """``R^2`` of ``command`` (N,) regressed on the last ``lags`` samples of ``outputs`` (N, q), per-range constants.

    Near 1, the command is (a linear filter of) a feedback of the measured outputs: on these data it has no
    excitation of its own, and its derivatives cannot be told apart from those of the states it follows
    (closed-loop identifiability, Ljung 1999, Sec. 13.4).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.random.default_rng(0).normal(size=(500, 1))
    >>> round(feedback_share(-2.0 * y[:, 0], y, [(0, 500)], 3), 6)  # a pure feedback
    1.0
    >>> feedback_share(np.r_[y[1:, 0], 0.0], y, [(10, 500)], 3) < 0.1  # the next sample is no feedback
    True
    """
    rows, targets = [], []
    for j, (start, stop) in enumerate(ranges):
        first = max(start, lags - 1)
        block = [np.eye(len(ranges))[j][None, :].repeat(stop - first, axis=0)]
        for lag in range(lags):
            block.append(outputs[first - lag: stop - lag])
        rows.append(np.hstack(block))
        targets.append(command[first:stop])
    X, y = np.vstack(rows), np.concatenate(targets)
    coefficients = np.linalg.lstsq(X, y, rcond=None)[0]
    centred = np.concatenate([t - t.mean() for t in targets])
    total = float(centred @ centred)
    return 1.0 - float(np.sum((y - X @ coefficients) ** 2)) / total if total > 0 else 1.0


def _feedback(structure: LateralStructure, channels: LateralChannels, outputs: FloatArray,
              ranges: list[tuple[int, int]], opts: IdentificationOptions, held: dict[str, str]) -> dict[str, str]:
    """The derivatives of a surface that is only a feedback of the measured outputs on the segments."""
    lags = max(1, int(round(_FEEDBACK_HISTORY_S / channels.dt)))
    out = {}
    for surface, command in (("delta_a", channels.delta_a), ("delta_r", channels.delta_r)):
        names = [name for name in structure.control_names(surface) if name not in held]
        if not names:
            continue
        share = feedback_share(command, outputs, ranges, lags)
        if share > opts.max_feedback_share:
            for name in names:
                out[name] = (f"not identified: {surface} is a feedback of the measured outputs on these segments "
                             f"(R^2 = {share:.3f} > {opts.max_feedback_share:g} of a regression on their last "
                             f"{_FEEDBACK_HISTORY_S:g} s): it has no excitation of its own (closed loop)")
    return out


def _at_bound(fit: OutputErrorFit, bounds: dict[str, tuple[float, float]]) -> tuple[str, str] | None:
    """A derivative whose estimate ended on the edge of its plausible range, with the reason, or None."""
    for name, value in zip(fit.names, fit.values, strict=True):
        low, high = bounds[name]
        high = min(high, 0.0) if name in DAMPING else high
        if min(value - low, high - value) <= 1e-6 * (bounds[name][1] - low):
            return name, (f"not determined by the data: the estimate ran to the edge of its plausible range "
                          f"[{low:.4g}, {high:.4g}] (5 times the base model's scale; damping derivatives <= 0): "
                          "held at the base value")
    return None


def _undetermined(fit: OutputErrorFit, covariance: ParameterCovariance, opts: IdentificationOptions
                  ) -> tuple[str, str] | None:
    """The derivative the data determine least, with the reason, or None when every one is determined.

    Not determined: an estimate within ``significance`` standard errors of zero, or one of a pair whose
    estimates correlate beyond ``max_correlation`` (only a combination of the two is determined; the one
    with the larger relative standard error is held).
    """
    errors = covariance.standard_errors
    relative = errors / np.maximum(np.abs(fit.values), 1e-300)
    correlation = np.abs(covariance.correlation - np.eye(len(fit.names)))
    flat = int(np.argmax(correlation))
    i, j = flat // correlation.shape[1], flat % correlation.shape[1]
    if correlation[i, j] > opts.max_correlation:
        k = i if relative[i] >= relative[j] else j
        other = fit.names[j if k == i else i]
        return fit.names[k], (f"not determined by the data: its estimate correlates with {other}'s by "
                              f"{correlation[i, j]:.4f} (> {opts.max_correlation:g}; only a combination of "
                              f"the two is determined): held at the base value")
    weakest = int(np.argmax(relative))
    if relative[weakest] > 1.0 / opts.significance:
        return fit.names[weakest], (f"not determined by the data (|estimate| = {1.0 / relative[weakest]:.2f} "
                                    f"standard errors "
                                    f"< {opts.significance:g}): held at the base value")
    return None


def _outputs(structure: LateralStructure, signals: dict[str, FloatArray]) -> FloatArray:
    columns = [signals["p"], signals["r"], signals["phi"]]
    if structure.sideslip:
        columns.append(signals["v"])
    return np.column_stack(columns)


def _actuator_runs(commands: FloatArray, ranges: list[tuple[int, int]], dt: float, actuator: ActuatorSpec,
                   delay: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Delayed commands, actuator states and positions on ``ranges`` (NaN elsewhere).

    Each range's actuators run from up to 1 s (plus the delay) of finite commands before it, so that they
    are in motion, not at rest, when the range starts.
    """
    m = commands.shape[1]
    u, positions = np.full(commands.shape, np.nan), np.full(commands.shape, np.nan)
    states = np.full((commands.shape[0], m * actuator.order), np.nan)
    lead = int(round(_LEAD_S / dt)) + delay
    for start, stop in ranges:
        first = start
        while first > 0 and start - first < lead and np.all(np.isfinite(commands[first - 1])):
            first -= 1
        run_u, run_states, run_positions = actuator_run(commands[first:stop], dt, actuator, delay)
        u[start:stop], states[start:stop] = run_u[start - first:], run_states[start - first:]
        positions[start:stop] = run_positions[start - first:]
    return u, states, positions


def _segments_fit(structure: LateralStructure, values: dict[str, float], channels: LateralChannels,
                  outputs: FloatArray, ranges: list[tuple[int, int]], actuator: ActuatorSpec, delay: int,
                  length: int, weights: FloatArray, *, free_start: bool = False) -> SegmentsFit:
    u, states, positions = _actuator_runs(channels.commands, ranges, channels.dt, actuator, delay)
    data = window_data(u, outputs, ranges, length, known=states, positions=positions)
    fit = model_fit(structure, values, data, channels.dt, weights, actuator, free_start=free_start)
    times = channels.t[data.start_index[:, None] + np.arange(length)[None, :]]
    return SegmentsFit(data=data, fit=fit, fit_percent=nrmse_fit_percent(data.y, fit.simulated), times=times)


def identify_lateral(channels: LateralChannels, segments: list[tuple[float, float]],
                     validation: list[tuple[float, float]] | None = None, *, actuator: ActuatorSpec,
                     base_values: dict[str, float], options: IdentificationOptions | None = None
                     ) -> LateralIdentification:
    """Identify the lateral derivatives from ``channels`` on ``segments``; score them on ``validation``.

    Parameters
    ----------
    channels : LateralChannels
        The log's lateral channels (:func:`.channels.lateral_channels`).
    segments : list of (float, float)
        Identification time ranges [s].
    validation : list of (float, float) or None
        Validation time ranges [s].
    actuator : ActuatorSpec
        The known surface actuator.
    base_values : dict
        Value of every derivative of the structure, for those held (the base model's).
    options : IdentificationOptions or None
        Settings (default :class:`IdentificationOptions`).

    Returns
    -------
    LateralIdentification

    Raises
    ------
    InvalidValueError
        A segment outside the log, shorter than ``min_segment_s``, with NaN in a used channel, or with
        constant surfaces (naming the derivatives that cannot be identified); a 4-state fit without a
        sideslip channel.
    """
    opts = options or IdentificationOptions()
    sideslip = channels.beta is not None if opts.sideslip is None else opts.sideslip
    used = used_channels(channels, sideslip)
    ranges = _check_segments(channels, segments, "segment", opts.min_segment_s, used)
    check_ranges = _check_segments(channels, validation or [], "validation segment", opts.min_segment_s, used)
    index = np.concatenate([np.arange(a, b) for a, b in ranges])
    airspeed = float(np.mean(channels.airspeed[index]))
    theta = float(np.mean(channels.theta[index]))
    alpha_values = None if channels.alpha is None else channels.alpha[index]
    alpha = float(np.mean(alpha_values)) if alpha_values is not None and np.all(np.isfinite(alpha_values)) else theta
    structure = LateralStructure(sideslip=sideslip, airspeed=airspeed, alpha=alpha, theta=theta)
    held_reasons = _excitation(structure, channels, ranges, segments, "segment")
    missing = [name for name in structure.free if name not in base_values]
    if missing:
        raise InvalidValueError(f"base_values: missing {', '.join(missing)}")
    signals = {"p": channels.p, "r": channels.r, "phi": channels.phi}
    if sideslip:
        assert channels.beta is not None
        signals["v"] = channels.airspeed * channels.beta
    outputs = _outputs(structure, signals)
    held_reasons.update(_feedback(structure, channels, outputs, ranges, opts, held_reasons))
    length = int(round(opts.window_s / channels.dt))
    spread = np.array([np.std(outputs[index, j]) for j in range(outputs.shape[1])])
    weights0 = 1.0 / np.maximum(spread, 1e-9)
    if opts.delay_s is None:
        grid = list(range(int(np.floor(opts.max_delay_s / channels.dt + 1e-9)) + 1))
    else:
        grid = [int(round(opts.delay_s / channels.dt))]

    runs: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}

    def actuator_runs(delay: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The identification ranges' actuator runs at ``delay``, computed once per delay of the grid."""
        if delay not in runs:
            runs[delay] = _actuator_runs(channels.commands, ranges, channels.dt, actuator, delay)
        return runs[delay]

    def fit_at(delay: int, held: dict[str, float], start: dict[str, float] | None, weights: FloatArray,
               reweight: int) -> tuple[OutputErrorFit, dict[str, float], WindowData]:
        u, states, positions = actuator_runs(delay)
        ee = equation_error(structure, signals, positions, ranges, channels.dt, held)
        data = window_data(u, outputs, ranges, length, known=states, positions=positions)
        first = {**ee, **(start or {})}
        fit = fit_output_error(structure, data, channels.dt, first, held, weights, actuator, bounds,
                               reweight=reweight)
        return fit, ee, data

    held_values = {name: base_values[name] for name in held_reasons}
    _, _, first_positions = actuator_runs(grid[len(grid) // 2])
    bounds = plausible_ranges(base_values, structure,
                              fallback=equation_error(structure, signals, first_positions, ranges, channels.dt, {}))
    # weights from a first fit at the grid's middle, then the delay, then the standard errors; a derivative
    # the data do not determine is held and the delay searched again
    probe, _, _ = fit_at(grid[len(grid) // 2], held_values, None, weights0, reweight=2)
    weights = probe.weights
    warm = probe.as_dict()
    while True:
        if all(name in held_values for name in structure.free):
            reasons = "; ".join(f"{k}: {v}" for k, v in held_reasons.items())
            raise InvalidValueError(f"no derivative is determined by these segments ({reasons})")
        step = max(1, int(round(_DELAY_STEP_S / channels.dt)))
        coarse = grid[::step] if len(grid) > 2 * step else grid
        fits: dict[int, OutputErrorFit] = {}
        for delay in coarse:
            fits[delay] = fit_at(delay, held_values, warm, weights, reweight=0)[0]
        centre = min(fits, key=lambda d: fits[d].cost)
        for delay in range(max(grid[0], centre - step + 1), min(grid[-1], centre + step - 1) + 1):
            if delay not in fits:
                fits[delay] = fit_at(delay, held_values, fits[centre].as_dict(), weights, reweight=0)[0]
        costs = {d: f.cost for d, f in fits.items()}
        delay = min(costs, key=costs.__getitem__)
        best, start, _ = fit_at(delay, held_values, fits[delay].as_dict(), weights, reweight=1)
        weights = best.weights
        warm = best.as_dict()
        covariance = parameter_covariance(best.jacobian, best.window_fit.residual * best.weights)
        weak = _at_bound(best, bounds) or _undetermined(best, covariance, opts)
        if weak is None:
            break
        name, reason = weak
        held_values[name] = base_values[name]
        held_reasons[name] = reason
    estimates = {**held_values, **best.as_dict()}
    estimates = {name: float(estimates[name]) for name in structure.free}
    identification = _segments_fit(structure, estimates, channels, outputs, ranges, actuator, delay, length, weights)
    checked = (_segments_fit(structure, estimates, channels, outputs, check_ranges, actuator, delay, length, weights)
               if check_ranges else None)
    return LateralIdentification(
        structure=structure, estimates=estimates,
        standard_errors=dict(zip(best.names, map(float, covariance.standard_errors), strict=True)),
        white_standard_errors=dict(zip(best.names, map(float, covariance.white_standard_errors), strict=True)),
        correlation=covariance.correlation, fitted_names=best.names, held=held_reasons, start=start,
        delay_s=delay * channels.dt, delay_costs={d * channels.dt: cost for d, cost in sorted(costs.items())},
        identification=identification, validation=checked, outputs=structure.outputs,
        segments=tuple(segments), validation_segments=tuple(validation or []), weights=weights,
        covariance=covariance, surface_rule=channels.surface_rule)
