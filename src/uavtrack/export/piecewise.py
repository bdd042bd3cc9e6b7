"""The piecewise-linear form of a controller with conditional-integration anti-windup (docs/theory/c-export.md).

``integral-ff`` and ``lq-servo`` (:class:`~uavtrack.design.baselines.state_feedback.StateFeedbackController`
with a roll-error integrator) and ``pid`` (:class:`~uavtrack.design.baselines.pid.PIDController`) are linear
apart from the command saturation and one switch: in each sample the integrator either integrates or is
frozen. Each of the two branches is a linear form (:class:`~uavtrack.sim.robust.linear_form.LinearForm`),

    u_k   = sat(C_b m_k + D_y,b y_k + D_now,b r_k + D_next,b r_k+1)
    m_k+1 = A_b m_k + B_y,b y_k + B_now,b r_k + B_next,b r_k+1 + B_u,b u_k,     b = integrating or frozen,

and the branch follows from test quantities ``z = G m + H_y y + H_now r_k + H_next r_k+1`` and caps ``c``:

- state feedback: ``z`` is the demand and ``c`` the limits; frozen unless ``-c <= z <= c`` for every command
  (Python's ``demand == clip(demand)``), so a NaN demand freezes;
- PID: ``z = (K_i e_I,new, K_p e + K_i e_I,new - K_d p)``, ``c = (windup_fraction delta_a_max, delta_a_max)``;
  frozen when ``z_j > c_j`` or ``z_j < -c_j`` for some ``j`` (Python's ``|z| > c``), so a NaN does not freeze.

:func:`piecewise_form` derives the matrices from the design objects (gains, reconstruction rows, ``dt``)
and the *touch patterns*: which products Python actually forms. A NaN spreads through a matrix product
even where the entry is 0, but not through a term Python never computes (the frozen integrator ``x_I + 0``
does not see the measurement; the PID never reads ``r_k+1``); the C code forms exactly the touched products.
The result is checked against the controller's own ``step`` on random inputs that take both branches and on
a NaN in each input in turn, like :func:`~uavtrack.sim.robust.linear_form.linear_form`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray
from .._validation import readonly
from ..design.baselines.pid import PIDController
from ..design.baselines.state_feedback import TRACKED_ROLL, StateFeedbackController
from ..design.controller import Controller
from ..sim.robust.linear_form import LinearForm

__all__ = ["FORM_FIELDS", "TEST_FIELDS", "PiecewiseForm", "SwitchTest", "piecewise_form"]

FORM_FIELDS = ("C", "D_y", "D_now", "D_next", "A", "B_y", "B_now", "B_next", "B_u")
"""The matrices of a branch, in the order of the generated code."""
TEST_FIELDS = ("G", "H_y", "H_now", "H_next")
"""The matrices of the test quantities (on ``m``, ``y``, ``r_k``, ``r_k+1``)."""
_CHECK_TOLERANCE = 1e-9
_N_REFERENCE = 2


@dataclass(frozen=True, eq=False)
class SwitchTest:
    """The switching test: ``z = G m + H_y y + H_now r_k + H_next r_k+1`` against ``caps``.

    ``nan_freezes`` True: frozen unless ``-caps <= z <= caps`` everywhere (a NaN freezes); False: frozen when
    ``z > caps`` or ``z < -caps`` somewhere (a NaN does not freeze). ``touch`` holds the products formed.
    """

    G: FloatArray
    H_y: FloatArray
    H_now: FloatArray
    H_next: FloatArray
    caps: FloatArray
    nan_freezes: bool
    touch: dict[str, FloatArray] = field(repr=False)

    def frozen(self, z: FloatArray) -> FloatArray:
        """Whether the test quantities ``z (..., t)`` freeze the integrator (``(...,)`` booleans)."""
        if self.nan_freezes:
            return ~np.all((z >= -self.caps) & (z <= self.caps), axis=-1)
        return np.any((z > self.caps) | (z < -self.caps), axis=-1)


@dataclass(frozen=True, eq=False)
class PiecewiseForm:
    """The two branches, their touch patterns, the switching test and the integrator's memory index."""

    integrating: LinearForm
    frozen: LinearForm
    touch_integrating: dict[str, FloatArray] = field(repr=False)
    touch_frozen: dict[str, FloatArray] = field(repr=False)
    tests: SwitchTest
    integrator: int
    kind: str
    """``"state-feedback"`` or ``"pid"``."""

    @property
    def limits(self) -> FloatArray:
        """The command limits."""
        return self.integrating.limits

    @property
    def n_memory(self) -> int:
        """The memory size ``n_c``."""
        return int(self.integrating.A.shape[0])

    def branch(self, frozen: bool) -> tuple[LinearForm, dict[str, FloatArray]]:
        """The linear form and the touch pattern of one branch."""
        return (self.frozen, self.touch_frozen) if frozen else (self.integrating, self.touch_integrating)

    def test_values(self, memory: FloatArray, y: FloatArray, r_now: FloatArray, r_next: FloatArray
                    ) -> FloatArray:
        """The test quantities ``z (N, t)`` for a batch, with the touched products only."""
        t = self.tests
        return _apply([(t.G, t.touch["G"], memory), (t.H_y, t.touch["H_y"], y), (t.H_now, t.touch["H_now"], r_now),
                       (t.H_next, t.touch["H_next"], r_next)])

    def step(self, memory: FloatArray, y: FloatArray, r_now: FloatArray, r_next: FloatArray
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """One sample for a batch ``memory (N, n_c)``, ``y (N, p)``, ``r (N, 2)``: ``(u, memory_next, frozen)``.

        Examples
        --------
        >>> from uavtrack.experiments.config import CONFIGS
        >>> form = piecewise_form(CONFIGS["pid"]().controller())
        >>> y, r = np.array([[0.0, 0.0, 0.1]]), np.zeros((1, 2))
        >>> _, m, frozen = form.step(np.array([[0.05, 0.0, 0.0]]), y, r, r)
        >>> bool(frozen[0]), float(m[0, 0])  # K_i e_I beyond its cap: the integrator holds 0.05
        (True, 0.05)
        >>> _, m, frozen = form.step(np.zeros((1, 3)), y, r, r)
        >>> bool(frozen[0]), round(float(m[0, 0]), 6)  # it integrates e dt = -0.1 x 0.04
        (False, -0.004)
        """
        memory, y, r_now, r_next = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (memory, y, r_now, r_next))
        frozen = self.tests.frozen(self.test_values(memory, y, r_now, r_next))
        u = np.empty((memory.shape[0], self.limits.size))
        memory_next = np.empty_like(memory)
        for value in (False, True):
            rows = frozen == value
            if not np.any(rows):
                continue
            form, touch = self.branch(value)
            args = memory[rows], y[rows], r_now[rows], r_next[rows]
            u[rows], memory_next[rows] = branch_step(form, touch, *args)
        return u, memory_next, frozen


