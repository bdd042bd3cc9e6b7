"""The ``exact`` and ``integer`` delay models of the corner plants
(docs/theory/robustness-campaign.md, closed-loop assembly)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
from uavtrack.errors import InvalidValueError
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.ultrastick import NOMINAL
from uavtrack.sim.robust.corner_plants import (
    corner_plants,
    corner_state_names,
    delay_buffer_length,
    delay_split,
)
from uavtrack.sim.robust.linear_form import closed_loop_from_form, linear_form

DT = 0.04


def _nominal(delays: list[float], **changes: float) -> dict[str, np.ndarray]:
    base = {**vars(NOMINAL), "T_act": 0.0398, "xi_act": 0.7, "T_e": 0.0, **changes}
    values = {key: np.full(len(delays), float(value)) for key, value in base.items()}
    values["T_d"] = np.asarray(delays, dtype=float)
    return values


def _continuous_airframe() -> tuple[np.ndarray, np.ndarray]:
    """``[p, r, φ, δa, δa', δr, δr']`` driven by the delayed command, written out here independently."""
    T, xi = 0.0398, 0.7
    A = np.zeros((7, 7))
    A[0, :2], A[1, :2] = (NOMINAL.Lp, NOMINAL.Lr), (NOMINAL.Np, NOMINAL.Nr)
    A[2, 0] = 1.0
    A[0, 3], A[0, 5], A[1, 3], A[1, 5] = NOMINAL.Lda, NOMINAL.Ldr, NOMINAL.Nda, NOMINAL.Ndr
    B = np.zeros((7, 2))
    for i, s in enumerate((3, 5)):
        A[s, s + 1] = 1.0
        A[s + 1, s], A[s + 1, s + 1] = -1.0 / T**2, -2.0 * xi / T
        B[s + 1, i] = 1.0 / T**2
    return A, B


def _fine_reference(T_d: float, commands: np.ndarray, substeps: int) -> np.ndarray:
    """The delayed ZOH input integrated on a grid ``Ts / substeps`` that holds ``T_d`` exactly."""
    A, B = _continuous_airframe()
    h = DT / substeps
    block = np.zeros((9, 9))
    block[:7, :7], block[:7, 7:] = A, B
    step = expm(block * h)
    Phi, Gamma = step[:7, :7], step[:7, 7:]
    lag = round(T_d / h)
    x = np.zeros(7)
    states = [x]
    for j in range(commands.shape[0] * substeps):
        source = (j - lag) // substeps  # the command in force on [j h, (j + 1) h) after the delay
        u = commands[source] if source >= 0 else np.zeros(2)
        x = Phi @ x + Gamma @ u
        if (j + 1) % substeps == 0:
            states.append(x)
    return np.array(states[:-1])


def _run(plants, commands: np.ndarray, member: int = 0) -> np.ndarray:
    x = np.zeros(plants.A.shape[-1])
    out = []
    for u in commands:
        out.append(x[:7].copy())
        x = plants.A[member] @ x + plants.B[member] @ u
    return np.array(out)


@pytest.mark.parametrize("T_d", [0.19, 0.21, 0.2, 0.03])
def test_exact_delay_equals_a_fine_grid_integration_of_the_delayed_input(T_d: float) -> None:
    commands = np.random.default_rng(7).normal(scale=0.05, size=(40, 2))
    plants = corner_plants(_nominal([T_d]), delay="exact")
    np.testing.assert_allclose(_run(plants, commands), _fine_reference(T_d, commands, 100), atol=1e-11, rtol=1e-9)


def test_integer_delay_rounds_to_whole_samples() -> None:
    commands = np.random.default_rng(3).normal(scale=0.05, size=(30, 2))
    plants = corner_plants(_nominal([0.19, 0.21]), delay="integer", buffer_length=6)
    for member in range(2):  # 4.75 and 5.25 samples both become 5
        np.testing.assert_allclose(_run(plants, commands, member), _fine_reference(0.2, commands, 1),
                                   atol=1e-12, rtol=1e-9)
    whole, fraction = delay_split(np.array([0.18, 0.19, 0.21, 0.22, 0.02]), DT, "integer")
    np.testing.assert_array_equal(whole, [5, 5, 5, 6, 1])  # 4.5 and 0.5 round half up
    np.testing.assert_array_equal(fraction, 0.0)


def test_exact_equals_integer_bitwise_on_whole_sample_delays() -> None:
    values = _nominal([0.2, 0.12, 0.28])
    exact = corner_plants(values, delay="exact", buffer_length=8)
    integer = corner_plants(values, delay="integer", buffer_length=8)
    np.testing.assert_array_equal(exact.A, integer.A)
    np.testing.assert_array_equal(exact.B, integer.B)


def test_a_longer_register_changes_no_response() -> None:
    commands = np.random.default_rng(5).normal(scale=0.05, size=(30, 2))
    short = corner_plants(_nominal([0.19]), delay="exact")
    long = corner_plants(_nominal([0.19]), delay="exact", buffer_length=12)
    assert long.A.shape[-1] == short.A.shape[-1] + 2 * (12 - 5)
    np.testing.assert_allclose(_run(long, commands), _run(short, commands), atol=1e-15)
    assert len(corner_state_names("exact", 12)) == long.A.shape[-1]
    assert corner_state_names("exact", 12)[-1] == "phi_lag"


@pytest.mark.parametrize("delay", ["exact", "integer"])
def test_closed_loop_steady_state_does_not_depend_on_the_delay_model(delay: str) -> None:
    """A pure delay has unit DC gain: the tracker's steady roll per unit reference is the same in every model."""
    controller = CONFIGS["lq-tracker"]().controller()
    form = linear_form(controller, n_measured=3)
    values = corner_values(LQ_PARAMETERS, 25.0, np.arange(0, 4096, 257))
    named = {p.name: values[:, j] for j, p in enumerate(LQ_PARAMETERS)}
    gains = {}
    for model in ("pade2", delay):
        plants = corner_plants(named, delay=model)  # type: ignore[arg-type]
        A_cl, B_ref = closed_loop_from_form(plants.A, plants.B, plants.C, form)
        stable = np.max(np.abs(np.linalg.eigvals(A_cl)), axis=-1) < 1.0
        steady = np.linalg.solve(np.eye(A_cl.shape[-1]) - A_cl[stable], B_ref[stable])
        gains[model] = (stable, steady[:, 2, :])
    common = gains["pade2"][0] & gains[delay][0]
    assert common.sum() >= 8
    np.testing.assert_allclose(gains[delay][1][common[gains[delay][0]]], gains["pade2"][1][common[gains["pade2"][0]]],
                               rtol=1e-9, atol=1e-12)


