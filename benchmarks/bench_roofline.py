"""The batched engine's rate against the machine's DGEMM, DRAM-copy and L2-copy limits
(docs/theory/robustness-campaign.md: measured numbers and physical limit, benchmarks).

Cases: ``dgemm`` (one BLAS thread, 3000³; quick 1500³), ``copy_large`` (``np.copyto`` of 320 MB, also
with ``--quick``: on a 2-core AVX-512 VM a 160 MB copy ran at 14 GB/s against 24 GB/s for 320 and 640 MB, a
memcpy-strategy threshold rather than DRAM; GB/s counts read + write), ``copy_l2`` (800 kB, many repetitions)
and ``engine``: the batched saturating engine (``simulate_corners`` with the controller's linear form) on the
first 1024 stable LQ corners at the 35 % level (best of 3 runs; quick: 1 run, which includes the cold start),
with the byte and flop model of one corner-step computed from the actual array sizes and the engine's rate as
a fraction of the DRAM, L2 and compute bounds. One JSON line per case on stdout, logs on stderr; the ratios are
the headline. The exit status is non-zero when a check fails (a wrong DGEMM or copy result, or a diverged or
non-finite engine run); there are no timing assertions.

    python benchmarks/bench_roofline.py [--quick]
"""

from __future__ import annotations

import os

# one BLAS thread for the DGEMM figure (as in the reference setup): must be set before numpy is imported
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                                 "VECLIB_MAXIMUM_THREADS"), "1"))

import argparse
import json
import time

import numpy as np

from support import environment, log
from uavtrack.analysis.robustness.corners import corner_values
from uavtrack.analysis.robustness.parameters import LQ_PARAMETERS
from uavtrack.experiments.config import CONFIGS
from uavtrack.sim.linear.batch import PlantBatch
from uavtrack.sim.linear.scenario import roll_doublet
from uavtrack.sim.robust import kernel as robust_kernel
from uavtrack.sim.robust.corner_plants import corner_plants
from uavtrack.sim.robust.engine import simulate_corners, spectral_radii
from uavtrack.sim.robust.linear_form import LinearForm, closed_loop_from_form, linear_form

LEVEL = 35.0
CORNERS = 1024
FLOAT = 8  # bytes per float64











def _stable_corners(count: int, form: LinearForm) -> PlantBatch:
    """The first ``count`` stable corners of the LQ campaign's 35 % level, in corner-id order."""
    values = corner_values(LQ_PARAMETERS, LEVEL, np.arange(min(4096, 2 * count + 64)))
    plants = corner_plants({p.name: values[:, j] for j, p in enumerate(LQ_PARAMETERS)})
    rho, _ = spectral_radii(closed_loop_from_form(plants.A, plants.B, plants.C, form)[0])
    keep = np.flatnonzero(rho < 1 - 1e-9)[:count]
    return PlantBatch(A=plants.A[keep], B=plants.B[keep], G=plants.G[keep], C=plants.C[keep], dt=plants.dt,
                      input_delay=0, input_limits=plants.input_limits, name="corners")


