"""Speed of the nonlinear 6-DOF flight (flight-simulation spec "Checks": at least 50x real time on one core).

The whole default plan (stand, take-off, the waypoint legs with their doublets, approach, landing,
roll-out and final stand), flown in calm air and in the wind case of ``uavtrack fly`` (W: 6 m/s from
277 deg). Per case, in one process on one core, side by side:

- ``closed_loop``: :func:`~uavtrack.sim.fixed_wing.flight.fly` as ``uavtrack fly`` runs it (JSBSim and
  the actuators at 200 Hz, the autopilot at 25 Hz, the state recorded at 200 Hz), timed from the start
  of its loop (after the trim and the reset onto the runway) to the finished :class:`FlightRecord`;
  ``realtime_factor_reported_by_fly`` is the flight's own figure (its loop alone, as ``uavtrack fly``
  prints it);
- ``jsbsim_alone``: the same flight without the loop: the wrapper's ``step()`` (actuators and JSBSim)
  for the same number of steps, the closed loop's commands replayed at its control samples. JSBSim
  is deterministic, so the replay flies the very same trajectory (``replay_matches_flight``);
- ``jsbsim_with_readout``: that replay with the raw state read every step (``sample()``, what the
  loop reads), and ``jsbsim_with_state``: with the full :class:`AircraftState` built every step;
- ``fdm_run_only``: ``FGFDMExec.run()`` alone for the same number of steps (no actuators, no commands):
  the floor of any Python loop around JSBSim.

The headline is ``closed_loop_over_jsbsim_alone``, the closed loop's cost relative to stepping JSBSim
alone over the same flight. Each variant is timed ``--repeats`` times, interleaved, and the fastest
run counts (the machine's other load only slows a run down). Wall time gives the real-time factors;
the same ratios in CPU time of the benchmark's thread (``*_cpu``, ``cpu_realtime_factor``) are
less disturbed by other processes on a shared machine.

    python benchmarks/bench_flight.py [--quick] [--repeats N]

``--quick`` (what ``make bench`` runs) times every variant once; the default three times.
One JSON line on stdout.
"""

from __future__ import annotations

import os

# one core (flight-simulation spec "Checks"): BLAS pinned to 1 thread before NumPy loads OpenBLAS, as in the
# other benchmarks (idle OpenBLAS threads spin on the second core of a small machine)
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import json
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from support import environment, log
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.flight import JSBSimAircraft
from uavtrack.models.flight.wind import THESIS_WIND_FROM_DEG, THESIS_WIND_SPEED_MPS, steady_wind_ned
from uavtrack.models.ultrastick import SAMPLE_TIME
from uavtrack.sim.fixed_wing.flight import fly
from uavtrack.sim.fixed_wing.plan import FlightPlan, default_plan
from uavtrack.sim.fixed_wing.record import FlightRecord

CASES = {
    "calm": np.zeros(3),
    "wind": steady_wind_ned(THESIS_WIND_SPEED_MPS, THESIS_WIND_FROM_DEG),
}
"""The NW and W wind settings of ``uavtrack fly`` (the thesis' HIL cases, Tables 4.3-4.5)."""
TARGET_REALTIME_FACTOR = 50.0
TARGET_COST_RATIO = 2.0


@dataclass(frozen=True)
class Replay:
    """What the open-loop replay of a flight needs: the steps, the control samples and their commands."""

    heading_rad: float
    steps: int
    dt: float
    decimation: int
    commands: list[list[float]]


def replay_of(record: FlightRecord, plan: FlightPlan, dt: float) -> Replay:
    """The closed loop's commands at its control samples (held over the next steps)."""
    decimation = int(round(SAMPLE_TIME / dt))
    steps = int(record.t.size) - 1
    return Replay(heading_rad=plan.runway_heading_deg * math.pi / 180.0, steps=steps, dt=dt, decimation=decimation,
                  commands=record.commands[::decimation].tolist())


def _clocks() -> tuple[float, float]:
    return time.perf_counter(), time.thread_time()


def _since(start: tuple[float, float]) -> tuple[float, float]:
    """Wall and CPU (this thread's) seconds since ``start``."""
    wall, cpu = _clocks()
    return wall - start[0], cpu - start[1]


