"""The main job: the thesis' Chapter 2 comparison on the Ultrastick lateral models.

Designs every available controller on the nominal design model, simulates the roll doublet
on each requested truth plant (without, and on request also with, the disturbance steps) and
collects one metrics row per controller, plant and disturbance setting.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ..analysis.comparison import Comparison, ComparisonRun
from ..analysis.metrics import roll_doublet_metrics
from ..design.controller import Controller
from ..errors import InvalidValueError
from ..models.plant import SampledPlant
from ..models.ultrastick import SAMPLE_TIME, TRUTH_PLANTS, truth_plant
from ..sim import roll_doublet, simulate
from ..sim.linear.result import SimulationResult
from ..sim.linear.scenario import Scenario
from ..status import RunStatus
from .config import DEFAULT_MODEL, ControllerConfig, aircraft_model, is_ultrastick
from .registry import CONFIGS, REGISTRY

COMPARED = tuple(REGISTRY)
"""Controller ids of the comparison, in the thesis' order (the registry's)."""
EXTRA_OF = {name: item.extra for name, item in REGISTRY.items() if item.extra is not None}
"""The optional extra a controller needs (from the registry)."""


NONLINEAR = "nonlinear"
"""Plant id of the JSBSim 6-DOF aircraft (docs/theory/nonlinear-flight.md; the ``[sim]`` extra)."""
PLANTS = (*TRUTH_PLANTS, NONLINEAR)


def resolve_plants(plant: str) -> tuple[str, ...]:
    """Plant ids for a ``--plant`` option value: one id, a comma list, or ``all`` (every linear truth plant).

    Parameters
    ----------
    plant : str
        ``"thesis"``, ``"design,sideslip"``, ``"all"``, ``"nonlinear"``, ...; repeated ids count once.

    Returns
    -------
    tuple of str
        The plant ids in the order given.

    Raises
    ------
    InvalidValueError
        An id that is not a plant (the message lists the allowed ones).

    Examples
    --------
    >>> resolve_plants("all")
    ('design', 'thesis', 'sideslip')
    >>> resolve_plants("thesis, nonlinear, thesis")
    ('thesis', 'nonlinear')
    """
    chosen: list[str] = []
    for item in (part.strip() for part in str(plant).split(",")):
        names = TRUTH_PLANTS if item == "all" else (item,)
        for name in names:
            if name not in PLANTS:
                raise InvalidValueError(f"plant must be one of {(*PLANTS, 'all')} or a comma list of them; "
                                        f"got {item!r}")
            if name not in chosen:
                chosen.append(name)
    return tuple(chosen)


def _fly_nonlinear(controller: Controller, scenario: Scenario) -> SimulationResult:
    """The roll doublet on the trimmed JSBSim aircraft at 17 m/s (docs/theory/nonlinear-flight.md)."""
    from ..models.flight import JSBSimAircraft
    from ..sim.fixed_wing.doublet import fly_roll_doublet

    return fly_roll_doublet(JSBSimAircraft(), controller, scenario)


def _truth_plant(plant_id: str, configs: dict[str, ControllerConfig]) -> SampledPlant:
    """The truth plant of the compared configurations' model (they share one; the package's by default)."""
    models = {config.parameters for config in configs.values()}
    if len(models) > 1:
        raise InvalidValueError(f"the compared configurations name different models: {sorted(models)}")
    return next(iter(configs.values())).truth_plant(plant_id) if models - {DEFAULT_MODEL} else truth_plant(plant_id)


def default_configs(model: str = DEFAULT_MODEL) -> dict[str, ControllerConfig]:
    """The tuned default configuration of every compared controller, on the aircraft model ``model``.

    ``model`` is a ``parameters`` value (:func:`~uavtrack.experiments.config.model_source`).
    """
    if model == DEFAULT_MODEL:
        return {name: CONFIGS[name]() for name in COMPARED if name in CONFIGS}
    return {name: CONFIGS[name]().with_model(model) for name in COMPARED if name in CONFIGS}


def check_plants(plants: Sequence[str], model: str) -> None:
    """Refuse, in one line, a plant the model cannot give.

    ``nonlinear`` flies the JSBSim Ultrastick 25e: only with a packaged Ultrastick model; ``sideslip`` needs the
    model's 4-state form.
    """
    if model == DEFAULT_MODEL:
        return
    if NONLINEAR in plants and not is_ultrastick(model):
        raise InvalidValueError(f"--plant nonlinear flies the JSBSim Ultrastick 25e only; --model {model} is not "
                                "an Ultrastick model (NOMINAL, MOD1, MOD2, MOD3)")
    if "sideslip" in plants:
        aircraft = aircraft_model(model)
        if aircraft.sideslip_A is None:
            raise InvalidValueError(f"--plant sideslip: model {aircraft.name} ({model}) has no 4-state form "
                                    "([four_state] or [four_state_beta]); choose --plant design,thesis")


def run_comparison(
    plants: Sequence[str],
    *,
    disturbances: bool = False,
    configs: dict[str, ControllerConfig] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Run every controller on every plant; with ``disturbances`` also the disturbed doublet.

    A controller whose optional dependency is missing gets no row; ``Comparison.unavailable``
    says why.

    Parameters
    ----------
    plants : sequence of str
        Truth-plant ids (see :func:`resolve_plants`); ``"nonlinear"`` flies the undisturbed doublet only.
    disturbances : bool
        Also run the doublet with the roll and yaw torque steps.
    configs : dict of str to ControllerConfig, optional
        Controller id -> configuration; default :func:`default_configs` (every compared controller).
    progress : callable, optional
        Called with a line of text before each run.

    Returns
    -------
    Comparison
        One run per controller, plant and disturbance setting (metrics ``None`` when the run failed),
        the unavailable controllers with the reason, and the settings used.

    Examples
    --------
    The LQ tracker and the PID on the "thesis" plant, without disturbances:

    >>> from uavtrack.experiments.registry import CONFIGS
    >>> configs = {name: CONFIGS[name]() for name in ("lq-tracker", "pid")}
    >>> comparison = run_comparison(["thesis"], configs=configs)
    >>> [(run.controller, run.plant, run.state_dim) for run in comparison.runs]
    [('lq-tracker', 'thesis', 5), ('pid', 'thesis', 2)]
    >>> run = comparison.run("lq-tracker", "thesis")
    >>> run.metrics.saturated, round(run.metrics.Ts1_s, 2), round(run.metrics.Ts2_s, 2)
    (False, 0.84, 0.88)
    """
    chosen = configs if configs is not None else default_configs()
    settings = (False, True) if disturbances else (False,)
    built: dict[tuple[str, bool], Controller] = {}
    unavailable: list[tuple[str, str]] = []
    for name, config in chosen.items():
        try:
            for disturbed in settings:
                built[name, disturbed] = config.disturbance_controller() if disturbed else config.controller()
        except ImportError as exc:
            extra = EXTRA_OF.get(name)
            hint = f"install uavtrack[{extra}]" if extra else str(exc)
            unavailable.append((name, f"not available ({hint})"))
    runs = []
    for plant_id in plants:
        nonlinear = plant_id == NONLINEAR
        plant = None if nonlinear else _truth_plant(plant_id, chosen)
        # the 6-DOF aircraft has no torque-step input: it flies the undisturbed doublet only
        for disturbed in (False,) if nonlinear else settings:
            scenario = roll_doublet(SAMPLE_TIME if plant is None else plant.dt, disturbances=disturbed)
            for (name, setting), controller in built.items():
                if setting != disturbed:
                    continue
                if progress is not None:
                    progress(f"{name} on {plant_id}{' (disturbed)' if disturbed else ''}")
                result = _fly_nonlinear(controller, scenario) if plant is None else simulate(plant, controller,
                                                                                             scenario)
                metrics = roll_doublet_metrics(result) if result.status == RunStatus.OK else None
                runs.append(ComparisonRun(name, plant_id, disturbed, controller.state_dim, metrics, result,
                                          getattr(controller, "state_description", "")))
    settings_used: dict[str, object] = {
        "plants": list(plants), "disturbances": disturbances, "controllers": list(chosen),
        "designs": {name: c.to_json() for name, c in chosen.items()}}
    records = {c.parameters: c.model_record() for c in chosen.values()}
    if set(records) - {DEFAULT_MODEL}:
        settings_used["model"] = next(iter(records.values()))
    return Comparison(tuple(runs), tuple(unavailable), settings_used)
