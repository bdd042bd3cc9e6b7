"""A constrained linear MPC (``cmpc``): a QP solved at every sample by OSQP.

Prediction model (``prediction="buffer"``, the default): the 3-state lateral model ``[p, r, phi]``
in series with the second-order servos (4 states), a yaw-rate washout state for ``r_bar`` and a
buffer of the ``input_delay`` last commands (the known whole-sample input delay, as the UDE uses
it), ZOH-discretized at ``dt``. That is the structure of the "thesis" truth plant, while the other
designs use the Padé design model; ``prediction="pade"`` uses the 8-state Padé design model
(:func:`~uavtrack.models.ultrastick.design_model`) instead, with a one-sample memory of the previous
command for the rate cost.

Cost over the horizon ``N`` (the reference ``r[k+1] = [phi_ref, r_bar_ref]`` held over it)::

    J = sum_{i=1..N} (z_i - T)' Q (z_i - T) + sum_{i=0..N-1} u_i' R u_i + du_i' S du_i
        + (x_N - x_ref)' P_f (x_N - x_ref)

with ``z = [p, phi, r_bar]``, ``T = [0, phi_ref, r_bar_ref]``, ``du_i = u_i - u_{i-1}`` (``u_{-1}``
the last command sent), and ``P_f`` the DARE solution of the same stage cost (``terminal=True``) on
the deviation from the equilibrium ``x_ref`` (``phi = phi_ref``, all else zero). Constraints:
``|u_i| <= limit_fraction * input_limits`` and, optionally, ``|du_i| <= rate_limits * dt``.

Assumptions and limits
----------------------
* Full state: the controller measures ``[p, r, phi]`` and propagates the servo, washout and buffer
  states with its own model from the commands it sent. There is no state estimator and no
  disturbance (offset-free) model yet; with a model error or torque disturbances the steady roll
  error is not removed. The controller is not yet in the controller registry, so no command
  (``compare``, ``fly``, ``robustness``, ``export``) flies it.
* The QP (condensed, ``N m`` variables) is solved by OSQP (``pip install 'uavtrack[mpc]'``),
  warm-started from the previous plan shifted by one sample and the previous duals, with a fixed
  iteration cap. A solve that does not end ``solved`` (failure or cap hit) falls back to the
  previous plan's next command (and clears the duals and ``rho`` of the next warm start); the
  count is kept in the controller memory
  (:meth:`CMPCController.fallbacks`).
* The controller is pure: warm start, OSQP's ``rho`` and the fallback count live in the memory
  array, so a batch gives the same commands as single runs (to solver tolerance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ..._types import ComplexArray, FloatArray
from ..._validation import as_vector, finite_number, readonly, weight_matrix, whole_number
from ...errors import DimensionError, InvalidValueError, MissingDependencyError
from ...models.linear import LinearSystem, append_output_filter, first_order_washout, second_order_lag, series
from ...models.plant import SampledPlant
from ...models.ultrastick import (
    ACTUATOR_DAMPING,
    ACTUATOR_NATURAL_FREQUENCY,
    INPUT_DELAY,
    INPUT_DELAY_STEPS,
    INPUT_LIMITS,
    INPUTS,
    NOMINAL,
    SAMPLE_TIME,
    STATES,
    WASHOUT_CORNER,
    LateralParameters,
    design_model,
    lateral_model,
)
from ..json_values import GainsJson
from ..result import no_estimator

__all__ = ["DEFAULT_HORIZON", "DEFAULT_Q", "DEFAULT_R", "DEFAULT_S", "CMPCController", "CMPCDesign", "design_cmpc"]

DEFAULT_HORIZON = 20
"""Prediction and control horizon ``N`` [samples] (0.8 s at 25 Hz)."""
DEFAULT_Q = np.array([0.0, 2000.0, 20.0])
"""Diagonal weights on the ``[p, phi, r_bar]`` errors per predicted sample (rad, rad/s)."""
DEFAULT_R = np.array([1.0, 1.0])
"""Diagonal weights on the command levels ``[delta_a, delta_r]`` (rad)."""
DEFAULT_S = np.array([20.0, 20.0])
"""Diagonal weights on the command moves ``du`` per sample (rad)."""
DEFAULT_LIMIT_FRACTION = 0.9
"""Fraction of the surface limits the commands are constrained to."""
DEFAULT_MAX_ITER = 400
"""OSQP's iteration cap per sample."""
DEFAULT_EPS = 1e-6
"""OSQP's absolute and relative tolerances."""

