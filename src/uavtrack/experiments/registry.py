"""The controller registry: one entry per lateral controller id, read by every command.

``uavtrack design`` and ``uavtrack tune`` take their controller ids from it, ``compare`` its order, its
optional extras and its figure groups, ``robustness run`` the controllers the robustness kernel can run,
and ``export`` the form each controller exports as. Adding a controller is one design module (a result
on :class:`~uavtrack.design.result.DesignResult`), its configuration class in
:mod:`uavtrack.experiments.config` and one :class:`ControllerEntry` in :data:`REGISTRY`; the conformance
test (``tests/design/test_registry_conformance.py``) then runs it through the common checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..errors import InvalidValueError
from .config import (
    ControllerConfig,
    FFConfig,
    HinfConfig,
    IntegralFFConfig,
    LQServoConfig,
    LQTrackerConfig,
    MinimaxConfig,
    MPCConfig,
    PIDConfig,
    SimpleLQConfig,
)

__all__ = ["CONFIGS", "REGISTRY", "ControllerEntry", "disturbance_exportable", "entry", "piecewise_ids",
           "plot_groups", "robust_ids"]


@dataclass(frozen=True)
class ControllerEntry:
    """What the commands need to know about one controller id.

    Attributes
    ----------
    id : str
        The controller id of the commands (``lq-tracker``, ``pid``, ...); equal to ``config.controller_id``.
    config : type of ControllerConfig
        Its configuration class (defaults: the tuned nominal design; ``design()`` returns a
        :class:`~uavtrack.design.result.DesignResult`).
    label : str
        Human name (reports, documentation).
    short : str
        Two- or three-letter tag (the robustness progress line: ``LQ``, ``MM``).
    plot_group : str or None
        The ``compare`` figure group the controller is drawn in (``group1``, ``group2``); ``None`` with
        ``in_every_group``.
    in_every_group : bool
        Drawn in every figure group, after the group's own controllers (the two trackers).
    robust : bool
        The robustness kernel can run it (``uavtrack robustness run --controller``).
    form : {"linear", "piecewise"}
        How its nominal controller exports: its linear form (linear apart from the command saturation,
        :func:`~uavtrack.sim.robust.linear_form.linear_form`) or its piecewise-linear form (conditional
        integration: anti-windup that freezes an integrator, :func:`~uavtrack.export.piecewise.piecewise_form`).
    disturbance_linear : bool
        Its disturbance variant (``disturbance_controller()``) has a linear form, so ``export --variant
        disturbance`` exports it (the UDEB variants do not: two saturations in series).
    extra : str or None
        The optional extra of the package its design needs (``robust``: slycot), ``None`` for none.
    """

    id: str
    config: type[ControllerConfig]
    label: str
    short: str
    plot_group: str | None
    in_every_group: bool
    robust: bool
    form: Literal["linear", "piecewise"]
    disturbance_linear: bool
    extra: str | None = None

    def __post_init__(self) -> None:
        if self.config.controller_id != self.id:
            raise ValueError(f"registry entry {self.id!r} names {self.config.__name__}, whose controller_id is "
                             f"{self.config.controller_id!r}")
        if (self.plot_group is None) != self.in_every_group:
            raise ValueError(f"registry entry {self.id!r}: give a plot_group or in_every_group, not both or neither")

    @property
    def has_linear_form(self) -> bool:
        """Whether the nominal controller has a linear form (``form == "linear"``)."""
        return self.form == "linear"


REGISTRY: dict[str, ControllerEntry] = {entry.id: entry for entry in (
    ControllerEntry("lq-tracker", LQTrackerConfig, "LQ tracker", "LQ", None, True, True, "linear", True),
    ControllerEntry("ff", FFConfig, "feedforward (FF)", "FF", "group1", False, False, "linear", False),
    ControllerEntry("integral-ff", IntegralFFConfig, "integral feedforward", "IFF", "group1", False, False,
                    "piecewise", False),
    ControllerEntry("simple-lq", SimpleLQConfig, "simple LQ", "SLQ", "group1", False, False, "linear", False),
    ControllerEntry("pid", PIDConfig, "PID with yaw damper", "PID", "group1", False, False, "piecewise", False),
    ControllerEntry("lq-servo", LQServoConfig, "LQ servo", "LQS", "group2", False, False, "piecewise", False),
    ControllerEntry("mpc", MPCConfig, "static-gain MPC", "MPC", "group2", False, False, "linear", True),
    ControllerEntry("hinf", HinfConfig, "H-infinity", "HI", "group2", False, False, "linear", True, extra="robust"),
    ControllerEntry("minimax", MinimaxConfig, "LQ minimax tracker", "MM", None, True, True, "linear", True),
)}
"""Controller id -> entry, in the thesis' order (the order of ``compare``'s tables and of the choices)."""

CONFIGS: dict[str, type[ControllerConfig]] = {name: item.config for name, item in REGISTRY.items()}
"""Controller id -> configuration class (from :data:`REGISTRY`)."""


def entry(controller: str) -> ControllerEntry:
    """The registry entry of a controller id.

    Raises
    ------
    InvalidValueError
        For an id that is not registered (the message lists the ids).

    Examples
    --------
    >>> entry("minimax").short
    'MM'
    """
    if controller not in REGISTRY:
        raise InvalidValueError(f"controller must be one of {tuple(REGISTRY)}; got {controller!r}")
    return REGISTRY[controller]


def robust_ids() -> tuple[str, ...]:
    """The controllers the robustness kernel can run, in registry order.

    Examples
    --------
    >>> robust_ids()
    ('lq-tracker', 'minimax')
    """
    return tuple(name for name, item in REGISTRY.items() if item.robust)


def piecewise_ids() -> tuple[str, ...]:
    """The controllers that export as a piecewise-linear form (conditional integration), in registry order.

    Examples
    --------
    >>> piecewise_ids()
    ('integral-ff', 'pid', 'lq-servo')
    """
    return tuple(name for name, item in REGISTRY.items() if item.form == "piecewise")


def disturbance_exportable() -> tuple[str, ...]:
    """The controllers whose disturbance variant has a linear form (``export --variant disturbance``).

    Examples
    --------
    >>> disturbance_exportable()
    ('lq-tracker', 'mpc', 'hinf', 'minimax')
    """
    return tuple(name for name, item in REGISTRY.items() if item.disturbance_linear)


def plot_groups() -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The ``compare`` figure groups: each group's own controllers, then those drawn in every group.

    Returns
    -------
    tuple of (str, tuple of str)
        ``(group, controller ids)`` in the order the groups first appear in :data:`REGISTRY`.

    Examples
    --------
    >>> for group, members in plot_groups():
    ...     print(group, members)
    group1 ('ff', 'integral-ff', 'simple-lq', 'pid', 'lq-tracker', 'minimax')
    group2 ('lq-servo', 'mpc', 'hinf', 'lq-tracker', 'minimax')
    """
    everywhere = tuple(name for name, item in REGISTRY.items() if item.in_every_group)
    groups = dict.fromkeys(item.plot_group for item in REGISTRY.values() if item.plot_group is not None)
    return tuple((group, (*(name for name, item in REGISTRY.items() if item.plot_group == group), *everywhere))
                 for group in groups)
