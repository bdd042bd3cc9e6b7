"""Per-step time of the exported C controllers against the Python ``step`` (docs/theory/c-export.md).

For each of the nine controllers (their nominal designs) and precision: the C step timed inside a C loop
(``clock_gettime`` around ``STEPS`` calls on fixed inputs, the best of 5 runs), the Python ``step`` on one
system (best of 3 runs of ``STEPS // 10`` calls), their ratio ``python_over_c`` (> 1: C is faster), and the
object's ``text`` and ``data`` sizes from ``size``. One JSON line on stdout (a list of cases), logs on stderr; no timing
assertions.

    python benchmarks/bench_export.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from support import environment, log
from uavtrack.experiments.config import CONFIGS
from uavtrack.experiments.export import export_controller, find_compiler
from uavtrack.experiments.export.compiled import STRICT_FLAGS

CONTROLLERS = tuple(CONFIGS)
"""Every controller: the linear forms and the piecewise-linear ones (integral FF, PID, LQ servo)."""

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{P}.h"
int main(void) {{
    {P}_memory memory;
    {P}_real y[3] = {{0.01, -0.02, 0.05}}, r[2] = {{0.1, 0.0}}, u[2];
    double best = 1e30, sink = 0.0;
    int run, k;
    for (run = 0; run < 5; ++run) {{
        struct timespec a, b;
        {P}_init(&memory, y, r);
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < {steps}; ++k) {{ {P}_step(&memory, y, r, r, u); y[0] = ({P}_real)(0.5 * u[0]); }}
        clock_gettime(CLOCK_MONOTONIC, &b);
        sink += u[0];
        {{ double t = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec); if (t < best) best = t; }}
    }}
    printf("%.17g %g\n", best / {steps}, sink);
    return 0;
}}
"""


def _python_step_s(name: str, steps: int) -> float:
    controller = CONFIGS[name]().controller()
    y, r = np.array([[0.01, -0.02, 0.05]]), np.array([0.1, 0.0])
    best = np.inf
    for _ in range(3):
        memory = controller.initial_memory((1,))
        start = time.perf_counter()
        for _ in range(steps):
            _, memory = controller.step(memory, y, r, r)
        best = min(best, (time.perf_counter() - start) / steps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps")
    args = parser.parse_args()
    steps = 20000 if args.quick else 200000
    compiler = find_compiler()
    if compiler is None:
        raise SystemExit("no C compiler found")
    env = environment()
    cases: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as scratch:
        for name in CONTROLLERS:
            python_s = _python_step_s(name, steps // 10)
            for precision in ("double", "float"):
                folder = Path(scratch) / f"{name}-{precision}"
                prefix = name.replace("-", "_")
                export_controller(name, None, precision=precision, prefix=prefix, out=folder)
                (folder / "timer.c").write_text(TIMER.format(P=prefix, steps=steps))
                obj, exe = folder / f"{prefix}.o", folder / "timer"
                subprocess.run([compiler, *STRICT_FLAGS, "-c", str(folder / f"{prefix}.c"), "-o", str(obj)],
                               check=True)
                subprocess.run([compiler, "-std=c99", "-O2", str(folder / "timer.c"), str(obj), "-o", str(exe)],
                               check=True)
                c_s = float(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()[0])
                sizes = subprocess.run(["size", str(obj)], capture_output=True, text=True, check=True).stdout
                text, data = (int(v) for v in sizes.splitlines()[1].split()[:2])
                log(f"{name} {precision}: C {1e9 * c_s:.0f} ns, Python {1e6 * python_s:.1f} us")
                cases.append({"controller": name, "precision": precision, "c_step_ns": round(1e9 * c_s, 1),
                              "python_step_us": round(1e6 * python_s, 2), "python_over_c": round(python_s / c_s, 1),
                              "text_bytes": text, "data_bytes": data})
    slowest = max(case["c_step_ns"] for case in cases if case["precision"] == "double")
    print(json.dumps({"benchmark": "export", "quick": args.quick, "steps": steps, "cases": cases,
                      "slowest_double_c_step_ns": slowest, "target_c_step_ns": 1000.0,
                      "min_python_over_c": min(case["python_over_c"] for case in cases), "environment": env}))


if __name__ == "__main__":
    main()
