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
from ..models.ultrastick import INPUT_LIMITS, TRUTH_PLANTS, truth_plant
from ..sim import roll_doublet, simulate
from .config import LQTrackerConfig

MEASURED_STATES = (0, 1, 2)
"""The design-model states a lateral controller measures: ``p, r, phi``."""


def lq_tracker_controller(config: LQTrackerConfig | None = None) -> Controller:
    """The nominal LQ tracker on the controller protocol (measures ``p, r, phi``)."""
    tracker = (config or LQTrackerConfig()).design()
    return tracker.controller(measured=MEASURED_STATES, input_limits=INPUT_LIMITS, name="lq-tracker")


ControllerFactory = Callable[[], Controller]


def default_controllers(config: LQTrackerConfig | None = None) -> dict[str, ControllerFactory]:
    """Controller id -> factory of the controllers this version compares."""
    return {"lq-tracker": lambda: lq_tracker_controller(config)}


def resolve_plants(plant: str) -> tuple[str, ...]:
    """Plant ids for a ``--plant`` option value (``all`` = every linear truth plant)."""
    if plant == "all":
        return TRUTH_PLANTS
    if plant not in TRUTH_PLANTS:
        raise InvalidValueError(f"plant must be one of {(*TRUTH_PLANTS, 'all')}; got {plant!r}")
    return (plant,)


def run_comparison(
    plants: Sequence[str],
    *,
    disturbances: bool = False,
    controllers: dict[str, ControllerFactory] | None = None,
    progress: Callable[[str], None] | None = None,
) -> Comparison:
    """Run every controller on every plant; with ``disturbances`` also the disturbed doublet."""
    factories = controllers if controllers is not None else default_controllers()
    settings = (False, True) if disturbances else (False,)
    built: dict[str, Controller] = {}
    unavailable: list[tuple[str, str]] = []
    for name, factory in factories.items():
        try:
            built[name] = factory()
        except ImportError as exc:
            unavailable.append((name, f"not available ({exc})"))
    runs = []
    for plant_id in plants:
        plant = truth_plant(plant_id)
        for disturbed in settings:
            scenario = roll_doublet(plant.dt, disturbances=disturbed)
            for name, controller in built.items():
                if progress is not None:
                    progress(f"{name} on {plant_id}{' (disturbed)' if disturbed else ''}")
                result = simulate(plant, controller, scenario)
                metrics = roll_doublet_metrics(result) if result.status == "ok" else None
                runs.append(ComparisonRun(name, plant_id, disturbed, controller.state_dim, metrics, result))
    config = {"plants": list(plants), "disturbances": disturbances, "controllers": list(factories)}
    return Comparison(tuple(runs), tuple(unavailable), config)