_SOLVED = 1
"""OSQP's ``status_val`` of a solved problem (``osqp.SolverStatus.OSQP_SOLVED``)."""


def _osqp() -> Any:
    """The ``osqp`` module, or a :class:`MissingDependencyError` naming the extra."""
    try:
        import osqp
    except ImportError as exc:
        raise MissingDependencyError("the constrained MPC (cmpc) needs osqp: pip install 'uavtrack[mpc]'") from exc
    return osqp


def _buffer_model(params: LateralParameters, dt: float, delay: int, natural_frequency: float, damping: float,
                  washout: float) -> tuple[LinearSystem, int]:
    """Discrete ``[p, r, phi, servo x4, r_washout]`` with outputs ``[p, r, phi, r_bar]``; delay in samples."""
    airframe = lateral_model(params)
    lag = second_order_lag(natural_frequency, damping, INPUTS)
    actuated = series(lag, airframe)
    actuated = actuated.reorder_states((*airframe.state_names, *actuated.state_names[:lag.n]))
    washed = append_output_filter(actuated, first_order_washout(washout, "r", "r_bar"), ["r"])
    return washed.discretize(dt), delay


def _augment(system: LinearSystem, delay: int) -> tuple[FloatArray, FloatArray, int]:
    """``(A_z, B_z, L)``: the model with a command buffer of ``L = max(delay, 1)`` samples appended.

    Buffer entry 0 is the oldest command; with ``delay >= 1`` it drives the model, with ``delay = 0``
    the command drives the model directly and the buffer only remembers ``u[k-1]``. The newest entry
    (``L - 1``) is always ``u[k-1]``.
    """
    n, m = system.n, system.m
    L = max(delay, 1)
    nz = n + L * m
    A = np.zeros((nz, nz))
    B = np.zeros((nz, m))
    A[:n, :n] = system.A
    if delay >= 1:
        A[:n, n:n + m] = system.B
    else:
        B[:n] = system.B
    for j in range(L - 1):  # shift: entry j <- entry j + 1
        A[n + j * m:n + (j + 1) * m, n + (j + 1) * m:n + (j + 2) * m] = np.eye(m)
    B[n + (L - 1) * m:] = np.eye(m)
    return A, B, L