def test_buffer_length_holds_the_largest_delay() -> None:
    assert delay_buffer_length(0.38, DT, "exact") == 10  # 9.5 samples: u_{k-9} and u_{k-10}
    assert delay_buffer_length(0.38, DT, "integer") == 10  # rounds to 10
    assert delay_buffer_length(0.2, DT, "exact") == 6
    assert delay_buffer_length(0.2, DT, "pade2") == 0


def test_bad_delay_arguments_are_refused() -> None:
    with pytest.raises(InvalidValueError, match=r"delay must be one of \('pade2', 'exact', 'integer'\); got 'pade3'"):
        corner_plants(_nominal([0.2]), delay="pade3")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match=r"buffer_length = 4 samples is shorter than the longest delay needs "
                                                r"\(6 samples for T_d = 0.2 s\)"):
        corner_plants(_nominal([0.2]), delay="exact", buffer_length=4)
    with pytest.raises(InvalidValueError, match="max_delay must be a positive delay in s; got -1"):
        delay_buffer_length(-1.0, DT, "exact")
    with pytest.raises(InvalidValueError, match="the 'pade2' model has no sample split"):
        delay_split(np.array([0.2]), DT, "pade2")
    with pytest.raises(InvalidValueError, match="T_act and T_d must be positive"):
        corner_plants(_nominal([0.0]), delay="integer")
