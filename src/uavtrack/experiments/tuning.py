"""Automatic tuning by the thesis' rules (Section 2.5): a deterministic coordinate search.

The objective is ``Ts1 + Ts2`` of the roll doublet on a truth plant (the "thesis" plant by
default), subject to: a stable design, peak commands within 90 % of the surface limits (a margin
for the plants the design was not tuned on), overshoot <= 5 % after each
reference change, and a steady roll error below 0.05 deg at 31 s and at the end. Violations
add large penalties, so any feasible point beats any infeasible one. Positive parameters are
searched on a log scale, poles (in ``(0, 1)``) on a logit scale; a sweep tries ``x_i +- step`` for
every parameter, keeps the best improvement, and halves the step when a sweep finds none.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import positive_scalar, whole_number
from ..analysis.metrics import roll_doublet_metrics
from ..conventions import RAD_TO_DEG
from ..errors import InvalidValueError, UavtrackError
from ..models.ultrastick import AILERON_LIMIT, RUDDER_LIMIT
from ..sim import roll_doublet, simulate
from ..sim.linear.scenario import ROLL_DOUBLET_TIMES
from ..status import RunStatus
from .config import DEFAULT_MODEL, ControllerConfig, Tunable

AILERON_LIMIT_DEG = AILERON_LIMIT * RAD_TO_DEG
RUDDER_LIMIT_DEG = RUDDER_LIMIT * RAD_TO_DEG
OVERSHOOT_LIMIT = 0.05
"""Largest accepted overshoot after a reference change (fraction of the step size)."""
STEADY_ERROR_LIMIT_DEG = 0.05
"""Largest accepted steady roll error [deg] at 31 s and at the end."""
LIMIT_MARGIN = 0.9
"""Peak commands must stay within this fraction of the surface limits."""
INFEASIBLE = 1e3
"""Cost offset of a point that violates a constraint."""


@dataclass(frozen=True)
class Evaluation:
    """Cost of one configuration and why (``feasible`` = every constraint holds)."""

    cost: float
    feasible: bool
    reason: str
    Ts1_s: float = math.inf
    Ts2_s: float = math.inf
    overshoot: float = math.inf


@dataclass(frozen=True)
class TuningResult:
    """The tuned configuration, its evaluation, and the search history ``(evaluations, best cost)``."""

    config: ControllerConfig
    evaluation: Evaluation
    initial: Evaluation
    evaluations: int
    history: tuple[tuple[int, float], ...]


def _get(data: dict[str, Any], tunable: Tunable) -> float:
    node: Any = data
    for key in tunable.field.split("."):
        node = node[key]
    return float(node if tunable.index is None else node[tunable.index])


def _set(data: dict[str, Any], tunable: Tunable, value: float) -> None:
    *parents, last = tunable.field.split(".")
    node: Any = data
    for key in parents:
        node = node[key]
    if tunable.index is None:
        node[last] = value
    else:
        node[last][tunable.index] = value


def start_point(config: ControllerConfig) -> np.ndarray:
    """The search coordinates of ``config``'s tunable parameters, checked before any simulation.

    Parameters
    ----------
    config : ControllerConfig
        A controller configuration; its class lists the ``TUNABLE`` parameters.

    Returns
    -------
    ndarray, shape (n_tunable,)
        Log of each positive parameter, logit of each pole, in ``TUNABLE`` order.

    Raises
    ------
    InvalidValueError
        When a tunable parameter is missing from the configuration (a list too short, or
        ``prestabilize.poles`` unset with another method), or its value cannot be searched: a
        ``positive`` parameter must be finite and > 0 (log scale), a ``pole`` must lie in ``(0, 1)``
        (logit scale). The message names the parameter, its value and the allowed range.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> start_point(CONFIGS["pid"]()).shape
    (5,)
    """
    data = config.model_dump()
    name = type(config).controller_id or type(config).__name__
    coordinates = []
    for tunable in type(config).TUNABLE:
        try:
            value = _get(data, tunable)
        except (KeyError, IndexError, TypeError) as exc:
            raise InvalidValueError(_missing_message(name, data, tunable)) from exc
        if tunable.kind == "positive" and not (math.isfinite(value) and value > 0.0):
            raise InvalidValueError(
                f"tune {name}: the start value of {tunable.label} is {value!r}; it is searched on a log scale and must "
                "be a finite number > 0 (start from a small positive value instead, e.g. 1e-6)")
        if tunable.kind == "pole" and not (0.0 < value < 1.0):
            raise InvalidValueError(
                f"tune {name}: the start value of {tunable.label} is {value!r}; poles are searched on a logit scale "
                "and must lie strictly between 0 and 1")
        coordinates.append(_to_search(value, tunable.kind))
    return np.array(coordinates)


def _missing_message(name: str, data: dict[str, Any], tunable: Tunable) -> str:
    node: Any = data
    for key in tunable.field.split("."):
        node = node.get(key) if isinstance(node, dict) else None
    if node is None:
        hint = " (set prestabilize.method = 'poles' and the poles)" if tunable.field == "prestabilize.poles" else ""
        return f"tune {name}: the start config does not set {tunable.field}, which the tuner searches{hint}"
    count = len(node) if isinstance(node, list) else 1
    return (f"tune {name}: {tunable.field} holds {count} value(s); the tuner searches {tunable.label}, so it needs "
            f"at least {(tunable.index or 0) + 1}")


def _to_search(value: float, kind: str) -> float:
    return math.log(value) if kind == "positive" else math.log(value / (1.0 - value))


def _from_search(value: float, kind: str) -> float:
    return math.exp(value) if kind == "positive" else 1.0 / (1.0 + math.exp(-value))


def overshoot(phi: np.ndarray, reference: np.ndarray, dt: float) -> float:
    """Largest overshoot after the doublet's reference changes, as a fraction of each step size.

    Parameters
    ----------
    phi : ndarray, shape (K,)
        Roll angle over the doublet, one sample per step.
    reference : ndarray, shape (K,)
        Roll reference on the same samples.
    dt : float
        Sample time [s].

    Returns
    -------
    float
        The worst ``(phi - target) * sign(step) / |step|`` after a change, at least 0.
    """
    worst = 0.0
    changes = [int(round(time / dt)) for time in ROLL_DOUBLET_TIMES] + [len(phi)]
    for start, stop in itertools.pairwise(changes):
        target, before = reference[start], reference[start - 1]
        step = target - before
        beyond = (phi[start:stop] - target) * np.sign(step)
        worst = max(worst, float(np.max(beyond)) / abs(step))
    return worst


def evaluate(config: ControllerConfig, plant_id: str = "thesis") -> Evaluation:
    """Cost of a configuration on the roll doublet (see the module docstring).

    Parameters
    ----------
    config : ControllerConfig
        The configuration to design and simulate.
    plant_id : str
        Truth plant of the roll doublet (``"thesis"``, ``"design"`` or ``"sideslip"``).

    Returns
    -------
    Evaluation
        ``Ts1 + Ts2`` plus penalties, whether every constraint holds, and why not.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> result = evaluate(CONFIGS["pid"]())
    >>> result.feasible, result.reason, round(result.Ts1_s, 2), round(result.Ts2_s, 2)
    (True, 'feasible', 0.8, 0.84)
    """
    try:
        controller = config.controller()
    except (UavtrackError, np.linalg.LinAlgError, ValueError) as exc:
        return Evaluation(2 * INFEASIBLE, False, f"design failed: {exc}".splitlines()[0])
    plant = config.truth_plant(plant_id)
    scenario = roll_doublet(plant.dt)
    result = simulate(plant, controller, scenario)
    if result.status != RunStatus.OK:
        return Evaluation(2 * INFEASIBLE, False, str(result.reason))
    metrics = roll_doublet_metrics(result)
    over = overshoot(result.output("phi"), result.ref[:, 0], plant.dt)
    settle = metrics.Ts1_s + metrics.Ts2_s
    penalty, reasons = 0.0, []
    if config.parameters == DEFAULT_MODEL:
        aileron_deg, rudder_deg = AILERON_LIMIT_DEG, RUDDER_LIMIT_DEG
    else:
        aileron_deg, rudder_deg = (float(v) * RAD_TO_DEG for v in config.input_limits())
    peak_fraction = max(metrics.peak_da_deg / aileron_deg, metrics.peak_dr_deg / rudder_deg)
    if metrics.saturated or peak_fraction > LIMIT_MARGIN:
        penalty += INFEASIBLE + 100 * peak_fraction
        reasons.append("saturates" if metrics.saturated else f"peak command at {100 * peak_fraction:.0f} % of a limit")
    if over > OVERSHOOT_LIMIT:
        penalty += INFEASIBLE + 100 * over
        reasons.append(f"overshoot {100 * over:.1f} %")
    steady = max(abs(metrics.e_phi_31s_deg), abs(metrics.e_phi_end_deg))
    if steady > STEADY_ERROR_LIMIT_DEG:
        penalty += INFEASIBLE + 10 * steady
        reasons.append(f"steady error {steady:.3g} deg")
    if not math.isfinite(settle):
        penalty += INFEASIBLE
        settle = 100.0
        reasons.append("does not settle")
    cost = settle + 1e-3 * metrics.mean_abs_e_phi_deg + penalty
    return Evaluation(cost, not reasons, "; ".join(reasons) or "feasible", metrics.Ts1_s, metrics.Ts2_s, over)


def tune(
    config: ControllerConfig,
    *,
    plant_id: str = "thesis",
    budget: int = 400,
    initial_step: float = 0.7,
    min_step: float = 0.02,
    progress: Callable[[int, float], None] | None = None,
) -> TuningResult:
    """Coordinate search over ``config.TUNABLE`` minimizing :func:`evaluate` (deterministic).

    Parameters
    ----------
    config : ControllerConfig
        Start point of the search.
    plant_id : str
        Truth plant the cost is taken on.
    budget : int
        Evaluations at most (the start point counts as one).
    initial_step, min_step : float
        First and smallest step in search coordinates (log or logit scale); the step halves after a
        sweep without improvement, and the search stops below ``min_step``.
    progress : callable, optional
        Called with ``(evaluations, best cost)`` after every improvement.

    Returns
    -------
    TuningResult
        The best configuration found, its evaluation, the start point's, the evaluations used and the
        history of improvements.

    Raises
    ------
    InvalidValueError
        Before any simulation: a ``budget`` that is not a whole number >= 1, steps that are not
        positive, or a start value that cannot be searched (see :func:`start_point`).

    Examples
    --------
    A five-evaluation search from the PID defaults:

    >>> from uavtrack.experiments.config import CONFIGS
    >>> result = tune(CONFIGS["pid"](), budget=5)
    >>> result.evaluations, result.evaluation.feasible, result.evaluation.cost <= result.initial.cost
    (5, True, True)
    """
    budget = whole_number("budget", budget, minimum=1)
    initial_step = positive_scalar("initial_step", initial_step)
    min_step = positive_scalar("min_step", min_step)
    tunables = type(config).TUNABLE
    point = start_point(config)
    cls = type(config)

    def configured(vector: np.ndarray) -> ControllerConfig | None:
        trial = config.model_dump()
        for tunable, value in zip(tunables, vector, strict=True):
            _set(trial, tunable, _from_search(float(value), tunable.kind))
        try:
            return cls.model_validate(trial)
        except ValueError:
            return None

    def cost_of(vector: np.ndarray) -> Evaluation:
        candidate = configured(vector)
        return Evaluation(3 * INFEASIBLE, False, "invalid") if candidate is None else evaluate(candidate, plant_id)

    initial = best = cost_of(point)
    count, step, history = 1, initial_step, [(1, best.cost)]
    while step >= min_step and count < budget:
        improved = False
        for i in range(point.size):
            for direction in (1.0, -1.0):
                if count >= budget:
                    break
                trial = point.copy()
                trial[i] += direction * step
                evaluation = cost_of(trial)
                count += 1
                if evaluation.cost < best.cost - 1e-9:
                    point, best, improved = trial, evaluation, True
                    history.append((count, best.cost))
                    if progress is not None:
                        progress(count, best.cost)
                    break
        if not improved:
            step /= 2.0
    final = configured(point)
    assert final is not None  # the accepted point was validated when it was evaluated
    return TuningResult(final, best, initial, count, tuple(history))
