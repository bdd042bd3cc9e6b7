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
from ..models.ultrastick import TRUTH_PLANTS, truth_plant
from ..sim import roll_doublet, simulate
from .config import CONFIGS, ControllerConfig

COMPARED = ("lq-tracker", "ff", "integral-ff", "simple-lq", "pid", "lq-servo", "mpc", "hinf", "minimax")
"""Controller ids of the comparison, in the thesis' order."""
EXTRA_OF = {"hinf": "robust"}
"""The optional extra a controller needs."""


def resolve_plants(plant: str) -> tuple[str, ...]:
    """Plant ids for a ``--plant`` option value (``all`` = every linear truth plant)."""
    if plant == "all":
        return TRUTH_PLANTS
    if plant not in TRUTH_PLANTS:
        raise InvalidValueError(f"plant must be one of {(*TRUTH_PLANTS, 'all')}; got {plant!r}")
    return (plant,)


def default_configs() -> dict[str, ControllerConfig]:
    """The tuned default configuration of every compared controller."""
    return {name: CONFIGS[name]() for name in COMPARED if name in CONFIGS}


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
        plant = truth_plant(plant_id)
        for disturbed in settings:
            scenario = roll_doublet(plant.dt, disturbances=disturbed)
            for (name, setting), controller in built.items():
                if setting != disturbed:
                    continue
                if progress is not None:
                    progress(f"{name} on {plant_id}{' (disturbed)' if disturbed else ''}")
                result = simulate(plant, controller, scenario)
                metrics = roll_doublet_metrics(result) if result.status == "ok" else None
                runs.append(ComparisonRun(name, plant_id, disturbed, controller.state_dim, metrics, result,
                                          getattr(controller, "state_description", "")))
    settings_used: dict[str, object] = {
        "plants": list(plants), "disturbances": disturbances, "controllers": list(chosen),
        "designs": {name: c.model_dump() for name, c in chosen.items()}}
    return Comparison(tuple(runs), tuple(unavailable), settings_used)
