"""Corner plants, the batched closed-loop engine and the per-chunk evaluation (docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import warnings
from functools import cache

import numpy as np
import pytest

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.evaluate import CampaignSetup, evaluate_corners, summarize_level
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS, MM_PARAMETERS
from uavtrack.analysis.robustness.statistics import settling_time
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.linear import pade_delay, second_order_lag, series
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import INPUT_LIMITS, INPUTS, LateralParameters, lateral_model
from uavtrack.sim.linear.batch import PlantBatch
from uavtrack.sim.linear.engine import simulate
from uavtrack.sim.linear.scenario import roll_doublet
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import closed_loop_matrices, simulate_corners, spectral_radii

NAMES = [p.name for p in LQ_PARAMETERS]


@cache
def _controller(name: str = "lq-tracker"):
    return CONFIGS[name]().controller()


def _values(level: float, corners: np.ndarray, parameters=LQ_PARAMETERS) -> dict[str, np.ndarray]:
    values = corner_values(parameters, level, corners)
    return {p.name: values[:, j] for j, p in enumerate(parameters)}


def _member(plants: PlantBatch, k: int) -> SampledPlant:
    from uavtrack.models.linear import LinearSystem

    system = LinearSystem(A=plants.A[k], B=plants.B[k], C=plants.C[k], G=plants.G[k], dt=plants.dt)
    return SampledPlant(system, 0, INPUT_LIMITS, "corner")


@pytest.mark.parametrize("corner", [0, 1234, 4095])
def test_corner_plant_matches_an_independent_series_construction(corner: int) -> None:
    """Airframe + actuators + Padé built with the package's LinearSystem tools, ZOH: same step response."""
    values = _values(35.0, np.array([corner]))
    plants = corner_plants(values)
    v = {k: float(a[0]) for k, a in values.items()}
    params = LateralParameters(**{k: v[k] for k in ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr")})
    chain = series(pade_delay(v["T_d"], INPUTS), series(second_order_lag(1.0 / v["T_act"], v["xi_act"], INPUTS),
                                                        lateral_model(params)))
    reference = chain.discretize(0.04)
    for j in range(2):
        x_a = np.zeros(plants.A.shape[-1])
        x_b = np.zeros(reference.n)
        for _ in range(60):
            x_a = plants.A[0] @ x_a + plants.B[0][:, j]
            x_b = reference.A @ x_b + reference.B[:, j]
            np.testing.assert_allclose(x_a[:3], reference.C[:3] @ x_b if reference.C.shape[0] >= 3 else x_b[:3],
                                       atol=1e-9, rtol=1e-9)


def test_estimate_lag_is_the_identity_at_zero_and_a_first_order_lag_otherwise() -> None:
    values = _values(35.0, np.array([0, 1 << 11]))  # bit 11 = T_e: lower (0) and upper (0.084 s)
    assert values["T_e"][0] == 0.0 and values["T_e"][1] == pytest.approx(0.084)
    plants = corner_plants(values)
    np.testing.assert_array_equal(plants.C[0, 2], np.eye(plants.A.shape[-1])[2])
    a = np.exp(-0.04 / 0.084)
    assert plants.C[1, 2, 2] == pytest.approx(1 - a) and plants.C[1, 2, -1] == pytest.approx(a)


def test_engine_equals_the_single_plant_simulator_on_saturating_corners() -> None:
    """16 corners at 60 % through the batched engine and one by one through ``simulate``: equal to 1e-12.

    Corners 66, 70, 322 and 326 saturate at this level (found by a scan of the level)."""
    corners = np.r_[66, 70, 322, 326, np.arange(0, 4096, 341)[:12]]
    plants = corner_plants(_values(60.0, corners))
    controller = _controller()
    A_cl, _ = closed_loop_matrices(plants, controller)
    rho, _ = spectral_radii(A_cl)
    stable = np.flatnonzero(rho < 1 - 1e-9)
    assert stable.size >= 8
    sub = PlantBatch(A=plants.A[stable], B=plants.B[stable], G=plants.G[stable], C=plants.C[stable], dt=0.04,
                     input_delay=0, input_limits=plants.input_limits, name="x")
    scenario = roll_doublet()
    run = simulate_corners(sub, controller, scenario, keep=np.arange(stable.size))
    saturating = 0
    for i in range(stable.size):
        single = simulate(_member(sub, i), controller, scenario)
        np.testing.assert_allclose(run.traces["phi"][i], single.x[:, 2], atol=1e-12)
        np.testing.assert_allclose(run.traces["delta_a"][i], single.u[:, 0], atol=1e-12)
        assert run.saturated[i] == bool(single.saturated.any())
        saturating += int(run.saturated[i])
        for w, (t_change, t_end, target) in enumerate(((5.0, 32.0, 20.0), (32.0, 50.0, -20.0))):
            expected = settling_time(scenario.t, single.x[:, 2], t_change, t_end, np.radians(target))
            assert run.settling[i, w] == pytest.approx(float(expected), abs=1e-9)
        e_phi = single.x[:, 2] - scenario.reference[:, 0]
        assert run.norms[i, 0] == pytest.approx(np.sqrt(np.sum(e_phi**2)), rel=1e-12)
    assert saturating >= 1


def test_closed_loop_matrix_reproduces_the_unsaturated_simulation() -> None:
    plants = corner_plants(_values(35.0, np.array([5, 77])))
    controller = _controller()
    A_cl, _ = closed_loop_matrices(plants, controller)
    x0 = np.zeros(plants.A.shape[-1])
    x0[0], x0[2] = 0.02, 0.01
    single = simulate(_member(plants, 1), controller, roll_doublet(duration=2.0), x0=x0)
    z = np.concatenate([x0, controller.initial_memory(())])
    for k in range(40):
        np.testing.assert_allclose(z[: x0.size], single.x[k], atol=1e-12)
        z = A_cl[1] @ z


def test_divergence_guard_flags_an_unstable_corner_without_warnings() -> None:
    plants = corner_plants(_values(90.0, np.arange(64)))
    controller = _controller()
    rho, _ = spectral_radii(closed_loop_matrices(plants, controller)[0])
    unstable = np.flatnonzero(rho > 1.01)
    stable = np.flatnonzero(rho < 0.999)
    assert unstable.size and stable.size
    members = np.array([stable[0], unstable[0], stable[1]])
    sub = PlantBatch(A=plants.A[members], B=plants.B[members], G=plants.G[members], C=plants.C[members],
                     dt=0.04, input_delay=0, input_limits=plants.input_limits, name="x")
    alone = PlantBatch(A=plants.A[members[[0, 2]]], B=plants.B[members[[0, 2]]], G=plants.G[members[[0, 2]]],
                       C=plants.C[members[[0, 2]]], dt=0.04, input_delay=0, input_limits=plants.input_limits,
                       name="y")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = simulate_corners(sub, controller, roll_doublet())
        reference = simulate_corners(alone, controller, roll_doublet())
    assert run.diverged.tolist() == [False, True, False]
    np.testing.assert_array_equal(run.settling[[0, 2]], reference.settling)


@pytest.mark.parametrize(("name", "parameters"), [("lq-tracker", LQ_PARAMETERS), ("minimax", MM_PARAMETERS)])
def test_nominal_level_zero_is_stable_unsaturated_and_identical_in_every_corner(name, parameters) -> None:
    """Nominal PI at level 0 is 0 on the full parameter sets (first 64 corners of level 0)."""
    setup = CampaignSetup(parameters=parameters, controller=_controller(name),
                          scenario=roll_doublet(disturbances=name == "minimax"), noise=None, saw=None)
    arrays = evaluate_corners(setup, 0.0, 0, 64)
    summary = summarize_level(arrays)
    assert summary["PI"] == 0.0 and summary["P_sat"] == 0.0
    for key in ("rho", "settling", "norms", "gain"):
        assert np.all(arrays[key] == arrays[key][0]), key


def test_minimax_keeps_the_nominal_steady_roll_gain_at_every_stable_corner() -> None:
    """Thesis eqs. 5.3-5.5: the UDE makes the loop's steady state the nominal one, so Gr(1,1) = 1 to rounding."""
    setup = CampaignSetup(parameters=MM_PARAMETERS, controller=_controller("minimax"),
                          scenario=roll_doublet(duration=1.0, disturbances=True), noise=None, saw=None)
    arrays = evaluate_corners(setup, 35.0, 0, 64)
    stable = arrays["stable"]
    assert stable.sum() > 32
    np.testing.assert_allclose(arrays["gain"][stable, 0], 1.0, atol=1e-9)


def test_lq_steady_roll_gain_moves_with_the_model_error() -> None:
    setup = CampaignSetup(parameters=LQ_PARAMETERS, controller=_controller(), scenario=roll_doublet(duration=1.0),
                          noise=None, saw=None)
    nominal = evaluate_corners(setup, 0.0, 0, 1)["gain"][0, 0]
    varied = evaluate_corners(setup, 50.0, 0, 64)["gain"][:, 0]
    assert nominal == pytest.approx(1.0, abs=1e-9)
    assert np.nanmax(np.abs(varied - 1.0)) > 1e-3


def test_chunk_results_do_not_depend_on_the_chunk_size() -> None:
    setup = CampaignSetup(parameters=LQ_PARAMETERS, controller=_controller(), scenario=roll_doublet(duration=10.0),
                          noise=None, saw=None)
    whole = evaluate_corners(setup, 35.0, 0, 21)
    for size in (1, 7):
        parts = [evaluate_corners(setup, 35.0, start, min(start + size, 21)) for start in range(0, 21, size)]
        for key in ("valid", "stable", "rho", "settling", "norms", "gain", "saturated"):
            joined = np.concatenate([p[key] for p in parts])
            np.testing.assert_allclose(joined, whole[key], rtol=0, atol=1e-12, err_msg=key)


def test_thesis_form_is_the_design_model_and_matches_the_full_loop_at_dc() -> None:
    """Thesis eq. 5.2: the full-loop steady roll gain equals the thesis-form Gr(1,1) at every stable corner."""
    from uavtrack.analysis.robustness.thesis_form import design_models, thesis_form_gains
    from uavtrack.models.ultrastick import design_model

    design = CONFIGS["lq-tracker"]().design()
    values = _values(35.0, np.arange(0, 4096, 131))
    A, B = design_models(values)
    for k in (0, 7, 31):
        params = LateralParameters(**{n: float(values[n][k]) for n in ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda",
                                                                         "Ndr")})
        reference = design_model(params, 0.04, delay=float(values["T_d"][k]))
        np.testing.assert_allclose(A[k], reference.A, atol=1e-14)
        np.testing.assert_allclose(B[k], reference.B, atol=1e-14)
    nominal = thesis_form_gains(_values(0.0, np.array([0])), design.K_x, design.K_r)
    expected = np.abs(np.linalg.eigvals(design.system.A - design.system.B @ design.K_x)).max()
    assert nominal["rho_design"][0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(nominal["Gr"][0], np.diag([1.0, 0.0]), atol=1e-9)
    from functools import partial

    setup = CampaignSetup(parameters=LQ_PARAMETERS, controller=_controller(), scenario=roll_doublet(duration=1.0),
                          noise=None, saw=None,
                          design_measures=partial(thesis_form_gains, K_x=design.K_x, K_r=design.K_r))
    arrays = evaluate_corners(setup, 35.0, 0, 64)
    both = arrays["stable"] & (arrays["rho_design"] < 1.0)
    assert both.sum() > 32
    # Not to 1e-9 as docs/theory/robustness-campaign.md expects: the full loop's controller rebuilds its washout
    # state with the nominal discretized design model, whose ZOH row couples the washout to the airframe states
    # within a sample; the thesis form feeds it the corner's own. Measured: 1e-14 where only Lp / Lda-type bits
    # differ, up to 1.5e-8.
    np.testing.assert_allclose(arrays["gain"][both, 0], arrays["Gr_design"][both, 0], rtol=1e-7)
    summary = summarize_level(arrays)
    assert summary["PI_design"] == 0.0 and summary["Gr_design_22_max"] == pytest.approx(0.0, abs=1e-12)


def test_minimax_thesis_form_keeps_the_nominal_steady_state_at_every_stable_corner() -> None:
    """Thesis eq. 3.28: C_r G^r_x = diag(1, 0) and C_r G^d_x = 0 at every stable corner; Gd = I at the nominal."""
    from uavtrack.analysis.robustness.thesis_form import design_models, minimax_thesis_form

    design = CONFIGS["minimax"]().design()
    system = design.system
    nominal = {p.name: v for p, v in zip(MM_PARAMETERS, corner_values(MM_PARAMETERS, 0.0, np.array([0])).T,
                                           strict=True)}
    A, B, G = design_models(nominal, with_disturbance=True)
    np.testing.assert_allclose(B[0], system.B, atol=1e-14)
    np.testing.assert_allclose(A[0], system.A, atol=1e-14)
    np.testing.assert_allclose(G[0], system.G, atol=1e-14)
    at_nominal = minimax_thesis_form(nominal, system.A, system.B, system.G, design.K_x, design.K_r, design.K_d)
    np.testing.assert_allclose(at_nominal["Gd"][0], np.eye(2), atol=1e-12)
    values = corner_values(MM_PARAMETERS, 25.0, np.arange(0, 32768, 509))
    out = minimax_thesis_form({p.name: values[:, j] for j, p in enumerate(MM_PARAMETERS)}, system.A, system.B,
                              system.G, design.K_x, design.K_r, design.K_d)
    stable = out["rho_design"] < 1.0
    assert 5 < stable.sum() < stable.size  # both kinds at this level
    np.testing.assert_allclose(out["Gr"][stable], np.broadcast_to(np.diag([1.0, 0.0]), (stable.sum(), 2, 2)),
                               atol=1e-12)
    assert np.nanmax(out["sigma_Gdx"]) < 1e-12
    assert np.nanmax(np.abs(out["Gd"][stable] - np.eye(2))) > 1e-3  # the model error shows up in Gd instead
