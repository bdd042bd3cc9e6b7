"""The quadrotor scenario registry (the paper's Section III, Figs. 1-9, and our extensions): frozen configs in,
frozen results out.

Every scenario function takes a :class:`~.config.QuadrotorConfig` and returns a
:class:`ScenarioResult` holding the runs, the metrics, the checks of each scenario and any
tables (docs/theory/quadrotor-experiments.md). Nothing here writes files; see :mod:`.outputs`.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ..._types import FloatArray
from ...analysis import quadrotor_metrics as qm
from ...analysis.quadrotor_metrics import Check, check, status_check
from ...design.finite_horizon import finite_horizon_lqr
from ...design.lq_tracker import LeastSquaresTrackingWarning, LQTracker, design_lq_tracker
from ...design.output_tracker import OutputTracker, finite_horizon_output_tracker
from ...design.prestabilize import PrestabilizeLQR
from ...estimation.kalman import design_steady_kalman
from ...linalg import solve_dare, spectral_radius
from ...linalg.riccati import iterate_riccati
from ...models.linear import LinearSystem
from ...models.quadrotor import STATE_NAMES, discrete_hover_model, hover_input
from ...sim.quadrotor.loop import Law, Run, closed_loop, full_reference, monte_carlo_linear
from ...status import RunStatus
from .config import (
    MONTE_CARLO_RUNS,
    OUTPUTS_KF,
    OUTPUTS_TRK,
    OUTPUTS_TRK7,
    Q_REG,
    Q_REG_A,
    Q_Y_TRK,
    Q_Y_TRK7,
    QF_FACTOR,
    R_REG,
    R_REG_A,
    R_TRK,
    SATURATION_CASE3_OMEGA_MAX,
    SCENARIOS,
    SIGMA_V,
    SIGMA_W,
    SINE_PERIOD,
    SWEEP_PERIODS,
    V_SENSOR,
    W_PROCESS,
    PlantName,
    QuadrotorConfig,
    selector,
)

ALL_STATES = tuple(range(12))


@dataclass(frozen=True)
class Table:
    """A result table (written as CSV and Markdown by the outputs module)."""

    name: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    title: str = ""


@dataclass(frozen=True, eq=False)
class ScenarioResult:
    """Frozen result of one scenario.

    Attributes
    ----------
    config : QuadrotorConfig
        The configuration it ran with.
    runs : tuple of Run
        Every closed-loop run (the trajectories).
    metrics : Mapping
        JSON-ready metrics (docs/theory/quadrotor-experiments.md, metrics).
    checks : tuple of Check
        The checks of the scenario (docs/theory/quadrotor-experiments.md, scenarios).
    tables : tuple of Table
        Extra tables (the causal-vs-preview comparison and sweep).
    plotted : tuple of int
        Indices of the runs overlaid in the figures.
    """

    config: QuadrotorConfig
    runs: tuple[Run, ...]
    metrics: Mapping[str, Any]
    checks: tuple[Check, ...]
    tables: tuple[Table, ...] = ()
    plotted: tuple[int, ...] = field(default=())

    @property
    def passed(self) -> bool:
        """True when every check passed."""
        return all(c.passed for c in self.checks)


# --- helpers ----------------------------------------------------------------------------------------
def _model(cfg: QuadrotorConfig) -> LinearSystem:
    return discrete_hover_model(cfg.params, dt=cfg.dt)


def _with_outputs(model: LinearSystem, outputs: tuple[int, ...]) -> LinearSystem:
    return LinearSystem(A=model.A, B=model.B, C=selector(outputs), dt=model.dt,
                        state_names=model.state_names, input_names=model.input_names,
                        output_names=tuple(STATE_NAMES[i] for i in outputs))


def _loop(cfg: QuadrotorConfig, plant: PlantName, law: Law, *, model: LinearSystem, reference: FloatArray,
          outputs: tuple[int, ...], label: str, steps: int | None = None, **kwargs: Any) -> Run:
    n = cfg.steps if steps is None else steps
    return closed_loop(plant, cfg.initial_state, law, n, model=model, params=cfg.params, reference=reference,
                       outputs=outputs, label=label, gyro=cfg.gyro, **kwargs)


def _zero_reference(steps: int) -> FloatArray:
    return np.zeros((steps + 1, 12))


def waypoint_values(steps: int, outputs: tuple[int, ...]) -> FloatArray:
    """Output reference of D1 (``[15, 15, 15]`` m at rest, yaw 0), ``steps + 2`` samples."""
    row = np.zeros(12)
    row[0:3] = 15.0
    return np.tile(row[list(outputs)], (steps + 2, 1))


def sine_values(steps: int, outputs: tuple[int, ...], x0: FloatArray, amp: float, period: float,
                dt: float) -> FloatArray:
    """D2 output reference (``steps + 2`` samples): ``x_r = x0 + A (1 - cos w t)``, ``z_r`` likewise, ``y_r = y0``."""
    t = np.arange(steps + 2) * dt
    w = 2.0 * np.pi / period
    full = np.zeros((steps + 2, 12))
    full[:, 0:3] = x0[0:3]
    full[:, 0] += amp * (1.0 - np.cos(w * t))
    full[:, 2] += amp * (1.0 - np.cos(w * t))
    full[:, 6] = full[:, 8] = amp * w * np.sin(w * t)
    return full[:, list(outputs)]


def preview_tracker(model: LinearSystem, outputs: tuple[int, ...], Q_y: FloatArray, values: FloatArray,
                    steps: int) -> OutputTracker:
    """The TRK / TRK7 preview tracker (paper eqs. 8-9) with ``Q_f = 100 Q_y``, ``Q_aux = 0`` and ``R_trk``."""
    return finite_horizon_output_tracker(_with_outputs(model, outputs), Q_y=Q_y, R=R_TRK, Q_f=QF_FACTOR * Q_y,
                                         reference=values[: steps + 1])


def causal_tracker(model: LinearSystem) -> LQTracker:
    """CAUSAL (thesis eqs. 2.6-2.23): ``K1 = K_ss(REG)``, ``Q2 = Q_y``, ``Q1 = 0``, ``R_trk``, on the TRK outputs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LeastSquaresTrackingWarning)
        return design_lq_tracker(_with_outputs(model, OUTPUTS_TRK), Q1=np.zeros((12, 12)), Q2=Q_Y_TRK, R=R_TRK,
                                 prestabilize=PrestabilizeLQR(Q=Q_REG, R=R_REG), allow_more_outputs_than_inputs=True)