def _best(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def _dgemm(n: int, repeats: int) -> dict[str, object]:
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((n, n)), rng.standard_normal((n, n))
    c = np.empty((n, n))
    np.matmul(a, b, out=c)  # warm-up
    seconds = _best(lambda: np.matmul(a, b, out=c), repeats)
    probe = rng.integers(0, n, size=(8, 2))
    error = max(abs(float(c[i, j] - a[i] @ b[:, j])) for i, j in probe)
    ok = bool(error <= 1e-9 * n)
    return {"n": n, "gflop_per_s": 2.0 * n**3 / seconds / 1e9, "best_s": seconds, "repeats": repeats,
            "checks": {"max_abs_diff_vs_dot": error, "ok": ok}}


def _copy(nbytes: int, inner: int, repeats: int) -> dict[str, object]:
    src = np.arange(nbytes // FLOAT, dtype=np.float64)
    dst = np.zeros_like(src)  # touched: no page faults in the timed copies

    def run() -> None:
        for _ in range(inner):
            np.copyto(dst, src)

    run()
    seconds = _best(run, repeats)
    ok = bool(np.array_equal(dst, src))
    return {"bytes": int(src.nbytes), "inner_repetitions": inner, "repeats": repeats,
            "gb_per_s": 2.0 * src.nbytes * inner / seconds / 1e9, "best_s": seconds,
            "checks": {"copy_equal": ok, "ok": ok}}


def _byte_model(n_x: int, m: int, p: int, n_c: int) -> dict[str, object]:
    """Bytes moved by one corner-step if the per-corner arrays come from memory every step (the byte model of
    docs/theory/robustness-campaign.md)."""
    components = {
        "step_matrix": FLOAT * n_x * (n_x + m),  # M = [A | B], read
        "measurement_row": FLOAT * n_x,  # last row of C (φ̂), read
        "plant_state": 2 * FLOAT * n_x,  # x, read + written
        "controller_memory": 2 * FLOAT * n_c,  # x_c, read + written
    }
    return {"formula": "8*[n_x*(n_x+m) + n_x + 2*n_x + 2*n_c]", "n_x": n_x, "m": m, "p": p, "n_c": n_c,
            "components_bytes": components, "bytes_per_corner_step": sum(components.values())}


def _flop_model(n_x: int, m: int, p: int, n_c: int) -> dict[str, object]:
    """Multiply-adds of one corner-step counted as 2 flop each (shared reference terms excluded)."""
    components = {
        "step_matvec": 2 * n_x * (n_x + m),  # x+ = M [x; u]
        "measurement_row": 2 * n_x,  # φ̂ = c·x
        "controller_command": 2 * m * (n_c + p) + m,  # u = [C D_y][x_c; y] + D ρ
        "controller_update": 2 * n_c * (n_c + p + m) + n_c,  # x_c+ = [A B_y B_u][x_c; y; u] + B ρ
    }
    return {"formula": "2*n_x*(n_x+m) + 2*n_x + 2*m*(n_c+p) + m + 2*n_c*(n_c+p+m) + n_c",
            "components_flop": components, "flop_per_corner_step": sum(components.values())}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="DGEMM 1500³, fewer copy repetitions, one engine run")
    args = parser.parse_args()
    quick = args.quick
    env = environment()
    ok = True

    n = 1500 if quick else 3000
    log(f"dgemm {n}^3 (1 thread)")
    dgemm = _dgemm(n, repeats=2 if quick else 3)
    large_bytes = 320 * 10**6  # not smaller with --quick: see the module docstring
    log(f"copy {large_bytes / 1e6:.0f} MB")
    copy_large = _copy(large_bytes, inner=1, repeats=3 if quick else 5)
    log("copy 800 kB (L2)")
    copy_l2 = _copy(800 * 10**3, inner=500 if quick else 2000, repeats=3 if quick else 5)

    controller = CONFIGS["lq-tracker"]().controller()
    scenario = roll_doublet()
    form = linear_form(controller, n_measured=3)
    if form is None:
        raise RuntimeError("the lq-tracker controller has no linear form")
    log(f"{CORNERS} stable corners at {LEVEL:g} %")
    plants = _stable_corners(CORNERS, form)
    N, K = plants.A.shape[0], scenario.steps
    runs = 1 if quick else 3
    kernels = ["numpy", "compiled"] if robust_kernel.AVAILABLE else ["numpy"]
    if robust_kernel.AVAILABLE:
        simulate_corners(plants, controller, scenario, form=form, compiled=True)  # compile or load the cache
    rates: dict[str, tuple[float, float]] = {}
    engine_ok = True
    for kernel in kernels:
        log(f"engine ({kernel}): {N} corners x {K} steps, {runs} run(s)")
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            result = simulate_corners(plants, controller, scenario, form=form, compiled=kernel == "compiled")
            times.append(time.perf_counter() - start)
        rates[kernel] = (N * K / min(times), min(times))
        engine_ok &= bool(not result.diverged.any() and np.all(np.isfinite(result.norms)))

    n_x, m, p, n_c = plants.A.shape[-1], plants.B.shape[-1], plants.C.shape[1], form.A.shape[0]
    bytes_model = _byte_model(n_x, m, p, n_c)
    flop_model = _flop_model(n_x, m, p, n_c)
    step_bytes = bytes_model["bytes_per_corner_step"]
    step_flop = flop_model["flop_per_corner_step"]
    dram_bound = copy_large["gb_per_s"] * 1e9 / step_bytes
    l2_bound = copy_l2["gb_per_s"] * 1e9 / step_bytes
    compute_bound = dgemm["gflop_per_s"] * 1e9 / step_flop
    chunk_bytes = N * FLOAT * (n_x * (n_x + m) + n_x + n_x + n_c)  # resident per-corner arrays of the chunk

    ok &= bool(dgemm["checks"]["ok"]) and bool(copy_large["checks"]["ok"]) and bool(copy_l2["checks"]["ok"])
    ok &= engine_ok
    env["loadavg_end"] = os.getloadavg()[0]
    cases = [
        {"bench": "roofline", "case": "dgemm", "quick": quick, **dgemm, "env": env},
        {"bench": "roofline", "case": "copy_large", "quick": quick, **copy_large, "env": env},
        {"bench": "roofline", "case": "copy_l2", "quick": quick, **copy_l2, "env": env},
    ]
    for kernel, (rate, engine_s) in rates.items():
        cases.append(
            {"bench": "roofline", "case": "engine" if kernel == "numpy" else "engine_compiled", "quick": quick,
             "chunk": N, "steps": K, "runs": runs,
             "corner_steps_per_s": rate, "ns_per_corner_step": 1e9 / rate, "best_s": engine_s,
             "byte_model": {**bytes_model, "chunk_resident_bytes": chunk_bytes}, "flop_model": flop_model,
             "bounds_corner_steps_per_s": {"dram": dram_bound, "l2": l2_bound, "compute": compute_bound},
             "ratios": {"fraction_of_dram_bound": rate / dram_bound, "fraction_of_l2_bound": rate / l2_bound,
                        "fraction_of_compute_bound": rate / compute_bound},
             "checks": {"no_divergence": engine_ok, "ok": engine_ok}, "env": env})
    for case in cases:
        print(json.dumps(case))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
