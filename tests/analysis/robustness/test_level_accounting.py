"""How invalid, unstable, marginal and diverged corners are counted (docs/theory/robustness-campaign.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.evaluate import CampaignSetup, evaluate_corners, summarize_level
from uavtrack.analysis.robustness.parameters import MM_PARAMETERS
from uavtrack.analysis.robustness.statistics import clopper_pearson
from uavtrack.experiments.config import CONFIGS
from uavtrack.sim.linear.scenario import roll_doublet


def _arrays(kinds: str) -> dict[str, np.ndarray]:
    """Synthetic per-corner arrays: ``i`` invalid, ``u`` unstable, ``m`` marginal, ``d`` diverged, ``s`` saturated,
    ``n`` not settled, ``.`` a clean stable corner."""
    n = len(kinds)
    code = np.array(list(kinds))
    settling = np.tile([1.0, 2.0], (n, 1))
    settling[code == "n", 1] = np.inf
    simulated = np.isin(code, [".", "s", "n"])
    norms = np.where(simulated[:, None], np.arange(n, dtype=float)[:, None] + np.zeros(5), np.nan)
    return {
        "corner": np.arange(n), "valid": code != "i", "stable": np.isin(code, [".", "s", "n", "d"]),
        "marginal": code == "m", "diverged": code == "d", "saturated": code == "s",
        "rho": np.where(code == "i", np.nan, np.where(np.isin(code, ["u"]), 1.2, np.where(code == "m", 1.0, 0.9))),
        "settling": np.where(simulated[:, None], settling, np.nan), "norms": norms,
        "gain": np.where(np.isin(code, [".", "s", "n", "d"])[:, None], 1.0, np.nan) + np.zeros((n, 2)),
    }


def test_invalid_corners_leave_every_denominator_and_are_counted() -> None:
    summary = summarize_level(_arrays("iiuum.....sndd"))
    assert summary["n_all"] == 14 and summary["n_invalid"] == 2 and summary["n_valid"] == 12
    assert summary["n_unstable"] == 2 and summary["n_marginal"] == 1
    assert summary["PI"] == pytest.approx(3 / 12)
    lower, upper = clopper_pearson(3, 12)
    assert summary["PI_lower"] == pytest.approx(float(lower)) and summary["PI_upper"] == pytest.approx(float(upper))
    # diverged corners join PI_sim only; P_sat and P_NS are over the 7 simulated corners
    assert summary["n_diverged"] == 2 and summary["PI_sim"] == pytest.approx(5 / 12)
    assert summary["P_sat"] == pytest.approx(1 / 7) and summary["P_NS"] == pytest.approx(1 / 7)
    assert summary["n_sat"] == 1 and summary["n_not_settled"] == 1
    # extremes skip the never-settling corner and name the worst simulated corner by id
    assert summary["Ts2_max_s"] == 2.0 and summary["norm_e_phi_max"] == 11.0 and summary["norm_e_phi_argmax"] == 11


def test_a_level_without_valid_corners_has_no_probabilities() -> None:
    summary = summarize_level(_arrays("iii"))
    assert summary["n_valid"] == 0
    assert summary["PI"] is None and summary["PI_sim"] is None and summary["P_sat"] is None


def test_physically_invalid_and_unstable_corners_are_not_simulated() -> None:
    """At 90 % the inertia matrix of some minimax corners is not positive definite; some others are unstable."""
    setup = CampaignSetup(parameters=MM_PARAMETERS, controller=CONFIGS["minimax"]().controller(),
                          scenario=roll_doublet(duration=2.0, disturbances=True), noise=None, saw=None)
    start, stop = 2048, 6144  # bit 11 (Ix) and bit 12 (Ixz) both flip in this range
    values = corner_values(MM_PARAMETERS, 90.0, np.arange(start, stop))
    names = [p.name for p in MM_PARAMETERS]
    Ix, Ixz, Iz = (values[:, names.index(k)] for k in ("Ix", "Ixz", "Iz"))
    bad = np.flatnonzero(Ix * Iz - Ixz**2 <= 0)
    assert bad.size > 0
    out = evaluate_corners(setup, 90.0, start, stop)
    assert not out["valid"][bad].any()
    assert np.isnan(out["rho"][bad]).all() and np.isnan(out["norms"][bad]).all()
    unstable = out["valid"] & ~out["stable"]
    assert unstable.any()
    assert np.all(out["rho"][unstable] >= 1.0 - 1e-9)
    np.testing.assert_allclose(np.hypot(*out["lambda_dominant"][out["valid"]].T), out["rho"][out["valid"]], rtol=1e-12)
    assert np.isnan(out["settling"][unstable]).all() and np.isnan(out["norms"][unstable]).all()
    assert not out["saturated"][unstable].any()
    summary = summarize_level(out)
    assert summary["n_invalid"] == bad.size
    assert summary["PI"] == pytest.approx(unstable.sum() / out["valid"].sum())