def time_replay(wind: np.ndarray, replay: Replay, readout: str) -> tuple[tuple[float, float], JSBSimAircraft]:
    """Wall and CPU time of the replayed flight; ``readout`` is ``"none"``, ``"sample"``, ``"state"`` or ``"run"``."""
    aircraft = JSBSimAircraft(wind_ned=wind)
    aircraft.reset_on_runway(replay.heading_rad)
    steps, decimation, commands = replay.steps, replay.decimation, replay.commands
    command, step, sample, state = aircraft.command, aircraft.step, aircraft.sample, aircraft.state
    if readout == "run":
        run = aircraft.fdm.run
        start = _clocks()
        for _ in range(steps):
            run()
        return _since(start), aircraft
    start = _clocks()
    if readout == "none":
        for k in range(steps):
            if k % decimation == 0:
                command(*commands[k // decimation])
            step()
    elif readout == "sample":
        for k in range(steps):
            if k % decimation == 0:
                command(*commands[k // decimation])
            step()
            sample()
    else:
        for k in range(steps):
            if k % decimation == 0:
                command(*commands[k // decimation])
            step()
            state()
    return _since(start), aircraft


VARIANTS = ("closed_loop", "jsbsim_alone", "jsbsim_with_readout", "jsbsim_with_state", "fdm_run_only")
_READOUT = {"jsbsim_alone": "none", "jsbsim_with_readout": "sample", "jsbsim_with_state": "state",
            "fdm_run_only": "run"}


def run_case(name: str, wind: np.ndarray, repeats: int, plan: FlightPlan | None = None) -> dict[str, Any]:
    """Every variant of one wind case, ``repeats`` times interleaved; the fastest run of each counts.

    ``plan`` defaults to the whole default plan (the benchmark); a test passes a short one.
    """
    plan_name = "the whole default plan" if plan is None else "the given plan"
    plan = default_plan() if plan is None else plan
    controller = CONFIGS["lq-tracker"]().controller()
    wall: dict[str, list[float]] = {key: [] for key in VARIANTS}
    cpu: dict[str, list[float]] = {key: [] for key in VARIANTS}
    record: FlightRecord | None = None
    replay: Replay | None = None
    reported: list[float] = []
    matches = True
    for repeat in range(repeats):
        log(f"{name}: closed loop, {plan_name} (repeat {repeat + 1}/{repeats})")
        aircraft = JSBSimAircraft(wind_ned=wind)
        marks: list[tuple[float, float]] = []

        def progress(t: float, total: float, marks: list[tuple[float, float]] = marks) -> None:
            if not marks:  # the first call comes at t = 0, when the loop starts (after the trim and the reset)
                marks.append(_clocks())

        flown = fly(aircraft, plan, controller, progress=progress)
        elapsed = _since(marks[0])
        wall["closed_loop"].append(elapsed[0])
        cpu["closed_loop"].append(elapsed[1])
        reported.append(flown.summary.realtime_factor)
        if record is None:
            record = flown
            replay = replay_of(record, plan, aircraft.dt)
        else:
            matches = matches and bool(np.array_equal(flown.pos_ned, record.pos_ned))
        assert replay is not None
        log(f"{name}: JSBSim alone over the same {replay.steps} steps (commands replayed), with and without read-out")
        for variant, readout in _READOUT.items():
            elapsed, replayed = time_replay(wind, replay, readout)
            wall[variant].append(elapsed[0])
            cpu[variant].append(elapsed[1])
            if readout != "run":
                matches = matches and bool(np.array_equal(replayed.state().pos_ned, record.pos_ned[-1]))
    assert record is not None and replay is not None
    simulated = float(replay.steps) * float(replay.dt)
    best_wall = {key: min(values) for key, values in wall.items()}
    best_cpu = {key: min(values) for key, values in cpu.items()}
    summary = record.summary
    out: dict[str, Any] = {
        "simulated_s": round(simulated, 2),
        "steps": replay.steps,
        "status": summary.status,
        "completed": summary.completed,
    }
    out.update({f"realtime_factor_{key}": round(simulated / best_wall[key], 1) for key in VARIANTS})
    out["realtime_factor_reported_by_fly"] = round(max(reported), 1)
    out["closed_loop_over_jsbsim_alone"] = round(best_wall["closed_loop"] / best_wall["jsbsim_alone"], 2)
    out["closed_loop_over_jsbsim_alone_cpu"] = round(best_cpu["closed_loop"] / best_cpu["jsbsim_alone"], 2)
    out["closed_loop_over_fdm_run_only"] = round(best_wall["closed_loop"] / best_wall["fdm_run_only"], 2)
    out["cpu_realtime_factor"] = {key: round(simulated / best_cpu[key], 1) for key in VARIANTS}
    out["replay_matches_flight"] = matches
    out["wall_s"] = {key: [round(value, 6) for value in values] for key, values in wall.items()}
    out["cpu_s"] = {key: [round(value, 6) for value in values] for key, values in cpu.items()}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="time every variant once (the whole plan still)")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per variant (default 3, --quick 1)")
    args = parser.parse_args()
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)
    if repeats < 1:
        parser.error(f"--repeats must be a whole number >= 1; got {repeats}")
    load = os.getloadavg()[0]
    cases = {name: run_case(name, wind, repeats) for name, wind in CASES.items()}
    print(json.dumps({
        "benchmark": "flight",
        "plan": "default",
        "repeats": repeats,
        "cases": cases,
        "closed_loop_over_jsbsim_alone_worst": max(case["closed_loop_over_jsbsim_alone"] for case in cases.values()),
        "closed_loop_over_jsbsim_alone_cpu_worst": max(case["closed_loop_over_jsbsim_alone_cpu"]
                                                       for case in cases.values()),
        "target_realtime_factor": TARGET_REALTIME_FACTOR,
        "target_cost_ratio": TARGET_COST_RATIO,
        "environment": environment(load),
    }))


if __name__ == "__main__":
    main()