def _apply(terms: list[tuple[FloatArray, FloatArray, FloatArray]]) -> FloatArray:
    """``sum over terms of M v`` with only the touched products (an untouched NaN input does not spread)."""
    total: FloatArray | None = None
    for matrix, touch, vector in terms:
        products = np.where(touch, matrix[None] * vector[:, None, :], 0.0)
        part = products.sum(axis=-1)
        total = part if total is None else total + part
    assert total is not None
    return total


def branch_step(form: LinearForm, touch: dict[str, FloatArray], memory: FloatArray, y: FloatArray,
                r_now: FloatArray, r_next: FloatArray) -> tuple[FloatArray, FloatArray]:
    """One sample of one branch for a batch: ``(u, memory_next)`` with the touched products only."""
    demand = _apply([(form.C, touch["C"], memory), (form.D_y, touch["D_y"], y), (form.D_now, touch["D_now"], r_now),
                     (form.D_next, touch["D_next"], r_next)])
    u = np.clip(demand, -form.limits, form.limits)
    memory_next = _apply([(form.A, touch["A"], memory), (form.B_y, touch["B_y"], y),
                          (form.B_now, touch["B_now"], r_now), (form.B_next, touch["B_next"], r_next),
                          (form.B_u, touch["B_u"], u)])
    return u, memory_next


def _touch(form: LinearForm, **overrides: FloatArray) -> dict[str, FloatArray]:
    touch = {name: np.ones(getattr(form, name).shape, dtype=bool) for name in FORM_FIELDS}
    touch.update({name: np.asarray(value, dtype=bool) for name, value in overrides.items()})
    return {name: readonly(value) for name, value in touch.items()}


def _linear(limits: FloatArray, **matrices: FloatArray) -> LinearForm:
    return LinearForm(limits=readonly(limits), **{name: readonly(value) for name, value in matrices.items()})