def _preview_law(tracker: OutputTracker) -> Law:
    return lambda k, x: tracker.control(k, x)


def _causal_law(tracker: LQTracker, values: FloatArray, use_kb: bool = True) -> Law:
    if use_kb:
        return lambda k, x: tracker.control(x, values[k], values[k + 1])
    return lambda k, x: -tracker.K_x @ x + tracker.K_r @ values[k + 1]


def _gain_law(K: FloatArray) -> Law:
    gains = np.asarray(K)
    if gains.ndim == 3:
        return lambda k, x: -gains[k] @ x
    return lambda k, x: -gains @ x


def _rel(a: FloatArray, b: FloatArray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _finite(value: float | None) -> float | None:
    return None if value is None or not np.isfinite(value) else float(value)


def run_metrics(run: Run, R: FloatArray, dt: float) -> dict[str, Any]:
    """The metrics of one run (JSON-ready; docs/theory/quadrotor-experiments.md, metrics)."""
    t, x, ref = run.t, run.x, run.reference
    e = qm.tracking_error(x, ref, run.outputs)
    tilt = np.arccos(np.clip(np.cos(x[:, 3]) * np.cos(x[:, 4]), -1.0, 1.0))
    metrics: dict[str, Any] = {
        "label": run.label, "plant": run.plant, "status": run.status, "reason": run.reason, "steps": run.steps,
        "final_time_s": float(t[-1]),
        "final_state_norm_inf": float(np.max(np.abs(x[-1]))), "final_state_norm_2": float(np.linalg.norm(x[-1])),
        "final_error_inf": float(np.max(np.abs(e[-1]))),
        "position_rms": qm.position_rms(x, ref, t), "position_max": qm.position_max(x, ref, t),
        "position_rms_steady": qm.position_rms(x, ref, t, qm.STEADY_START),
        "position_max_steady": qm.position_max(x, ref, t, qm.STEADY_START),
        "settling_time_s": qm.settling_time(x, ref, t),
        "outputs": qm.output_statistics(x, ref, t, run.outputs, STATE_NAMES),
        "control_energy": qm.control_energy(run.du, R, dt),
        "channel_energies": dict(zip(("dT", "tau_phi", "tau_theta", "tau_psi"),
                                     qm.channel_energies(run.du, dt), strict=True)),
        "max_abs_du": [float(v) for v in np.max(np.abs(run.du), axis=0)] if run.steps else None,
        "peak_tilt_rad": float(np.max(tilt)),
        "yaw_range_rad": [float(np.min(x[:, 5])), float(np.max(x[:, 5]))],
        "saturated_steps": int(np.sum(run.saturated)),
        "omega_min": float(np.min(run.omega)) if run.steps else None,
        "omega_max": float(np.max(run.omega)) if run.steps else None,
        "w_command_min": float(np.min(run.w_command)) if run.steps else None,
        "negative_w_command_steps": int(np.sum(np.any(run.w_command < 0.0, axis=1))),
    }
    return metrics


def _discrepancy(runs: tuple[Run, ...] | list[Run]) -> dict[str, float] | None:
    lin = [r for r in runs if r.plant == "linear"]
    nl = [r for r in runs if r.plant == "nonlinear"]
    if not lin or not nl:
        return None
    return qm.max_discrepancy(nl[0].x, lin[0].x, STATE_NAMES)


def _result(cfg: QuadrotorConfig, runs: list[Run], R: FloatArray, checks: list[Check], extra: dict[str, Any],
            tables: tuple[Table, ...] = (), plotted: tuple[int, ...] | None = None) -> ScenarioResult:
    metrics: dict[str, Any] = {"runs": [run_metrics(run, R, cfg.dt) for run in runs]}
    metrics.update(extra)
    shown = tuple(range(len(runs))) if plotted is None else plotted
    return ScenarioResult(config=cfg, runs=tuple(runs), metrics=MappingProxyType(metrics), checks=tuple(checks),
                          tables=tables, plotted=shown)


def _rotor_checks(run: Run, omega_max: float) -> list[Check]:
    prefix = f"{run.plant}: "
    return [check(prefix + "min commanded rotor speed square w_i [rad^2/s^2] (omega_i >= 0)",
                  float(np.min(run.w_command)) if run.steps else None, 0.0, ">="),
            check(prefix + "max commanded rotor speed [rad/s] <= omega_max",
                  float(np.sqrt(max(np.max(run.w_command), 0.0))) if run.steps else None, omega_max, "<=")]


def _window_max(run: Run, indices: tuple[int, ...], start: float) -> float | None:
    window = run.t >= start - 1e-9
    return float(np.max(np.abs(run.x[window][:, list(indices)]))) if np.any(window) else None


# --- A. open loop -----------------------------------------------------------------------------------
def open_loop(cfg: QuadrotorConfig) -> ScenarioResult:
    """A. ``open-loop``: hold ``du = 0`` from x0 (paper Fig. 1)."""
    model, p, x0 = _model(cfg), cfg.params, cfg.initial_state
    N = cfg.steps
    runs = [_loop(cfg, plant, lambda k, x: np.zeros(4), model=model, reference=_zero_reference(N),
                  outputs=ALL_STATES, label="open-loop") for plant in cfg.plants]
    a, g = p.A_x / p.m, p.g
    checks: list[Check] = []
    for run in runs:
        t, x = run.t, run.x
        angle_dev = float(np.max(np.abs(x[:, 3:6] - x0[3:6])))
        if run.plant == "linear":
            ramp = t - (1.0 - np.exp(-a * t)) / a
            x_exact = x0[0] + g * x0[4] / a * ramp
            y_exact = x0[1] - g * x0[3] / a * ramp
            checks += [check("linear: max |eta_k - eta_0| [rad] (angles constant)", angle_dev, 1e-12),
                       check("linear: max |z_k - z_0| [m] (z constant)", float(np.max(np.abs(x[:, 2] - x0[2]))),
                             1e-12),
                       check("linear: max |x_k - x_exact(t_k)| [m]", float(np.max(np.abs(x[:, 0] - x_exact))), 1e-9),
                       check("linear: max |y_k - y_exact(t_k)| [m]", float(np.max(np.abs(x[:, 1] - y_exact))), 1e-9)]
        else:
            T = float(t[-1])
            az = p.A_z / p.m
            zdot_exact = g * (np.cos(x0[3]) * np.cos(x0[4]) - 1.0) / az * (1.0 - np.exp(-az * T))
            checks += [check("nonlinear: max |eta_k - eta_0| [rad] (angles constant)", angle_dev, 1e-9),
                       check("nonlinear: |z_dot(T) - (g/a_z)(c_phi0 c_theta0 - 1)(1 - e^(-a_z T))| [m/s]",
                             abs(float(x[-1, 8]) - zdot_exact), 1e-3),
                       check("nonlinear: ||xi(T)|| [m] (diverges)", float(np.linalg.norm(x[-1, 0:3])), 100.0, ">"),
                       status_check("nonlinear: status", run.status, (RunStatus.OK,))]
    extra = {"final_position": {r.plant: [float(v) for v in r.x[-1, 0:3]] for r in runs},
             "final_velocity": {r.plant: [float(v) for v in r.x[-1, 6:9]] for r in runs},
             "nonlinear_minus_linear_max": _discrepancy(runs)}
    return _result(cfg, runs, R_REG, checks, extra)


# --- B. finite-horizon LQR --------------------------------------------------------------------------
def lqr_finite(cfg: QuadrotorConfig) -> ScenarioResult:
    """B. ``lqr-finite``: REG with the time-varying gains of the finite-horizon LQR (paper eqs. 3-4; Figs. 2-3)."""
    model, N = _model(cfg), cfg.steps
    design = finite_horizon_lqr(model, Q=Q_REG, R=R_REG, horizon=N, P_terminal=QF_FACTOR * Q_REG)
    runs = [_loop(cfg, plant, _gain_law(design.K), model=model, reference=_zero_reference(N), outputs=ALL_STATES,
                  label="REG finite") for plant in cfg.plants]
    checks: list[Check] = []
    for run in runs:
        checks += [status_check(f"{run.plant}: status", run.status, (RunStatus.OK,)),
                   check(f"{run.plant}: ||x_N||_inf", float(np.max(np.abs(run.x[-1]))) if run.ok else None, 1e-3),
                   check(f"{run.plant}: max |xi_i| [m] for t >= 10 s", _window_max(run, (0, 1, 2), 10.0), 0.1)]
        checks += _rotor_checks(run, cfg.omega_max)
    x0 = cfg.initial_state
    extra = {"optimal_cost": float(0.5 * x0 @ design.P[0] @ x0),
             "K0_gain": np.asarray(design.K[0]).tolist(),
             "nonlinear_minus_linear_max": _discrepancy(runs)}
    return _result(cfg, runs, R_REG, checks, extra)


def _lq_cost(model: LinearSystem, K: FloatArray, x0: FloatArray, Q: FloatArray, R: FloatArray, Q_f: FloatArray,
             steps: int) -> float:
    """``1/2 x_N^T Q_f x_N + 1/2 sum_k (x^T Q x + du^T R du)`` of ``du_k = -K_k x_k`` on the linear model."""
    x, J = np.array(x0, dtype=float), 0.0
    for k in range(steps):
        du = -(K[k] if K.ndim == 3 else K) @ x
        J += 0.5 * (x @ Q @ x + du @ R @ du)
        x = model.A @ x + model.B @ du
    return float(J + 0.5 * x @ Q_f @ x)


# --- C. steady-state LQR ----------------------------------------------------------------------------
def lqr_steady(cfg: QuadrotorConfig) -> ScenarioResult:
    """C. ``lqr-steady``: the iterated steady gain (paper eq. 5; Fig. 4)."""
    model, N, x0 = _model(cfg), cfg.steps, cfg.initial_state
    Q_f = QF_FACTOR * Q_REG
    iteration = iterate_riccati(model.A, model.B, Q_REG, R_REG, Q_f)
    K_ss = np.asarray(iteration.K)
    K_dare = np.asarray(solve_dare(model.A, model.B, Q_REG, R_REG).K)
    closed = model.A - model.B @ K_ss
    rho = spectral_radius(closed)
    finite = finite_horizon_lqr(model, Q=Q_REG, R=R_REG, horizon=N, P_terminal=Q_f)
    J_tv = _lq_cost(model, np.asarray(finite.K), x0, Q_REG, R_REG, Q_f, N)
    J_ss = _lq_cost(model, K_ss, x0, Q_REG, R_REG, Q_f, N)
    runs = [_loop(cfg, plant, _gain_law(K_ss), model=model, reference=_zero_reference(N), outputs=ALL_STATES,
                  label="REG steady") for plant in cfg.plants]
    gain_error = _rel(K_ss, K_dare)
    checks = [check("K_ss vs DARE gain, relative Frobenius error", gain_error, 1e-8),
              check("spectral radius of A - B K_ss", rho, 1.0, "<"),
              check("(J(K_ss) - J({K_k})) / J({K_k}) (K_ss is not better)", (J_ss - J_tv) / J_tv, -1e-12, ">=")]
    for run in runs:
        if run.plant == "nonlinear":
            checks += [status_check("nonlinear: status", run.status, (RunStatus.OK,)),
                       check("nonlinear: ||x_N||_inf", float(np.max(np.abs(run.x[-1]))) if run.ok else None, 1e-3)]
    moduli = sorted((float(abs(z)) for z in np.linalg.eigvals(closed)), reverse=True)
    extra = {"riccati_iterations": int(iteration.iterations), "spectral_radius": rho,
             "K_ss_vs_dare_relative_error": gain_error, "closed_loop_eigenvalue_moduli": moduli,
             "J_time_varying": J_tv, "J_time_varying_analytic": float(0.5 * x0 @ finite.P[0] @ x0), "J_steady": J_ss,
             "J_relative_excess": (J_ss - J_tv) / J_tv,
             "gains": {f"K[{i},{j}]": float(K_ss[i, j]) for i, j in ((0, 2), (0, 8), (2, 0), (2, 4), (1, 1), (3, 5))},
             "K_ss": K_ss.tolist(), "nonlinear_minus_linear_max": _discrepancy(runs)}
    return _result(cfg, runs, R_REG, checks, extra)


# --- D. tracking ------------------------------------------------------------------------------------
def _tracking_runs(cfg: QuadrotorConfig, values: FloatArray, outputs: tuple[int, ...], Q_y: FloatArray,
                   label: str, noisy: bool) -> tuple[list[Run], OutputTracker]:
    model, N = _model(cfg), cfg.steps
    tracker = preview_tracker(model, outputs, Q_y, values, N)
    ref = full_reference(N, outputs, values)
    runs = []
    for plant in cfg.plants:
        noise: dict[str, Any] = {"rng": np.random.default_rng(cfg.seed), "sigma_w": SIGMA_W} if noisy else {}
        runs.append(_loop(cfg, plant, _preview_law(tracker), model=model, reference=ref, outputs=outputs,
                          label=label, **noise))
    return runs, tracker


def _steady_error_after(run: Run, k_start: int) -> float | None:
    e = qm.tracking_error(run.x, run.reference, run.outputs)[k_start:]
    return float(np.max(np.abs(e))) if e.size else None


def track_waypoint(cfg: QuadrotorConfig) -> ScenarioResult:
    """D1. ``track-waypoint``: TRK to ``[15, 15, 15]`` m from x0 (Fig. 5)."""
    N = cfg.steps
    runs, tracker = _tracking_runs(cfg, waypoint_values(N, OUTPUTS_TRK), OUTPUTS_TRK, Q_Y_TRK, "TRK", False)
    checks: list[Check] = []
    x0 = cfg.initial_state
    for run in runs:
        if run.plant == "linear":
            checks += [check("linear: max overshoot per axis [m]", max(qm.overshoot(run.x, run.reference)), 0.01),
                       check("linear: max ||e_k||_inf for k >= N/2", _steady_error_after(run, N // 2), 1e-4),
                       check("linear: settling time to 5 cm [s]", qm.settling_time(run.x, run.reference, run.t), 8.0),
                       check("linear: max |psi_k - psi_0| [rad] (yaw untouched)",
                             float(np.max(np.abs(run.x[:, 5] - x0[5]))), 1e-12)]
        else:
            checks += [status_check("nonlinear: status (no singularity)", run.status, (RunStatus.OK,)),
                       check("nonlinear: final error ||e_N||_inf", float(np.max(np.abs(
                           qm.tracking_error(run.x, run.reference, run.outputs)[-1]))) if run.ok else None, 1e-3)]
    yaw_gain = float(np.max(np.abs(np.asarray(tracker.K)[:, :, [5, 11]])))
    extra = {"max_abs_yaw_gain": yaw_gain, "nonlinear_minus_linear_max": _discrepancy(runs)}
    return _result(cfg, runs, R_TRK, checks, extra)


def _rms_ratio(runs: list[Run]) -> float | None:
    rms = {r.plant: qm.position_rms(r.x, r.reference, r.t, qm.STEADY_START) for r in runs}
    lin, nl = rms.get("linear"), rms.get("nonlinear")
    return None if lin is None or nl is None or lin == 0 else nl / lin


def track_sine(cfg: QuadrotorConfig) -> ScenarioResult:
    """D2. ``track-sine``: TRK on the 7-s sine of amplitude ``--amp`` (Figs. 6-7)."""
    values = sine_values(cfg.steps, OUTPUTS_TRK, cfg.initial_state, cfg.amp, SINE_PERIOD, cfg.dt)
    runs, _ = _tracking_runs(cfg, values, OUTPUTS_TRK, Q_Y_TRK, "TRK", False)
    checks = _sine_checks(runs)
    return _result(cfg, runs, R_TRK, checks, {"nonlinear_to_linear_rms_ratio": _rms_ratio(runs),
                                              "nonlinear_minus_linear_max": _discrepancy(runs)})


def _sine_checks(runs: list[Run]) -> list[Check]:
    checks: list[Check] = []
    for run in runs:
        rms = qm.position_rms(run.x, run.reference, run.t, qm.STEADY_START)
        if run.plant == "linear":
            checks.append(check("linear: position RMS [m] for t >= 7 s", rms, 0.40))
        else:
            checks += [status_check("nonlinear: status (completes)", run.status, (RunStatus.OK,)),
                       check("nonlinear: position RMS [m] for t >= 7 s", rms if run.ok else None, 1.0)]
    return checks


def track_sine_noise(cfg: QuadrotorConfig) -> ScenarioResult:
    """D3. ``track-sine-noise``: D2 plus process noise, one seeded run per plant and a batched Monte Carlo."""
    N, model, x0 = cfg.steps, _model(cfg), cfg.initial_state
    values = sine_values(N, OUTPUTS_TRK, x0, cfg.amp, SINE_PERIOD, cfg.dt)
    runs, tracker = _tracking_runs(cfg, values, OUTPUTS_TRK, Q_Y_TRK, "TRK + noise", True)
    checks = [c for c in _sine_checks(runs) if c.name.startswith("linear")]
    X = monte_carlo_linear(model, x0, np.asarray(tracker.K), np.asarray(tracker.feedforward), SIGMA_W, cfg.seed,
                           MONTE_CARLO_RUNS)
    yaw_std = float(np.std(X[:, -1, 5] - x0[5], ddof=1))
    predicted = qm.yaw_drift_std(N, SIGMA_W[5], SIGMA_W[11], cfg.dt)
    ref = full_reference(N, OUTPUTS_TRK, values)
    t = np.arange(N + 1) * cfg.dt
    rms = np.array([qm.position_rms(Xi, ref, t, qm.STEADY_START) or np.nan for Xi in X])
    checks.append(check(f"linear Monte Carlo ({MONTE_CARLO_RUNS} runs): |std(psi(T) - psi_0) / predicted - 1|",
                        abs(yaw_std / predicted - 1.0), 0.15))
    extra = {"monte_carlo_runs": MONTE_CARLO_RUNS, "yaw_std_measured": yaw_std, "yaw_std_predicted": predicted,
             "monte_carlo_rms_mean_50": _finite(float(np.mean(rms[:50]))),
             "monte_carlo_rms_std_50": _finite(float(np.std(rms[:50], ddof=1))),
             "monte_carlo_rms_mean": _finite(float(np.mean(rms))),
             "monte_carlo_rms_std": _finite(float(np.std(rms, ddof=1))),
             "nonlinear_to_linear_rms_ratio": _rms_ratio(runs)}
    return _result(cfg, runs, R_TRK, checks, extra)


# --- E1. causal vs preview --------------------------------------------------------------------------
def _sweep(cfg: QuadrotorConfig, model: LinearSystem, causal: LQTracker) -> Table:
    duration = 2.0 * cfg.horizon_s
    steps = max(1, round(duration / cfg.dt))
    start = duration / 3.0
    x0 = cfg.initial_state
    results: dict[str, list[float | None]] = {"causal": [], "preview": [], "static servo (no K_b)": []}
    for period in SWEEP_PERIODS:
        values = sine_values(steps, OUTPUTS_TRK, x0, cfg.amp, period, cfg.dt)
        ref = full_reference(steps, OUTPUTS_TRK, values)
        preview = preview_tracker(model, OUTPUTS_TRK, Q_Y_TRK, values, steps)
        laws = {"causal": _causal_law(causal, values), "preview": _preview_law(preview),
                "static servo (no K_b)": _causal_law(causal, values, use_kb=False)}
        for name, law in laws.items():
            run = _loop(cfg, "linear", law, model=model, reference=ref, outputs=OUTPUTS_TRK, label=name, steps=steps)
            results[name].append(_finite(qm.position_rms(run.x, run.reference, run.t, start)))
    columns = ("law", *(f"RMS period {p:g} s [m]" for p in SWEEP_PERIODS))
    return Table("sweep", columns, tuple((name, *vals) for name, vals in results.items()),
                 f"Linear plant, {duration:g}-s runs, amplitude {cfg.amp:g} m: position RMS for t >= {start:g} s")


def causal_vs_preview(cfg: QuadrotorConfig) -> ScenarioResult:
    """E1. ``causal-vs-preview``: CAUSAL (thesis eqs. 2.6-2.23) against TRK (paper eqs. 8-9) on D1-D3, plus a sweep."""
    N, model, x0 = cfg.steps, _model(cfg), cfg.initial_state
    causal = causal_tracker(model)
    references = {"waypoint": (waypoint_values(N, OUTPUTS_TRK), False),
                  "sine": (sine_values(N, OUTPUTS_TRK, x0, cfg.amp, SINE_PERIOD, cfg.dt), False),
                  "sine + noise": (sine_values(N, OUTPUTS_TRK, x0, cfg.amp, SINE_PERIOD, cfg.dt), True)}
    runs: list[Run] = []
    rows = []
    checks: list[Check] = []
    plotted = []
    for ref_name, (values, noisy) in references.items():
        preview = preview_tracker(model, OUTPUTS_TRK, Q_Y_TRK, values, N)
        ref = full_reference(N, OUTPUTS_TRK, values)
        for plant in cfg.plants:
            for law_name, law in (("preview", _preview_law(preview)), ("causal", _causal_law(causal, values))):
                noise: dict[str, Any] = {"rng": np.random.default_rng(cfg.seed), "sigma_w": SIGMA_W} if noisy else {}
                run = _loop(cfg, plant, law, model=model, reference=ref, outputs=OUTPUTS_TRK,
                            label=f"{law_name} / {ref_name}", **noise)
                if ref_name == "sine":
                    plotted.append(len(runs))
                runs.append(run)
                m = run_metrics(run, R_TRK, cfg.dt)
                rows.append((ref_name, law_name, plant, m["position_rms_steady"], m["position_max_steady"],
                             m["control_energy"], m["channel_energies"]["dT"], run.status))
                if ref_name == "waypoint" and plant == "linear":
                    checks.append(check(f"linear: {law_name} waypoint final error ||e_N||_inf", m["final_error_inf"],
                                        1e-9))
    rho = spectral_radius(model.A - model.B @ causal.K_x)
    checks.append(check("causal: spectral radius of A - B K", rho, 1.0, "<"))
    sweep = _sweep(cfg, model, causal)
    finite_entries = sum(v is not None for row in sweep.rows for v in row[1:])
    checks.append(check("period sweep: finite RMS entries (laws x periods)", finite_entries,
                        3 * len(SWEEP_PERIODS), "=="))
    comparison = Table("comparison", ("reference", "law", "plant", "pos RMS t>=7 s [m]", "pos max t>=7 s [m]",
                                      "E_u (R_trk)", "dt sum dT^2 [N^2 s]", "status"), tuple(rows),
                       "Preview (TRK) against causal (Bauer) tracker")
    f_residual = float(np.max(np.abs(causal.F @ causal.F_pinv @ waypoint_values(0, OUTPUTS_TRK)[0]
                                     - waypoint_values(0, OUTPUTS_TRK)[0])))
    extra = {"causal_spectral_radius": rho, "causal_F_rank": int(np.linalg.matrix_rank(causal.F)),
             "causal_F_Fpinv_r_residual": f_residual,
             "sweep": {row[0]: dict(zip(SWEEP_PERIODS, row[1:], strict=True)) for row in sweep.rows}}
    return _result(cfg, runs, R_TRK, checks, extra, (comparison, sweep), tuple(plotted))


# --- E2. LQG ----------------------------------------------------------------------------------------
def lqg(cfg: QuadrotorConfig) -> ScenarioResult:
    """E2. ``lqg``: D3 with sensor noise, the steady Kalman filter (LQG) and TRK7 acting on the estimate."""
    N, model, x0 = cfg.steps, _model(cfg), cfg.initial_state
    values = sine_values(N, OUTPUTS_TRK7, x0, cfg.amp, SINE_PERIOD, cfg.dt)
    tracker = preview_tracker(model, OUTPUTS_TRK7, Q_Y_TRK7, values, N)
    ref = full_reference(N, OUTPUTS_TRK7, values)
    C_m = selector(OUTPUTS_KF)
    runs, checks = [], []
    extra: dict[str, Any] = {}
    blocks = {"position": (0, 1, 2), "angle": (3, 4, 5), "velocity": (6, 7, 8), "rate": (9, 10, 11)}
    for plant in cfg.plants:
        W_kf = W_PROCESS.copy()
        if plant == "nonlinear":
            W_kf[6:12, 6:12] *= cfg.kf_inflate
        kf = design_steady_kalman(model.A, C_m, W_kf, V_SENSOR)
        run = _loop(cfg, plant, _preview_law(tracker), model=model, reference=ref, outputs=OUTPUTS_TRK7,
                    label="LQG (TRK7 + KF)", rng=np.random.default_rng(cfg.seed), sigma_w=SIGMA_W, sigma_v=SIGMA_V,
                    kalman=kf)
        runs.append(run)
        assert run.x_hat is not None
        err = run.x_hat[:-1] - run.x[:-1]
        mask = run.t[:-1] >= qm.STEADY_START - 1e-9
        predicted = {name: float(np.sqrt(np.mean(np.diag(kf.posterior)[list(idx)]))) for name, idx in blocks.items()}
        measured = {name: qm.block_rms(err, idx, mask) for name, idx in blocks.items()}
        composite = max(spectral_radius(model.A - model.B @ np.asarray(tracker.K)[0]), kf.radius)
        extra[plant] = {"kf_radius": kf.radius, "predicted_posterior_std": predicted,
                        "estimation_rms_steady": measured, "lqg_composite_radius_K0": composite,
                        "kf_inflate": cfg.kf_inflate if plant == "nonlinear" else 1.0}
        checks.append(check(f"{plant}: Kalman filter spectral radius rho(A - A L C)", kf.radius, 1.0, "<"))
        if plant == "linear":
            for name in ("position", "velocity"):
                value = measured[name]
                checks.append(check(f"linear: |{name} estimation RMS / predicted posterior std - 1| (t >= 7 s)",
                                    None if value is None else abs(value / predicted[name] - 1.0), 0.25))
            checks.append(check("linear: position RMS [m] for t >= 7 s",
                                qm.position_rms(run.x, run.reference, run.t, qm.STEADY_START), 0.40))
    return _result(cfg, runs, R_TRK, checks, extra)


# --- E3. yaw tracking -------------------------------------------------------------------------------
def track_yaw(cfg: QuadrotorConfig) -> ScenarioResult:
    """E3. ``track-yaw``: TRK7 (yaw added to C, ``psi_r = 0``) on D1 and D3."""
    N, model, x0 = cfg.steps, _model(cfg), cfg.initial_state
    C7 = selector(OUTPUTS_TRK7)
    dare = solve_dare(model.A, model.B, C7.T @ Q_Y_TRK7 @ C7, R_TRK)
    rho = spectral_radius(model.A - model.B @ dare.K)
    runs: list[Run] = []
    checks: list[Check] = []
    gain_error = None
    for ref_name, values, noisy in (("waypoint", waypoint_values(N, OUTPUTS_TRK7), False),
                                    ("sine + noise", sine_values(N, OUTPUTS_TRK7, x0, cfg.amp, SINE_PERIOD, cfg.dt),
                                     True)):
        tracker = preview_tracker(model, OUTPUTS_TRK7, Q_Y_TRK7, values, N)
        gain_error = _rel(np.asarray(tracker.K)[0], np.asarray(dare.K))
        ref = full_reference(N, OUTPUTS_TRK7, values)
        for plant in cfg.plants:
            noise: dict[str, Any] = {"rng": np.random.default_rng(cfg.seed), "sigma_w": SIGMA_W} if noisy else {}
            run = _loop(cfg, plant, _preview_law(tracker), model=model, reference=ref, outputs=OUTPUTS_TRK7,
                        label=f"TRK7 / {ref_name}", **noise)
            runs.append(run)
            e_psi = qm.tracking_error(run.x, run.reference, (5,))[:, 0]
            window = run.t >= qm.STEADY_START - 1e-9
            psi_rms = float(np.sqrt(np.mean(e_psi[window] ** 2))) if np.any(window) and run.ok else None
            checks.append(check(f"{plant}: {ref_name}: yaw RMS [rad] for t >= 7 s", psi_rms, 0.02))
    checks = [check("K_0 vs DARE gain (DARE solvable), relative Frobenius error", gain_error, 1e-9),
              check("spectral radius of A - B K_DARE", rho, 1.0, "<"), *checks]
    return _result(cfg, runs, R_TRK, checks, {"spectral_radius": rho, "K0_vs_dare_relative_error": gain_error})


# --- E4. rotor saturation ---------------------------------------------------------------------------
def saturation(cfg: QuadrotorConfig) -> ScenarioResult:
    """E4. ``saturation``: nonlinear plant with rotor clipping (rotor space); cases 1-3 and TRK on D2."""
    N, model, x0 = cfg.steps, _model(cfg), cfg.initial_state
    K_reg = np.asarray(iterate_riccati(model.A, model.B, Q_REG, R_REG, QF_FACTOR * Q_REG).K)
    K_agg = np.asarray(iterate_riccati(model.A, model.B, Q_REG_A, R_REG_A, QF_FACTOR * Q_REG_A).K)
    zero = _zero_reference(N)
    values = sine_values(N, OUTPUTS_TRK, x0, cfg.amp, SINE_PERIOD, cfg.dt)
    tracker = preview_tracker(model, OUTPUTS_TRK, Q_Y_TRK, values, N)
    cases: list[tuple[str, Law, float | None, FloatArray, tuple[int, ...]]] = [
        ("case 1: REG", _gain_law(K_reg), cfg.omega_max, zero, ALL_STATES),
        ("case 2: REG-A", _gain_law(K_agg), cfg.omega_max, zero, ALL_STATES),
        ("case 2: REG-A unclipped", _gain_law(K_agg), None, zero, ALL_STATES),
        (f"case 3: REG-A at {SATURATION_CASE3_OMEGA_MAX:g} rad/s", _gain_law(K_agg), SATURATION_CASE3_OMEGA_MAX, zero,
         ALL_STATES),
        ("TRK on D2", _preview_law(tracker), cfg.omega_max, full_reference(N, OUTPUTS_TRK, values), OUTPUTS_TRK),
    ]
    runs = [_loop(cfg, "nonlinear", law, model=model, reference=ref, outputs=outs, label=label, omega_max=limit)
            for label, law, limit, ref, outs in cases]
    u_star = hover_input(cfg.params)
    checks: list[Check] = []
    for run, (_, _, limit, _, _) in zip(runs, cases, strict=True):
        if limit is None:
            continue
        w_applied = np.array([np.linalg.solve(_mixer(cfg), u) for u in run.u]) if run.steps else np.zeros((0, 4))
        mismatches = int(sum(not np.array_equal(u, u_star + du)
                             for u, du, s in zip(run.u, run.du, run.saturated, strict=True) if not s))
        tol = 1e-9 * limit**2
        checks += [check(f"{run.label}: min applied w_i [rad^2/s^2] (omega_i >= 0)",
                         float(np.min(w_applied)) if run.steps else None, -tol, ">="),
                   check(f"{run.label}: max applied omega_i [rad/s] <= {limit:g}",
                         float(np.sqrt(max(np.max(w_applied), 0.0))) if run.steps else None, limit * (1 + 1e-9)),
                   check(f"{run.label}: unclipped steps where applied != command (bit for bit)", mismatches, 0, "==")]
    for run in runs[:2]:
        checks.append(check(f"{run.label}: ||x_N||_2 (converges)",
                            float(np.linalg.norm(run.x[-1])) if run.ok and run.steps == N else None, 1e-3))
    checks.append(status_check(f"{runs[3].label}: status (documents the limit)", runs[3].status,
                               (RunStatus.DIVERGED, RunStatus.SINGULAR_ATTITUDE)))
    extra = {"saturated_steps": {run.label: int(np.sum(run.saturated)) for run in runs},
             "min_commanded_w": {run.label: float(np.min(run.w_command)) if run.steps else None for run in runs},
             "statuses": {run.label: run.status for run in runs}}
    return _result(cfg, runs, R_REG, checks, extra, plotted=(0, 1, 3))


def _mixer(cfg: QuadrotorConfig) -> FloatArray:
    from ...models.quadrotor import mixer

    return mixer(cfg.params)


REGISTRY: dict[str, Callable[[QuadrotorConfig], ScenarioResult]] = {
    "open-loop": open_loop, "lqr-finite": lqr_finite, "lqr-steady": lqr_steady, "track-waypoint": track_waypoint,
    "track-sine": track_sine, "track-sine-noise": track_sine_noise, "causal-vs-preview": causal_vs_preview,
    "lqg": lqg, "track-yaw": track_yaw, "saturation": saturation,
}
"""Scenario id -> scenario function."""
assert tuple(REGISTRY) == SCENARIOS


def run_scenario(cfg: QuadrotorConfig) -> ScenarioResult:
    """Run the scenario named by ``cfg.scenario``.

    Parameters
    ----------
    cfg : QuadrotorConfig
        Scenario id, plants, horizon, seed and the other options.

    Returns
    -------
    ScenarioResult
        The runs, the metrics, the checks and any tables; nothing is written.

    Examples
    --------
    The iterated steady LQR gain (scenario C) on the linear plant:

    >>> from uavtrack.experiments.quadrotor import QuadrotorConfig
    >>> result = run_scenario(QuadrotorConfig("lqr-steady", plants=("linear",)))
    >>> result.passed, len(result.runs), result.config.steps
    (True, 1, 200)
    >>> result.metrics["riccati_iterations"], round(result.metrics["spectral_radius"], 3)
    (203, 0.944)
    """
    return REGISTRY[cfg.scenario](cfg)