@dataclass(frozen=True, eq=False)
class CMPCDesign(GainsJson):
    """Result of :func:`design_cmpc`: the condensed QP data (read-only arrays) and the solver settings.

    The QP in the plan ``U = [u_0; ...; u_{N-1}]`` is ``min 1/2 U' H U + (F_z z + F_r r)' U`` subject to
    ``l <= A_c U <= u`` (box rows, then rate rows), with ``z`` the augmented prediction state
    ``[model states, command buffer]`` and ``r = [phi_ref, r_bar_ref]`` held over the horizon.
    """

    prediction: str
    system: LinearSystem
    """The discrete model before the buffer (outputs include ``p``, ``r``, ``phi``)."""
    input_delay: int
    """Whole samples of input delay the buffer holds (0 for the Padé model)."""
    horizon: int
    A_z: FloatArray
    B_z: FloatArray
    C_z: FloatArray
    """``(3, nz)``: ``[p, phi, r_bar]`` of the augmented state."""
    Q: FloatArray
    R: FloatArray
    S: FloatArray
    P_f: FloatArray
    """Terminal weight on the deviation of the model states (zeros without ``terminal``)."""
    H: FloatArray
    F_z: FloatArray
    F_r: FloatArray
    A_c: FloatArray
    box: FloatArray
    """``(m,)`` command bound ``limit_fraction * input_limits``."""
    rate: FloatArray | None
    """``(m,)`` move bound per sample, or ``None``."""
    measured: tuple[int, ...]
    """Indices of ``p, r, phi`` in the model state (what the controller measures)."""
    max_iter: int
    eps: float
    polish: bool
    closed_loop_eigenvalues: ComplexArray
    """Eigenvalues of the unconstrained law's loop on the augmented prediction model."""
    dare_residual: float

    @property
    def state_dim_model(self) -> int:
        """States of the augmented prediction model ``nz``."""
        return int(self.A_z.shape[0])

    @property
    def K_z(self) -> FloatArray:
        """The unconstrained law's first move: ``u_0 = -K_z z + K_r r``."""
        m = self.system.m
        return np.asarray(np.linalg.solve(self.H, self.F_z)[:m])

    @property
    def K_r(self) -> FloatArray:
        """Reference gain of the unconstrained law (see :attr:`K_z`)."""
        m = self.system.m
        return np.asarray(-np.linalg.solve(self.H, self.F_r)[:m])

    @property
    def residuals(self) -> dict[str, float]:
        """``{"DARE": ...}`` of the terminal weight (empty without it)."""
        return {"DARE": self.dare_residual} if np.any(self.P_f) else {}

    def unconstrained_plan(self, z: FloatArray, ref: FloatArray) -> FloatArray:
        """The plan ``U`` without constraints: ``-H^-1 (F_z z + F_r r)`` (``(N m,)``)."""
        return np.asarray(-np.linalg.solve(self.H, self.F_z @ z + self.F_r @ ref))

    def gains(self) -> dict[str, FloatArray]:
        """Weights, QP data and the unconstrained gains by name (writable copies)."""
        names = ("Q", "R", "S", "P_f", "H", "F_z", "F_r", "A_c", "A_z", "B_z", "C_z", "box")
        gains = {name: np.array(getattr(self, name)) for name in names}
        gains["K_z"], gains["K_r"] = self.K_z, self.K_r
        if self.rate is not None:
            gains["rate"] = np.array(self.rate)
        return gains

    def check_plant(self, plant: SampledPlant) -> None:
        """Refuse a plant whose input delay or input count does not match the prediction model's buffer.

        Raises
        ------
        DimensionError
            ``input_delay`` or the number of inputs differ.
        """
        expected = self.input_delay if self.prediction == "buffer" else 0
        if plant.system.m != self.system.m:
            raise DimensionError(f"plant has {plant.system.m} inputs; the cmpc prediction model has {self.system.m}")
        if plant.input_delay != expected:
            raise DimensionError(
                f"input_delay: the cmpc prediction model buffers {expected} samples of delay but plant "
                f"{plant.name!r} delays its input {plant.input_delay} samples")

    def controller(self, *, measured: tuple[int, ...] | None = None, input_limits: ArrayLike | None = None,
                   name: str = "cmpc", estimator: None = None) -> CMPCController:
        """This design on the controller protocol (measures ``[p, r, phi]``; no ``estimator``).

        ``input_limits`` is not used by the QP (its bound is :attr:`box`); given, it must not be
        tighter than the box.
        """
        no_estimator(name, estimator)
        if measured is not None and tuple(int(i) for i in measured) != self.measured:
            raise InvalidValueError(f"cmpc measures the model states {self.measured} ([p, r, phi]); "
                                    f"got measured={tuple(measured)}")
        if input_limits is not None:
            limits = as_vector("input_limits", input_limits, self.system.m, "(one limit per input)")
            if np.any(limits < self.box * (1.0 - 1e-12)):
                raise InvalidValueError(f"input_limits {limits} are tighter than the cmpc box {self.box}; "
                                        "design with those limits instead")
        return CMPCController(self, name)


