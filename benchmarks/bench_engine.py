"""The robustness engine against what a user would write instead, on the same corners, in one run.

Corners: the LQ campaign's level 35 %, the first stable ones in corner-id order. Cases
(docs/theory/robustness-campaign.md, benchmarks):
(a) the batched saturating NumPy engine (``simulate_corners`` with the controller's linear form), (b) a loop
of single-plant runs of the package's simulator (``uavtrack.sim.simulate``, the per-corner oracle), (c) a
loop of python-control ``forced_response`` on each corner's linear closed loop, (d) the same linear loops
batched with ``einsum``, and (e) the fused compiled kernel of the ``[fast]`` extra, as campaigns run it
when numba is installed. One JSON line per case on stdout; the ratios are the headline; the exit status is
non-zero when a check fails.

    python benchmarks/bench_engine.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from support import environment
from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.linear import LinearSystem
from uavtrack.models.plant import SampledPlant
from uavtrack.models.ultrastick import INPUT_LIMITS
from uavtrack.sim.linear.batch import PlantBatch
from uavtrack.sim.linear.engine import simulate
from uavtrack.sim.linear.scenario import roll_doublet
from uavtrack.sim.robust import kernel as robust_kernel
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import closed_loop_matrices, reference_matrices, simulate_corners, spectral_radii
from uavtrack.sim.robust.linear_form import linear_form

LEVEL = 35.0


def _stable_corners(count: int, controller) -> PlantBatch:
    values = corner_values(LQ_PARAMETERS, LEVEL, np.arange(min(4096, 2 * count + 64)))
    plants = corner_plants({p.name: values[:, j] for j, p in enumerate(LQ_PARAMETERS)})
    rho, _ = spectral_radii(closed_loop_matrices(plants, controller)[0])
    keep = np.flatnonzero(rho < 1 - 1e-9)[:count]
    return PlantBatch(A=plants.A[keep], B=plants.B[keep], G=plants.G[keep], C=plants.C[keep], dt=plants.dt,
                      input_delay=0, input_limits=plants.input_limits, name="corners")


def _member(plants: PlantBatch, k: int) -> SampledPlant:
    system = LinearSystem(A=plants.A[k], B=plants.B[k], C=plants.C[k], G=plants.G[k], dt=plants.dt)
    return SampledPlant(system, 0, INPUT_LIMITS, "corner")


def _linear_batched(A_cl, B_now, B_next, reference) -> np.ndarray:
    """``z⁺ = A_cl z + B_now r_k + B_next r_{k+1}`` for all corners; returns φ ``(N, K)``."""
    K = reference.shape[0]
    ahead = np.vstack([reference[1:], reference[-1:]])
    z = np.zeros(A_cl.shape[:2])
    phi = np.empty((A_cl.shape[0], K))
    for k in range(K):
        phi[:, k] = z[:, 2]
        z = (np.einsum("nij,nj->ni", A_cl, z) + np.einsum("nij,j->ni", B_now, reference[k])
             + np.einsum("nij,j->ni", B_next, ahead[k]))
    return phi


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1024 batched corners, 4 looped ones")
    args = parser.parse_args()
    batched_n = 1024
    looped_n = 4 if args.quick else 12
    control_n = 4 if args.quick else 8
    controller = CONFIGS["lq-tracker"]().controller()
    scenario = roll_doublet()
    K = scenario.steps
    plants = _stable_corners(batched_n, controller)
    import control

    env = environment(control=control.__version__)
    ok = True

    form = linear_form(controller, n_measured=3)
    start = time.perf_counter()
    run = simulate_corners(plants, controller, scenario, keep=np.arange(looped_n), form=form)
    batched_s = time.perf_counter() - start
    batched_rate = plants.A.shape[0] * K / batched_s

    compiled_case = None
    if robust_kernel.AVAILABLE:
        simulate_corners(plants, controller, scenario, form=form, compiled=True)  # compile (or load the cache)
        start = time.perf_counter()
        fused = simulate_corners(plants, controller, scenario, form=form, compiled=True)
        fused_s = time.perf_counter() - start
        reference = simulate_corners(plants, controller, scenario, form=form, compiled=False)
        fused_diff = float(np.max(np.abs(fused.norms - reference.norms) / np.maximum(reference.norms, 1e-300)))
        same_settling = bool(np.array_equal(fused.settling, reference.settling))
        ok &= fused_diff <= 1e-11 and same_settling
        compiled_case = {"rate": plants.A.shape[0] * K / fused_s, "wall_s": fused_s, "max_rel_norm_diff": fused_diff,
                         "same_settling": same_settling}

    start = time.perf_counter()
    singles = [simulate(_member(plants, k), controller, scenario) for k in range(looped_n)]
    loop_s = time.perf_counter() - start
    loop_rate = looped_n * K / loop_s
    loop_diff = max(float(np.abs(run.traces["phi"][k] - singles[k].x[:, 2]).max()) for k in range(looped_n))
    ok &= loop_diff <= 1e-12

    A_cl, _ = closed_loop_matrices(plants, controller)
    B_now, B_next = reference_matrices(plants, controller)
    reference = scenario.reference
    ahead = np.vstack([reference[1:], reference[-1:]])
    start = time.perf_counter()
    responses = []
    for k in range(control_n):
        n_cl = A_cl.shape[-1]
        system = control.ss(A_cl[k], np.hstack([B_now[k], B_next[k]]), np.eye(n_cl)[2:3], np.zeros((1, 4)),
                            scenario.dt)
        responses.append(control.forced_response(system, T=scenario.t, U=np.hstack([reference, ahead]).T).y[0])
    control_s = time.perf_counter() - start
    control_rate = control_n * K / control_s
    start = time.perf_counter()
    linear_phi = _linear_batched(A_cl, B_now, B_next, reference)
    linear_s = time.perf_counter() - start
    linear_rate = plants.A.shape[0] * K / linear_s
    control_diff = max(float(np.abs(linear_phi[k] - responses[k]).max()) for k in range(control_n))
    nonlinear_vs_linear = float(np.abs(linear_phi[~run.saturated][:looped_n] - run.traces["phi"][:looped_n][
        ~run.saturated[:looped_n]]).max()) if (~run.saturated[:looped_n]).any() else None
    ok &= control_diff <= 1e-12

    cases = [
        {"bench": "engine", "case": "batched", "quick": args.quick, "chunk": int(plants.A.shape[0]),
         "corner_steps_per_s": batched_rate, "wall_s": batched_s,
         "ratios": {"batched_over_loop": batched_rate / loop_rate},
         "checks": {"max_abs_diff_vs_loop": loop_diff, "ok": loop_diff <= 1e-12}, "env": env},
        {"bench": "engine", "case": "loop", "quick": args.quick, "corners": looped_n, "corner_steps_per_s": loop_rate,
         "wall_s": loop_s, "env": env},
        {"bench": "engine", "case": "python_control", "quick": args.quick, "corners": control_n,
         "corner_steps_per_s": control_rate, "wall_s": control_s, "env": env},
        {"bench": "engine", "case": "batched_linear", "quick": args.quick, "chunk": int(plants.A.shape[0]),
         "corner_steps_per_s": linear_rate, "wall_s": linear_s,
         "ratios": {"batched_linear_over_python_control": linear_rate / control_rate,
                    "batched_over_python_control": batched_rate / control_rate},
         "checks": {"max_abs_diff_vs_python_control": control_diff,
                    "max_abs_diff_linear_vs_engine_unsaturated": nonlinear_vs_linear,
                    "ok": control_diff <= 1e-12}, "env": env},
    ]
    if compiled_case is None:
        cases.append({"bench": "engine", "case": "batched_compiled", "quick": args.quick,
                      "skipped": "numba not installed ([fast] extra)", "env": env})
    else:
        cases.append({
            "bench": "engine", "case": "batched_compiled", "quick": args.quick, "chunk": int(plants.A.shape[0]),
            "corner_steps_per_s": compiled_case["rate"], "wall_s": compiled_case["wall_s"],
            "ratios": {"compiled_over_loop": compiled_case["rate"] / loop_rate,
                       "compiled_over_python_control": compiled_case["rate"] / control_rate,
                       "compiled_over_batched_numpy": compiled_case["rate"] / batched_rate},
            "checks": {"max_rel_norm_diff_vs_numpy": compiled_case["max_rel_norm_diff"],
                       "same_settling_as_numpy": compiled_case["same_settling"],
                       "ok": compiled_case["max_rel_norm_diff"] <= 1e-11 and compiled_case["same_settling"]},
            "env": env})
    for case in cases:
        print(json.dumps(case))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
