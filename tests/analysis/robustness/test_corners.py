"""Corner enumeration, levels, Monte Carlo draws and seeds (docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import contextlib
import warnings

import numpy as np
import pytest

from uavtrack.analysis.robustness import (
    LQ_PARAMETERS,
    MM_PARAMETERS,
    LevelGrid,
    OffGridLevelWarning,
    UncertainParameter,
    check_level,
    corner_count,
    corner_seed,
    corner_signs,
    corner_values,
    lag_time,
    monte_carlo_values,
    nominal_vector,
    parse_levels,
    valid_mask,
)
from uavtrack.analysis.robustness.corners import OFF_GRID_INDEX_BASE
from uavtrack.errors import InvalidValueError
from uavtrack.models.ultrastick import NOMINAL

LQ_NAMES = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr", "T_act", "xi_act", "T_d", "T_e")
MM_NAMES = ("Lp", "Lr", "Np", "Nr", "Lda", "Ldr", "Nda", "Ndr", "T_act", "xi_act", "T_d", "Ix", "Ixz", "Iz", "T_e")


# --- parameter sets ---------------------------------------------------------------------------------------------
def test_parameter_sets_follow_the_spec_order_and_nominals():
    assert tuple(p.name for p in LQ_PARAMETERS) == LQ_NAMES
    assert tuple(p.name for p in MM_PARAMETERS) == MM_NAMES
    nominal = {p.name: p.nominal for p in MM_PARAMETERS}
    for name in LQ_NAMES[:8]:
        assert nominal[name] == getattr(NOMINAL, name)
    assert nominal["Lp"] == pytest.approx(-16.0933) and nominal["Lda"] == pytest.approx(157.011, abs=1e-3)
    assert nominal["T_act"] == pytest.approx(1.0 / (2 * np.pi * 4.0))
    assert nominal["T_act"] == pytest.approx(0.0398, abs=1e-4)
    assert (nominal["xi_act"], nominal["T_d"], nominal["T_e"]) == (0.7, 0.2, 0.0)
    assert (nominal["Ix"], nominal["Ixz"], nominal["Iz"]) == (0.07151, 0.014, 0.15364)
    scales = {p.name: p.scale for p in MM_PARAMETERS}
    assert scales.pop("Np") == 2.0 and set(scales.values()) == {1.0}
    assert [p.name for p in MM_PARAMETERS if not p.keep_sign] == ["Np"]
    assert MM_PARAMETERS[-1].kind == "lag" and {p.kind for p in MM_PARAMETERS[11:14]} == {"inertia"}


def test_parameter_rejects_bad_kind_scale_and_lag_nominal():
    with pytest.raises(InvalidValueError, match="kind of X"):
        UncertainParameter("X", 1.0, 1.0, "-", "bogus")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="scale of X"):
        UncertainParameter("X", 1.0, 0.0, "-", "derivative")
    with pytest.raises(InvalidValueError, match="nominal of X must be finite"):
        UncertainParameter("X", float("nan"), 1.0, "-", "derivative")
    with pytest.raises(InvalidValueError, match="lag parameter T_x"):
        UncertainParameter("T_x", 0.1, 1.0, "s", "lag")


# --- enumeration ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("parameters", [LQ_PARAMETERS, MM_PARAMETERS], ids=["LQ12", "MM15"])
def test_enumeration_is_complete_and_unique(parameters):
    n = len(parameters)
    total = corner_count(n)
    assert total == 2**n
    ids = np.arange(total)
    signs = corner_signs(ids, n)
    assert signs.shape == (total, n)
    # 2^n distinct sign vectors
    assert np.unique(signs, axis=0).shape[0] == total
    # bits -> index inverts index -> bits (bijection)
    bits = (signs > 0).astype(np.int64)
    assert np.array_equal(bits @ (1 << np.arange(n)), ids)
    # each parameter upper in exactly half the corners
    assert np.array_equal((signs > 0).sum(axis=0), np.full(n, 2 ** (n - 1)))


@pytest.mark.parametrize("parameters", [LQ_PARAMETERS, MM_PARAMETERS], ids=["LQ12", "MM15"])
@pytest.mark.parametrize("level", [35.0, 60.0])
def test_corner_values_follow_the_formula(parameters, level):
    n = len(parameters)
    ids = np.arange(2**n)
    values = corner_values(parameters, level, ids)
    L = level / 100.0
    nominal = nominal_vector(parameters)
    for j, parameter in enumerate(parameters):
        upper = (ids >> j) & 1 == 1
        if parameter.kind == "lag":
            assert np.unique(values[:, j]).tolist() == [0.0, lag_time(level_pct=level)]
            assert np.all(values[upper, j] == lag_time(level_pct=level)) and np.all(values[~upper, j] == 0.0)
            continue
        scale = 2.0 if parameter.name == "Np" else 1.0
        assert np.allclose(values[upper, j], nominal[j] * (1 + scale * L), rtol=1e-15, atol=0)
        assert np.allclose(values[~upper, j], nominal[j] * (1 - scale * L), rtol=1e-15, atol=0)
        assert np.unique(values[:, j]).size == 2
    np_col = [p.name for p in parameters].index("Np")
    assert values[:, np_col].min() == pytest.approx(NOMINAL.Np * (1 - 2 * L))
    # the Np sign flips above 50 %
    assert (values[:, np_col].min() < 0) == (level > 50)


def test_single_corner_by_bits():
    # corner 0: all lower; corner 2^n - 1: all upper; corner 1 << 2: only Np upper
    values = corner_values(LQ_PARAMETERS, 35.0, [0, 2**12 - 1, 1 << 2])
    nominal = nominal_vector(LQ_PARAMETERS)
    assert values[0, 2] == pytest.approx(NOMINAL.Np * 0.3) and values[1, 2] == pytest.approx(NOMINAL.Np * 1.7)
    assert values[0, -1] == 0.0 and values[1, -1] == pytest.approx(0.084)
    assert values[2, 2] == pytest.approx(NOMINAL.Np * 1.7)
    assert values[2, 0] == pytest.approx(nominal[0] * 0.65)
    assert np.array_equal(corner_values(LQ_PARAMETERS, 0.0, [0, 4095])[:, :-1], np.tile(nominal[:-1], (2, 1)))


def test_corner_ids_out_of_range_are_refused():
    with pytest.raises(InvalidValueError, match="corner id 4096"):
        corner_values(LQ_PARAMETERS, 35.0, [0, 4096])
    with pytest.raises(InvalidValueError, match="corner id -1"):
        corner_values(LQ_PARAMETERS, 35.0, [-1])
    with pytest.raises(InvalidValueError, match="integers"):
        corner_values(LQ_PARAMETERS, 35.0, [0.5])


def test_corner_count_refuses_more_than_20_parameters():
    assert corner_count(20) == 2**20
    with pytest.raises(InvalidValueError, match=r"n = 21 > 20.*--mode mc --samples N"):
        corner_count(21)


# --- T_e rule ---------------------------------------------------------------------------------------------------
def test_lag_rule_matches_the_thesis_quotes_and_the_cap():
    assert lag_time(7) == pytest.approx(0.084) and lag_time(level_pct=35.0) == pytest.approx(0.084)
    assert lag_time(3) == pytest.approx(0.036) and lag_time(level_pct=15.0) == pytest.approx(0.036)
    assert lag_time(level_pct=75.0) == pytest.approx(0.18)
    assert lag_time(18) == pytest.approx(0.18) and lag_time(level_pct=90.0, rule="clamp") == pytest.approx(0.18)
    assert lag_time(18, rule="linear") == pytest.approx(0.216)
    assert lag_time(level_pct=90.0, rule="linear") == pytest.approx(0.216)
    assert lag_time(level_pct=7.5) == pytest.approx(0.018)  # off the grid: 0.012 * 7.5 / 5
    grid = parse_levels("0:90:5")
    clamp, linear = grid.lag_times("clamp"), grid.lag_times("linear")
    assert np.flatnonzero(clamp != linear).tolist() == [16, 17, 18]  # only 80-90 % differ
    with pytest.raises(InvalidValueError, match="exactly one"):
        lag_time()
    with pytest.raises(InvalidValueError, match="te_rule"):
        lag_time(3, rule="cubic")  # type: ignore[arg-type]


# --- invalid corners --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("level", "fraction"), [(0.0, 0.0), (50.0, 0.0), (76.0, 0.0), (76.5, 0.125),
                                                 (80.0, 0.125), (85.0, 0.125), (90.0, 0.125)])
def test_invalid_inertia_corners(level, fraction):
    ids = np.arange(2**15)
    with pytest.warns(OffGridLevelWarning) if level in (76.0, 76.5) else contextlib.nullcontext():
        LevelGrid((level,))
    values = corner_values(MM_PARAMETERS, level, ids)
    valid = valid_mask(values, MM_PARAMETERS)
    assert np.mean(~valid) == fraction
    if fraction:
        # exactly the corners with Ix, Iz lower and Ixz upper
        ix, ixz, iz = 11, 12, 13
        expected = ((ids >> ix) & 1 == 0) & ((ids >> ixz) & 1 == 1) & ((ids >> iz) & 1 == 0)
        assert np.array_equal(~valid, expected)


def test_lq_corners_are_always_valid_and_nonfinite_rows_are_not():
    values = corner_values(LQ_PARAMETERS, 90.0, np.arange(4096))
    assert valid_mask(values, LQ_PARAMETERS).all()
    values[3, 0] = np.nan
    values[5, 8] = -0.01  # T_act changed sign
    assert np.flatnonzero(~valid_mask(values, LQ_PARAMETERS)).tolist() == [3, 5]


# --- Monte Carlo --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dist", ["uniform", "normal", "corner"])
def test_monte_carlo_is_reproducible_per_sample_and_differs_across_samples(dist):
    full = monte_carlo_values(MM_PARAMETERS, 35.0, 7, 50, seed=1234, dist=dist)
    assert full.shape == (50, 15)
    # the same sample ids drawn alone or in another chunk give the same rows, bitwise
    chunk = monte_carlo_values(MM_PARAMETERS, 35.0, 7, np.array([40, 3, 17]), seed=1234, dist=dist)
    assert np.array_equal(chunk, full[[40, 3, 17]])
    assert np.array_equal(monte_carlo_values(MM_PARAMETERS, 35.0, 7, 50, seed=1234, dist=dist), full)
    # different samples, levels and seeds differ
    assert np.unique(full, axis=0).shape[0] == 50
    other_level = monte_carlo_values(MM_PARAMETERS, 35.0, 8, 50, seed=1234, dist=dist)
    other_seed = monte_carlo_values(MM_PARAMETERS, 35.0, 7, 50, seed=1235, dist=dist)
    assert not np.array_equal(other_level, full) and not np.array_equal(other_seed, full)
    # row s is generated from SeedSequence(seed, spawn_key=(2, i, s)) only
    rng = np.random.default_rng(np.random.SeedSequence(1234, spawn_key=(2, 7, 3)))
    if dist == "uniform":
        xi = rng.uniform(-1.0, 1.0, 15)
        expected = nominal_vector(MM_PARAMETERS) * (1 + 0.35 * np.array([p.scale for p in MM_PARAMETERS]) * xi)
        assert np.allclose(full[3, :-1], expected[:-1], rtol=1e-15, atol=0)
        assert full[3, -1] == pytest.approx(0.084 * 0.5 * (1 + xi[-1]))


def test_monte_carlo_ranges():
    nominal = nominal_vector(LQ_PARAMETERS)
    uniform = monte_carlo_values(LQ_PARAMETERS, 35.0, 7, 400, seed=5, dist="uniform")
    ratio = uniform[:, :-1] / nominal[:-1] - 1.0
    bound = 0.35 * np.array([p.scale for p in LQ_PARAMETERS[:-1]])
    assert np.all(np.abs(ratio) <= bound + 1e-12)
    assert np.all((uniform[:, -1] >= 0) & (uniform[:, -1] <= 0.084 + 1e-15))
    corner = monte_carlo_values(LQ_PARAMETERS, 35.0, 7, 400, seed=5, dist="corner")
    assert np.allclose(np.abs(corner[:, :-1] / nominal[:-1] - 1.0), bound, rtol=1e-12)
    assert set(np.unique(corner[:, -1]).round(12)) == {0.0, 0.084}
    normal = monte_carlo_values(LQ_PARAMETERS, 35.0, 7, 4000, seed=5, dist="normal", kappa=2.0)
    spread = np.std(normal[:, 0] / nominal[0] - 1.0)
    assert spread == pytest.approx(0.35 / 2.0, rel=0.05)
    with pytest.raises(InvalidValueError, match="dist"):
        monte_carlo_values(LQ_PARAMETERS, 35.0, 7, 4, seed=5, dist="beta")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="kappa"):
        monte_carlo_values(LQ_PARAMETERS, 35.0, 7, 4, seed=5, dist="normal", kappa=0.0)


# --- seeds ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("seed", "k", "i", "c"), [(0, 0, 0, 0), (1234, 1, 7, 4095), (2**40 + 3, 2, 18, 32767)])
def test_spawn_key_equals_the_spawn_tree(seed, k, i, c):
    addressed = corner_seed(seed, k, i, c)
    tree = np.random.SeedSequence(seed).spawn(k + 1)[k].spawn(i + 1)[i].spawn(c + 1)[c]
    assert addressed.spawn_key == tree.spawn_key == (k, i, c)
    assert np.array_equal(addressed.generate_state(8), tree.generate_state(8))
    direct = np.random.SeedSequence(seed, spawn_key=(k, i, c))
    assert np.array_equal(addressed.generate_state(4), direct.generate_state(4))
    assert np.array_equal(np.random.default_rng(addressed).random(5), np.random.default_rng(tree).random(5))


# --- level grid validation (bad input) ----------------------------------------------------------------------------
def test_parse_levels_range_and_list():
    with warnings.catch_warnings():
        warnings.simplefilter("error", OffGridLevelWarning)  # on-grid levels do not warn
        grid = parse_levels("0:90:5")
    assert grid.levels_pct == tuple(float(5 * i) for i in range(19)) and len(grid) == 19
    assert grid.indices == tuple(range(19)) and all(grid.on_grid)
    pair = parse_levels("0,35")
    assert pair.levels_pct == (0.0, 35.0) and pair.indices == (0, 7)
    assert np.allclose(pair.fractions, [0.0, 0.35])
    assert parse_levels(" 35 ").levels_pct == (35.0,)


def test_unsorted_grid_names_the_entry():
    with pytest.raises(InvalidValueError, match=r"level entry 2 \(10 %\) is below entry 1 \(35 %\)"):
        parse_levels("0,35,10")


def test_duplicated_grid_names_the_entry():
    with pytest.raises(InvalidValueError, match=r"level entry 2 \(35 %\) duplicates entry 1"):
        parse_levels("0,35,35")


def test_empty_grid_is_refused():
    with pytest.raises(InvalidValueError, match="empty"):
        parse_levels("")
    with pytest.raises(InvalidValueError, match="empty"):
        LevelGrid(())
    with pytest.raises(InvalidValueError, match="level entry 1 of '0,,35' is empty"):
        parse_levels("0,,35")
    with pytest.raises(InvalidValueError, match="empty: stop 0 is below start 90"):
        parse_levels("90:0:5")


def test_negative_grid_entry_names_the_entry():
    with pytest.raises(InvalidValueError, match=r"level entry 0 \(-5 %\) is negative"):
        parse_levels("-5,0,35")
    with pytest.raises(InvalidValueError, match=r"level entry 0 \(-10 %\) is negative"):
        parse_levels("-10:10:5")


def test_unparsable_grid_entry_names_the_entry():
    with pytest.raises(InvalidValueError, match="level entry 'abc'"):
        parse_levels("0,abc")
    with pytest.raises(InvalidValueError, match="level entry 1 \\('nan'\\) is not finite"):
        LevelGrid((0.0, "nan"))  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="step of level range '0:90:0' must be positive"):
        parse_levels("0:90:0")
    with pytest.raises(InvalidValueError, match="start:stop:step"):
        parse_levels("0:90")


def test_keep_sign_level_names_parameter_and_level():
    with pytest.raises(InvalidValueError, match=r"level 100 % would make Lp reach zero"):
        parse_levels("0,100", LQ_PARAMETERS)
    with pytest.raises(InvalidValueError, match=r"level 100 % would make Lp"):
        corner_values(LQ_PARAMETERS, 100.0, [0])
    # only Np may change sign: a keep-sign parameter with scale 2 fails already at 50 %
    doubled = (UncertainParameter("T_act", 0.04, 2.0, "s", "actuator"),)
    with pytest.raises(InvalidValueError, match=r"level 50 % would make T_act.*L \* scale = 1"):
        check_level(doubled, 50.0)
    assert check_level(doubled, 45.0) == pytest.approx(0.45)
    # Np at 2L = 180 % is allowed
    assert parse_levels("0:95:5", LQ_PARAMETERS).levels_pct[-1] == 95.0


def test_off_grid_level_warns_and_interpolates_the_lag():
    with pytest.warns(OffGridLevelWarning, match=r"\[12.5\]"):
        grid = parse_levels("0,12.5,35")
    assert grid.on_grid == (True, False, True)
    assert grid.indices == (0, OFF_GRID_INDEX_BASE + 1250, 7)
    assert np.allclose(grid.lag_times(), [0.0, 0.03, 0.084])
    values = corner_values(LQ_PARAMETERS, 12.5, [2**11])
    assert values[0, -1] == pytest.approx(0.03)
    with pytest.warns(OffGridLevelWarning):
        capped = parse_levels("87.5").lag_times()
    assert capped[0] == pytest.approx(0.18)