class CMPCController:
    """A :class:`CMPCDesign` on the controller protocol.

    Memory ``[internal model states, command buffer, plan (N m), duals, rho, fallbacks]``: the model
    states not measured (servo or Padé states, washout), the last ``L`` commands, the previous plan
    and duals (the warm start), OSQP's last step size ``rho`` and the count of fallbacks.
    """

    def __init__(self, design: CMPCDesign, name: str) -> None:
        osqp = _osqp()
        self.design = design
        self.name = name
        n = design.system.n
        m = design.system.m
        self._m = m
        self._n = n
        self._nz = design.state_dim_model
        self._internal = np.array([i for i in range(n) if i not in design.measured], dtype=int)
        self._measured = np.array(design.measured, dtype=int)
        self._nU = design.horizon * m
        self._ncon = design.A_c.shape[0]
        self._newest = slice(self._nz - m, self._nz)
        import scipy.sparse as sparse

        self._solver = osqp.OSQP()
        self._rho0 = 0.1
        self._solver.setup(sparse.csc_matrix(np.triu(design.H)), np.zeros(self._nU), sparse.csc_matrix(design.A_c),
                           -np.ones(self._ncon), np.ones(self._ncon), verbose=False, max_iter=design.max_iter,
                           eps_abs=design.eps, eps_rel=design.eps, polishing=design.polish, rho=self._rho0,
                           adaptive_rho_interval=25, warm_starting=True, check_termination=5)

    @property
    def state_dim(self) -> int:
        """Internal model states plus the command buffer."""
        return int(self._internal.size + (self._nz - self._n))

    @property
    def state_description(self) -> str:
        """What the controller's states are."""
        buffer = (self._nz - self._n) // self._m
        return (f"{self._internal.size} model (servo/Padé, washout) + {buffer}-sample command buffer "
                f"(+ warm start: plan of {self.design.horizon} samples and duals)")

    @property
    def memory_dim(self) -> int:
        """Width of the memory array."""
        return int(self._nz - self._measured.size + self._nU + self._ncon + 2)

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> FloatArray:
        """Zeros, with OSQP's initial ``rho``."""
        memory = np.zeros((*batch_shape, self.memory_dim))
        memory[..., -2] = self._rho0
        return memory

    def fallbacks(self, memory: FloatArray) -> FloatArray:
        """Samples so far whose QP did not solve (the previous plan's next command was sent)."""
        return np.asarray(memory[..., -1])

    def plan(self, memory: FloatArray) -> FloatArray:
        """The plan ``(*batch, N, m)`` of the last sample (its first command was sent)."""
        _, plan, _, _, _ = self._split(memory)
        return np.asarray(plan).reshape(*plan.shape[:-1], self.design.horizon, self._m)

    def prediction_state(self, memory: FloatArray, measurement: FloatArray) -> FloatArray:
        """The augmented prediction state ``z`` ``(*batch, nz)`` the next QP starts from."""
        internal = np.asarray(memory)[..., :self._nz - self._measured.size]
        z = np.empty((*np.shape(measurement)[:-1], self._nz))
        z[..., self._measured] = measurement
        z[..., self._internal] = internal[..., :self._internal.size]
        z[..., self._n:] = internal[..., self._internal.size:]
        return z

    def _split(self, memory: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        k = self._nz - self._measured.size
        plan = memory[..., k:k + self._nU]
        duals = memory[..., k + self._nU:k + self._nU + self._ncon]
        return memory[..., :k], plan, duals, memory[..., -2], memory[..., -1]

    def _solve_one(self, z: FloatArray, ref: FloatArray, plan: FloatArray, duals: FloatArray,
                   rho: float) -> tuple[FloatArray, FloatArray, float, bool]:
        """One QP: ``(plan, duals, rho, solved)``; the fallback plan is the previous one shifted."""
        d = self.design
        m = self._m
        q = d.F_z @ z + d.F_r @ ref
        u_prev = z[self._newest]
        lower = np.concatenate([-np.tile(d.box, d.horizon)] + ([] if d.rate is None else [
            -np.tile(d.rate, d.horizon) + np.concatenate([u_prev, np.zeros(self._nU - m)])]))
        upper = np.concatenate([np.tile(d.box, d.horizon)] + ([] if d.rate is None else [
            np.tile(d.rate, d.horizon) + np.concatenate([u_prev, np.zeros(self._nU - m)])]))
        shifted = np.concatenate([plan[m:], plan[-m:]])
        solver = self._solver
        solver.update(q=q, l=lower, u=upper)
        solver.update_settings(rho=float(rho), verbose=False)
        solver.warm_start(x=shifted, y=duals)
        try:
            result = solver.solve(raise_error=False)
            solved = int(result.info.status_val) == _SOLVED and np.all(np.isfinite(result.x))
        except (ValueError, RuntimeError):
            solved = False
        if not solved:
            # the next solve starts from the shifted plan with cleared duals and the initial step size,
            # so a stale warm start cannot make the failures persist
            return shifted, np.zeros_like(duals), self._rho0, False
        x = np.asarray(result.x, dtype=float)
        # the box holds to solver tolerance; clip the rounding so a command never leaves it
        x = np.clip(x, -np.tile(d.box, d.horizon), np.tile(d.box, d.horizon))
        # OSQP's estimate of a good step size for the next solve, kept in a sane range (it degenerates
        # to ~0 when a warm start is already optimal)
        rho_next = float(np.clip(float(getattr(result.info, "rho_estimate", rho)), 1e-3, 1e2))
        return x, np.asarray(result.y, dtype=float), rho_next, True

    def step(self, memory: FloatArray, measurement: FloatArray, ref_now: FloatArray,
             ref_next: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Solve the QP for every batch member; ``(u, memory_next)``."""
        if measurement.shape[-1] != self._measured.size:
            raise DimensionError(f"measurement must have {self._measured.size} entries ([p, r, phi]); "
                                 f"got shape {measurement.shape}")
        batch = measurement.shape[:-1]
        mem = np.asarray(memory, dtype=float).reshape(-1, self.memory_dim)
        y = np.asarray(measurement, dtype=float).reshape(-1, self._measured.size)
        ref = np.broadcast_to(np.asarray(ref_next, dtype=float), (*batch, 2)).reshape(-1, 2)
        m, n = self._m, self._n
        out_u = np.empty((mem.shape[0], m))
        out_mem = np.empty_like(mem)
        d = self.design
        for b in range(mem.shape[0]):
            internal, plan, duals, rho, count = self._split(mem[b])
            z = np.empty(self._nz)
            z[self._measured] = y[b]
            z[self._internal] = internal[:self._internal.size]
            z[n:] = internal[self._internal.size:]
            plan_next, duals_next, rho_next, solved = self._solve_one(z, ref[b], plan, duals, float(rho))
            u = plan_next[:m]
            z_next = d.A_z @ z + d.B_z @ u
            out_u[b] = u
            out_mem[b] = np.concatenate([z_next[self._internal], z_next[n:], plan_next, duals_next,
                                         [rho_next, count + (0.0 if solved else 1.0)]])
        return out_u.reshape(*batch, m), out_mem.reshape(*batch, self.memory_dim)


def _condense(A: FloatArray, B: FloatArray, W: list[FloatArray], targets: list[FloatArray], R: FloatArray,
              S: FloatArray, newest: slice, N: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(H, F_z, F_r, Dm)`` of the condensed cost; ``targets[i]`` maps the reference to ``W_i``'s linear term."""
    nz, m = B.shape
    Phi = np.zeros((N * nz, nz))
    Gamma = np.zeros((N * nz, N * m))
    power = np.eye(nz)
    for i in range(N):
        power = A @ power
        Phi[i * nz:(i + 1) * nz] = power
        for j in range(i + 1):
            Gamma[i * nz:(i + 1) * nz, j * m:(j + 1) * m] = np.linalg.matrix_power(A, i - j) @ B
    W_bar = scipy.linalg.block_diag(*W)
    T_bar = np.vstack(targets)  # (N nz, 2)
    Dm = np.eye(N * m) - np.eye(N * m, k=-m)
    E = np.zeros((N * m, nz))
    E[:m, newest] = np.eye(m)
    S_bar = np.kron(np.eye(N), S)
    R_bar = np.kron(np.eye(N), R)
    H = Gamma.T @ W_bar @ Gamma + R_bar + Dm.T @ S_bar @ Dm
    F_z = Gamma.T @ W_bar @ Phi - Dm.T @ S_bar @ E
    F_r = -Gamma.T @ T_bar
    return 0.5 * (H + H.T), F_z, F_r, Dm


def design_cmpc(
    params: LateralParameters = NOMINAL,
    *,
    prediction: Literal["buffer", "pade"] = "buffer",
    horizon: int = DEFAULT_HORIZON,
    Q: ArrayLike = DEFAULT_Q,
    R: ArrayLike = DEFAULT_R,
    S: ArrayLike = DEFAULT_S,
    input_limits: ArrayLike = INPUT_LIMITS,
    limit_fraction: float = DEFAULT_LIMIT_FRACTION,
    rate_limits: ArrayLike | None = None,
    input_delay: int = INPUT_DELAY_STEPS,
    dt: float = SAMPLE_TIME,
    natural_frequency: float = ACTUATOR_NATURAL_FREQUENCY,
    damping: float = ACTUATOR_DAMPING,
    washout: float = WASHOUT_CORNER,
    terminal: bool = True,
    max_iter: int = DEFAULT_MAX_ITER,
    eps: float = DEFAULT_EPS,
    polish: bool = False,
) -> CMPCDesign:
    """Design the constrained MPC (see the module docstring for the model, cost and solver).

    Parameters
    ----------
    params
        Lateral derivatives of the prediction model (default :data:`~uavtrack.models.ultrastick.NOMINAL`).
    prediction
        ``"buffer"``: 3-state model, 2nd-order servos, ``input_delay``-sample command buffer;
        ``"pade"``: the 8-state Padé design model (``input_delay`` must then be 0 or the default,
        the Padé states model the delay).
    horizon
        ``N >= 1`` predicted samples and free commands.
    Q
        ``(3, 3)`` PSD weight on ``[p, phi, r_bar]`` errors (a length-3 vector is the diagonal).
    R, S
        ``(m, m)`` PSD weights on the command levels and moves; ``R + S`` must be positive definite
        (a strictly convex QP).
    input_limits, limit_fraction
        The commands are bounded by ``limit_fraction * input_limits`` (both positive, fraction <= 1).
    rate_limits
        Optional ``(m,)`` positive command-rate limits [rad/s] (``|du| <= rate_limits * dt``).
    input_delay
        Whole samples of input delay in the buffer (``>= 0``).
    dt, natural_frequency, damping, washout
        Sample time, servo model and yaw washout corner (the package's constants by default).
    terminal
        Add the DARE terminal weight of the same stage cost.
    max_iter, eps, polish
        OSQP's iteration cap, tolerances (absolute and relative) and solution polishing.

    Raises
    ------
    InvalidValueError
        A field out of range (each message names it): ``horizon < 1``, non-PSD ``Q``, ``R``, ``S``,
        ``R + S`` not PD, ``input_limits``, ``rate_limits`` or ``limit_fraction`` not positive,
        an unknown ``prediction``.
    DimensionError
        Weights or limits of the wrong shape; a Padé model given a nonzero ``input_delay``.
    """
    N = whole_number("horizon", horizon, minimum=1)
    if prediction not in ("buffer", "pade"):
        raise InvalidValueError(f"prediction must be 'buffer' or 'pade'; got {prediction!r}")
    step = finite_number("dt", dt, "sample time [s]")
    if step <= 0.0:
        raise InvalidValueError(f"dt must be positive; got {dt!r}")
    delay = whole_number("input_delay", input_delay, minimum=0)
    m = len(INPUTS)
    Q_w = weight_matrix("Q", Q, 3, "(3, 3) for [p, phi, r_bar]", definite=False)
    R_w = weight_matrix("R", R, m, f"({m}, {m}) for the command levels", definite=False)
    S_w = weight_matrix("S", S, m, f"({m}, {m}) for the command moves", definite=False)
    if np.linalg.eigvalsh(R_w + S_w)[0] <= 1e-12 * max(1.0, float(np.abs(R_w + S_w).max())):
        raise InvalidValueError("R + S must be positive definite (the QP must be strictly convex); "
                                f"got R = {R_w.tolist()}, S = {S_w.tolist()}")
    limits = as_vector("input_limits", input_limits, m, "(one limit per input)")
    if np.any(limits <= 0.0):
        raise InvalidValueError(f"input_limits must be positive; got {limits.tolist()}")
    fraction = finite_number("limit_fraction", limit_fraction, "share of the surface limits")
    if not 0.0 < fraction <= 1.0:
        raise InvalidValueError(f"limit_fraction must be in (0, 1]; got {limit_fraction!r}")
    rate = None
    if rate_limits is not None:
        rate_vec = as_vector("rate_limits", rate_limits, m, "(one rate limit per input, rad/s)")
        if np.any(rate_vec <= 0.0):
            raise InvalidValueError(f"rate_limits must be positive; got {rate_vec.tolist()}")
        rate = rate_vec * step
    iterations = whole_number("max_iter", max_iter, minimum=1)
    tolerance = finite_number("eps", eps, "OSQP tolerance")
    if tolerance <= 0.0:
        raise InvalidValueError(f"eps must be positive; got {eps!r}")

    if prediction == "buffer":
        system, delay = _buffer_model(params, step, delay, natural_frequency, damping, washout)
        i_rbar_out = system.output_names.index("r_bar")
        c_rbar = system.C[i_rbar_out]
    else:
        if delay not in (0, INPUT_DELAY_STEPS):
            raise DimensionError(f"input_delay: the Padé prediction model models the delay itself; got "
                                 f"input_delay = {delay} (leave the default or give 0)")
        system = design_model(params, step, INPUT_DELAY if delay == 0 else delay * step, washout=washout)
        delay = 0
        c_rbar = system.C[system.output_names.index("r_bar")]
    names = system.state_names
    measured = tuple(names.index(s) for s in STATES)
    A_z, B_z, _ = _augment(system, delay)
    nz, n = A_z.shape[0], system.n
    C_z = np.zeros((3, nz))
    C_z[0, names.index("p")] = 1.0
    C_z[1, names.index("phi")] = 1.0
    C_z[2, :n] = c_rbar
    e_phi = np.zeros(nz)
    e_phi[names.index("phi")] = 1.0
    if not np.allclose(A_z @ e_phi, e_phi, atol=1e-12):
        raise InvalidValueError("the prediction model has no zero-input equilibrium at a constant roll angle")
    W_stage = C_z.T @ Q_w @ C_z
    # T maps r = [phi_ref, r_bar_ref] to the z-target [0, phi_ref, r_bar_ref]
    T = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    stage_target = C_z.T @ Q_w @ T
    newest = slice(nz - m, nz)
    P_f = np.zeros((nz, nz))
    residual = 0.0
    if terminal:
        # stage cost on [z; u] with du = u - E z: [[W + E'SE, -E'S], [-SE, R + S]]
        E = np.zeros((m, nz))
        E[:, newest] = np.eye(m)
        Qd = W_stage + E.T @ S_w @ E + 1e-12 * np.eye(nz)
        cross = -E.T @ S_w
        Rd = R_w + S_w
        P_f = scipy.linalg.solve_discrete_are(A_z, B_z, Qd, Rd, s=cross)
        P_f = 0.5 * (P_f + P_f.T)
        gain = np.linalg.solve(Rd + B_z.T @ P_f @ B_z, B_z.T @ P_f @ A_z + cross.T)
        lhs = A_z.T @ P_f @ A_z - (A_z.T @ P_f @ B_z + cross) @ gain + Qd
        residual = float(np.linalg.norm(lhs - P_f)) / max(float(np.linalg.norm(P_f)), 1e-300)
        # the stage cost was counted at z_N already; P_f is the cost-to-go from z_N on (it includes it)
        P_f = P_f - W_stage
    W = [W_stage] * N
    W[-1] = W_stage + P_f
    targets = [stage_target] * N
    targets[-1] = stage_target + P_f @ np.outer(e_phi, [1.0, 0.0])
    H, F_z, F_r, Dm = _condense(A_z, B_z, W, targets, R_w, S_w, newest, N)
    A_c = np.eye(N * m) if rate is None else np.vstack([np.eye(N * m), Dm])
    design = CMPCDesign(
        prediction=prediction, system=system, input_delay=delay, horizon=N,
        A_z=readonly(A_z), B_z=readonly(B_z), C_z=readonly(C_z), Q=readonly(Q_w), R=readonly(R_w),
        S=readonly(S_w), P_f=readonly(P_f), H=readonly(H), F_z=readonly(F_z), F_r=readonly(F_r),
        A_c=readonly(A_c), box=readonly(fraction * limits), rate=None if rate is None else readonly(rate),
        measured=measured, max_iter=iterations, eps=tolerance, polish=bool(polish),
        closed_loop_eigenvalues=readonly(np.zeros(0, dtype=complex)), dare_residual=residual)
    eigenvalues = np.linalg.eigvals(A_z - B_z @ design.K_z)
    object.__setattr__(design, "closed_loop_eigenvalues", readonly(eigenvalues))
    return design
