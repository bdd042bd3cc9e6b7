"""Per-corner cost of the stability stage: ZOH, A_cl build, eigenvalues and steady state
(docs/theory/robustness-campaign.md: batched engine, benchmarks).

Corners: the LQ campaign's level 35 %, the first 1024 stable ones in corner-id order (quick: 256); the corner
selection is not timed. Cases, all in µs per corner: ``zoh`` (``corner_plants``: the stacked matrix
exponential), ``a_cl`` (``closed_loop_from_form`` against the probing ``closed_loop_matrices``, max
difference ≤ 1e-10), ``eigvals`` (one batched ``np.linalg.eigvals`` against a Python loop over corners,
spectral radii equal to 1e-12) and ``steady_state`` (one batched ``np.linalg.solve(I − A_cl, RHS)`` with
2 + 8 + 2 right-hand sides against a loop, equal to 1e-12 relative). ``batched_over_loop`` is loop time over
batched time (> 1: batched is faster). One JSON line per case on stdout, logs on stderr; the exit status is
non-zero when a check fails; there are no timing assertions.

    python benchmarks/bench_stability.py [--quick]
"""

from __future__ import annotations

import os

# one BLAS thread, as in the campaign's workers (executors.py) and the reference setup
# (docs/theory/robustness-campaign.md): must be set before numpy is imported
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import json
import time

import numpy as np

from support import environment, log
from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
from uavtrack.experiments.config import CONFIGS
from uavtrack.sim.linear.batch import PlantBatch
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import closed_loop_matrices, spectral_radii
from uavtrack.sim.robust.linear_form import closed_loop_from_form, linear_form

LEVEL = 35.0











def _timed(function, repeats: int):
    """``(best seconds, last result)`` of ``repeats`` calls."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def _values(ids: np.ndarray) -> dict[str, np.ndarray]:
    values = corner_values(LQ_PARAMETERS, LEVEL, ids)
    return {p.name: values[:, j] for j, p in enumerate(LQ_PARAMETERS)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="256 corners, 2 repetitions")
    args = parser.parse_args()
    quick = args.quick
    count = 256 if quick else 1024
    repeats = 2 if quick else 3
    env = environment()
    controller = CONFIGS["lq-tracker"]().controller()
    form = linear_form(controller, n_measured=3)
    if form is None:
        raise RuntimeError("the lq-tracker controller has no linear form")

    log(f"selecting the first {count} stable corners at {LEVEL:g} %")
    candidates = np.arange(min(4096, 2 * count + 64))
    all_plants = corner_plants(_values(candidates))
    rho_all, _ = spectral_radii(closed_loop_from_form(all_plants.A, all_plants.B, all_plants.C, form)[0])
    ids = candidates[np.flatnonzero(rho_all < 1 - 1e-9)[:count]]
    values = _values(ids)
    N = ids.size

    log("zoh")
    zoh_s, plants = _timed(lambda: corner_plants(values), repeats)
    plants = PlantBatch(A=plants.A, B=plants.B, G=plants.G, C=plants.C, dt=plants.dt, input_delay=0,
                        input_limits=plants.input_limits, name="corners")

    log("A_cl build")
    form_s, (A_cl, B_ref) = _timed(lambda: closed_loop_from_form(plants.A, plants.B, plants.C, form), repeats)
    probe_s, (A_probe, B_probe) = _timed(lambda: closed_loop_matrices(plants, controller), repeats)
    a_cl_diff = float(max(np.abs(A_cl - A_probe).max(), np.abs(B_ref - B_probe).max()))
    a_cl_ok = a_cl_diff <= 1e-10

    log("eigvals")
    eig_batched_s, eig_batched = _timed(lambda: np.linalg.eigvals(A_cl), repeats)
    eig_loop_s, eig_loop = _timed(lambda: [np.linalg.eigvals(A_cl[k]) for k in range(N)], repeats)
    rho_batched = np.abs(eig_batched).max(axis=-1)
    rho_loop = np.array([np.abs(e).max() for e in eig_loop])
    rho_diff = float(np.abs(rho_batched - rho_loop).max())
    eig_ok = rho_diff <= 1e-12 and bool(np.all(rho_batched < 1 - 1e-9))

    log("steady state")
    n_cl, n_x = A_cl.shape[-1], plants.A.shape[-1]
    rng = np.random.default_rng(0)
    rhs = np.zeros((N, n_cl, 12))
    rhs[:, :, :2] = B_ref  # constant reference
    rhs[:, :, 2:10] = rng.standard_normal((n_cl, 8))  # stand-in for the 8 estimation-error columns (same cost)
    rhs[:, :n_x, 10:] = plants.G  # constant disturbance
    I_minus = np.eye(n_cl) - A_cl
    solve_batched_s, steady_batched = _timed(lambda: np.linalg.solve(I_minus, rhs), repeats)
    solve_loop_s, steady_loop = _timed(lambda: np.stack([np.linalg.solve(I_minus[k], rhs[k]) for k in range(N)]),
                                       repeats)
    scale = 1.0 + float(np.abs(steady_loop).max())
    solve_diff = float(np.abs(steady_batched - steady_loop).max())
    solve_ok = bool(np.all(np.isfinite(steady_batched))) and solve_diff <= 1e-12 * scale

    env["loadavg_end"] = os.getloadavg()[0]
    us = 1e6 / N
    common = {"bench": "stability", "quick": quick, "corners": int(N), "repeats": repeats}
    cases = [
        {**common, "case": "zoh", "n_plant": n_x, "us_per_corner": zoh_s * us, "best_s": zoh_s, "env": env},
        {**common, "case": "a_cl", "n_cl": n_cl, "us_per_corner": {"from_form": form_s * us, "probing": probe_s * us},
         "ratios": {"from_form_over_probing": probe_s / form_s},
         "checks": {"max_abs_diff_form_vs_probing": a_cl_diff, "ok": a_cl_ok}, "env": env},
        {**common, "case": "eigvals", "n_cl": n_cl,
         "us_per_corner": {"batched": eig_batched_s * us, "loop": eig_loop_s * us},
         "ratios": {"batched_over_loop": eig_loop_s / eig_batched_s},
         "checks": {"max_abs_diff_spectral_radius": rho_diff, "max_spectral_radius": float(rho_batched.max()),
                    "ok": eig_ok}, "env": env},
        {**common, "case": "steady_state", "n_cl": n_cl, "rhs_columns": rhs.shape[-1],
         "us_per_corner": {"batched": solve_batched_s * us, "loop": solve_loop_s * us},
         "ratios": {"batched_over_loop": solve_loop_s / solve_batched_s},
         "checks": {"max_abs_diff_batched_vs_loop": solve_diff, "ok": solve_ok}, "env": env},
    ]
    for case in cases:
        print(json.dumps(case))
    return 0 if (a_cl_ok and eig_ok and solve_ok) else 1


if __name__ == "__main__":
    raise SystemExit(main())