def _state_feedback(controller: StateFeedbackController) -> PiecewiseForm | None:
    design, reconstruction = controller.design, controller.reconstruction
    if not design.integral or controller.input_limits is None or design.K_I.shape[1] != 1:
        return None
    n, measured, internal = reconstruction.n, reconstruction.measured, reconstruction.internal
    p, ni, nu = measured.size, internal.size, design.K.shape[0]
    nc, integrator = ni + 1, ni
    S_y, S_m = np.eye(n)[:, measured], np.eye(n)[:, internal]
    A_int, B_int = reconstruction.internal_rows
    dt, roll = float(design.system.dt or 0.0), design.system.C[TRACKED_ROLL]
    command = {"C": np.hstack([-design.K @ S_m, -design.K_I]), "D_y": -design.K @ S_y,
               "D_now": np.zeros((nu, _N_REFERENCE)), "D_next": np.array(design.K_ref, dtype=float)}

    def memory_rows(integrating: bool) -> dict[str, FloatArray]:
        A, B_y = np.zeros((nc, nc)), np.zeros((nc, p))
        B_now, B_u = np.zeros((nc, _N_REFERENCE)), np.zeros((nc, nu))
        A[:ni, :ni], B_y[:ni], B_u[:ni] = A_int @ S_m, A_int @ S_y, B_int
        A[integrator, integrator] = 1.0
        if integrating:  # x_I + dt (c_phi x^ - phi_ref)
            A[integrator, :ni], B_y[integrator] = dt * roll @ S_m, dt * roll @ S_y
            B_now[integrator, TRACKED_ROLL] = -dt
        return {"A": A, "B_y": B_y, "B_now": B_now, "B_next": np.zeros((nc, _N_REFERENCE)), "B_u": B_u}

    limits = np.asarray(controller.input_limits, dtype=float)
    forms = {b: _linear(limits, **command, **memory_rows(b)) for b in (True, False)}
    # the products Python forms: matrix products (NaN spreads through a 0 entry) by block
    internal_rows = np.arange(nc) < ni
    A_touch = np.zeros((nc, nc), dtype=bool)
    A_touch[:ni, :ni] = True
    A_touch[integrator, integrator] = True
    B_now_touch = np.zeros((nc, _N_REFERENCE), dtype=bool)
    shared = {"D_now": np.zeros((nu, _N_REFERENCE), bool), "B_next": np.zeros((nc, _N_REFERENCE), bool),
              "B_u": np.repeat(internal_rows[:, None], nu, axis=1)}
    frozen_touch = _touch(forms[False], A=A_touch, B_y=np.repeat(internal_rows[:, None], p, axis=1),
                          B_now=B_now_touch, **shared)
    A_int_touch, B_now_int_touch = A_touch.copy(), B_now_touch.copy()
    A_int_touch[integrator] = True
    B_now_int_touch[integrator, TRACKED_ROLL] = True
    integrating_touch = _touch(forms[True], A=A_int_touch, B_now=B_now_int_touch, **shared)
    tests = SwitchTest(G=forms[True].C, H_y=forms[True].D_y, H_now=forms[True].D_now, H_next=forms[True].D_next,
                  caps=readonly(limits), nan_freezes=True,
                  touch={"G": integrating_touch["C"], "H_y": integrating_touch["D_y"],
                         "H_now": integrating_touch["D_now"], "H_next": integrating_touch["D_next"]})
    return PiecewiseForm(forms[True], forms[False], integrating_touch, frozen_touch, tests, integrator,
                         "state-feedback")


def _pid(controller: PIDController) -> PiecewiseForm | None:
    d = controller.design
    if controller.input_limits is None:
        return None
    K_p, K_i, K_d, dt, pole, gain = d.K_p, d.K_i, d.K_d, d.dt, d.yaw_pole, d.yaw_gain
    nc, nu = 3, 2  # y = [p, r, phi]; memory [e_I, r_prev, delta_r_prev]

    def rows(integrating: bool) -> dict[str, FloatArray]:
        k_e = K_p + K_i * dt if integrating else K_p  # delta_a = K_p e + K_i e_I - K_d p, e_I new or old
        C = np.array([[K_i, 0.0, 0.0], [0.0, -gain, pole]])
        D_y = np.array([[-K_d, 0.0, -k_e], [0.0, gain, 0.0]])
        D_now = np.array([[k_e, 0.0], [0.0, 0.0]])
        A = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, -gain, pole]])
        B_y = np.array([[0.0, 0.0, -dt if integrating else 0.0], [0.0, 1.0, 0.0], [0.0, gain, 0.0]])
        B_now = np.array([[dt if integrating else 0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
        return {"C": C, "D_y": D_y, "D_now": D_now, "D_next": np.zeros((nu, _N_REFERENCE)), "A": A, "B_y": B_y,
                "B_now": B_now, "B_next": np.zeros((nc, _N_REFERENCE)), "B_u": np.zeros((nc, nu))}

    limits = np.asarray(controller.input_limits, dtype=float)
    forms = {b: _linear(limits, **rows(b)) for b in (True, False)}
    # every PID expression is elementwise: exactly the signals each line of its step reads
    common = {"C": np.array([[1, 0, 0], [0, 1, 1]]), "D_y": np.array([[1, 0, 1], [0, 1, 0]]),
              "D_now": np.array([[1, 0], [0, 0]]), "D_next": np.zeros((nu, 2)), "B_next": np.zeros((nc, 2)),
              "B_u": np.zeros((nc, nu)), "A": np.array([[1, 0, 0], [0, 0, 0], [0, 1, 1]])}
    touches = {b: _touch(forms[b], **common, B_y=np.array([[0, 0, 1 if b else 0], [0, 1, 0], [0, 1, 0]]),
                         B_now=np.array([[1 if b else 0, 0], [0, 0], [0, 0]]))
               for b in (True, False)}
    G = np.array([[K_i, 0.0, 0.0], [K_i, 0.0, 0.0]])
    H_y = np.array([[0.0, 0.0, -K_i * dt], [-K_d, 0.0, -(K_p + K_i * dt)]])
    H_now = np.array([[K_i * dt, 0.0], [K_p + K_i * dt, 0.0]])
    tests = SwitchTest(G=readonly(G), H_y=readonly(H_y), H_now=readonly(H_now), H_next=readonly(np.zeros((2, 2))),
                  caps=readonly([d.windup_fraction * d.aileron_limit, d.aileron_limit]), nan_freezes=False,
                  touch={"G": readonly(np.array([[1, 0, 0], [1, 0, 0]], bool)),
                         "H_y": readonly(np.array([[0, 0, 1], [1, 0, 1]], bool)),
                         "H_now": readonly(np.array([[1, 0], [1, 0]], bool)),
                         "H_next": readonly(np.zeros((2, 2), bool))})
    return PiecewiseForm(forms[True], forms[False], touches[True], touches[False], tests, 0, "pid")


def _reproduces(form: PiecewiseForm, controller: Controller, rng_seed: int) -> bool:
    """The form against ``controller.step``: random inputs taking both branches, then a NaN in each input."""
    rng = np.random.default_rng(rng_seed)
    nc, p = form.n_memory, form.integrating.D_y.shape[1]
    branches = []
    for scale in (0.02, 0.2, 1.0):
        memory = rng.normal(scale=scale, size=(64, nc))
        y = rng.normal(scale=scale, size=(64, p))
        r_now, r_next = rng.normal(scale=scale, size=2), rng.normal(scale=scale, size=2)
        u_ref, m_ref = controller.step(memory, y, r_now, r_next)
        u, m, frozen = form.step(memory, y, np.tile(r_now, (64, 1)), np.tile(r_next, (64, 1)))
        branches.append(frozen)
        size = 1.0 + np.abs(m_ref).max()
        if np.abs(u_ref - u).max() > _CHECK_TOLERANCE * size or np.abs(m_ref - m).max() > _CHECK_TOLERANCE * size:
            return False
    if np.all(np.concatenate(branches)) or not np.any(np.concatenate(branches)):
        return False  # the check must see both branches
    base = np.concatenate([rng.normal(scale=0.01, size=nc + p), rng.normal(scale=0.01, size=4)])
    for j in range(base.size):
        probe = base.copy()
        probe[j] = np.nan
        memory, y, r_now, r_next = np.split(probe, np.cumsum([nc, p, 2]))
        u_ref, m_ref = controller.step(memory[None], y[None], r_now, r_next)
        u, m, _ = form.step(memory[None], y[None], r_now[None], r_next[None])
        if not (np.array_equal(np.isnan(u), np.isnan(u_ref)) and np.array_equal(np.isnan(m), np.isnan(m_ref))):
            return False
    return True


def piecewise_form(controller: Controller, rng_seed: int = 0) -> PiecewiseForm | None:
    """The piecewise-linear form of a conditional-integration controller, or None for any other controller.

    Parameters
    ----------
    controller : Controller
        A state-feedback controller with a roll-error integrator or the PID, with input limits.
    rng_seed : int
        Seed of the check against the controller's own ``step``.

    Returns
    -------
    PiecewiseForm or None
        None for other controllers and for a form that does not reproduce the controller (1e-9, and the NaN
        pattern of every input).

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> form = piecewise_form(CONFIGS["integral-ff"]().controller())
    >>> form.kind, form.n_memory, form.integrator, form.tests.nan_freezes
    ('state-feedback', 6, 5, True)
    >>> piecewise_form(CONFIGS["lq-tracker"]().controller()) is None
    True
    """
    if isinstance(controller, StateFeedbackController):
        form = _state_feedback(controller)
    elif isinstance(controller, PIDController):
        form = _pid(controller)
    else:
        return None
    if form is None or not _reproduces(form, controller, rng_seed):
        return None
    return form
