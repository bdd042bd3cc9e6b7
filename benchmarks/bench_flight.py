"""Speed of the nonlinear 6-DOF flight (at least 50x real time on one core; the closed loop at most 2x JSBSim,
flown on the attitude filter at most 3x).

The whole default plan (stand, take-off, the waypoint legs with their doublets, approach, landing,
roll-out and final stand), flown in calm air and in the wind case of ``uavtrack fly`` (W: 6 m/s from
277 deg). Per case, in one process on one core, side by side:

- ``closed_loop``: :func:`~uavtrack.sim.fixed_wing.flight.fly` as ``uavtrack fly`` runs it (JSBSim and
  the actuators at 200 Hz, the autopilot at 25 Hz, the state recorded at 200 Hz), timed from the start
  of its loop (after the trim and the reset onto the runway) to the finished :class:`FlightRecord`;
  ``realtime_factor_reported_by_fly`` is the first flight's own figure (its loop alone, as ``uavtrack
  fly`` prints it; the paired runs' own figures count the replay's time inside their loop);
- ``jsbsim_alone``: the same flight without the loop: the wrapper's ``step()`` (actuators and JSBSim)
  for the same number of steps on a second aircraft, the closed loop's commands replayed at its
  control samples. JSBSim is deterministic, so the replay flies the very same trajectory
  (``replay_matches_flight``);
- ``jsbsim_with_readout``: that replay with the raw state read every step (``sample()``, what the
  loop reads), and ``jsbsim_with_state``: with the full :class:`AircraftState` built every step;
- ``fdm_run_only``: ``FGFDMExec.run()`` alone for the same number of steps (no actuators, no commands):
  the floor of any Python loop around JSBSim.

- ``estimate_loop``: the same plan flown with ``feedback = "estimate"`` (``uavtrack fly --feedback
  estimate``): the in-flight sensors, the sample aligner and the attitude filter (numba backend, compiled
  before the timing) stepped at every sensor sample, the roll channel on the filter's output; it flies its
  own trajectory, so its paired "JSBSim alone" replays *its* commands (``estimate_loop_over_jsbsim_alone``,
  target at most 3x).

The headline ``closed_loop_over_jsbsim_alone`` is the closed loop's cost relative to stepping JSBSim
alone over the same flight, measured *paired*: the closed loop and its replay run interleaved, the
replay stepping the same simulated second as soon as the closed loop has flown it (from the flight's
once-a-second progress call), each timed on its own. Both see the machine in the same state, so a
shared machine's slow spells (which change a run's speed by 2x here) cancel out of the ratio; the
median over the repeats is reported, with each repeat's ratio. A first, untimed flight gives the
commands to replay. The other variants run on their own after it, ``--repeats`` times interleaved,
and the fastest run counts (load only slows a run down). Wall time gives the real-time factors; the
same figures in CPU time of the benchmark's thread (``*_cpu``, ``cpu_realtime_factor``) are less
disturbed by other processes.

    python benchmarks/bench_flight.py [--quick] [--repeats N]

``--quick`` (what ``make bench`` runs) times every variant once; the default three times.
One JSON line on stdout.
"""

from __future__ import annotations

import os

# one core (docs/theory/nonlinear-flight.md, checks): BLAS pinned to 1 thread before NumPy loads OpenBLAS, as in the
# other benchmarks (idle OpenBLAS threads spin on the second core of a small machine)
os.environ.update(dict.fromkeys(("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), "1"))

import argparse
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from support import environment, log
from uavtrack.estimation.attitude.runner import Backend
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.flight import JSBSimAircraft
from uavtrack.models.flight.wind import THESIS_WIND_FROM_DEG, THESIS_WIND_SPEED_MPS, steady_wind_ned
from uavtrack.models.ultrastick import SAMPLE_TIME
from uavtrack.sim.fixed_wing.flight import fly
from uavtrack.sim.fixed_wing.onboard import OnboardEstimator
from uavtrack.sim.fixed_wing.plan import FlightPlan, default_plan
from uavtrack.sim.fixed_wing.record import FlightRecord

CASES = {
    "calm": np.zeros(3),
    "wind": steady_wind_ned(THESIS_WIND_SPEED_MPS, THESIS_WIND_FROM_DEG),
}
"""The NW and W wind settings of ``uavtrack fly`` (the thesis' HIL cases, Tables 4.3-4.5)."""
TARGET_REALTIME_FACTOR = 50.0
TARGET_COST_RATIO = 2.0
TARGET_ESTIMATE_COST_RATIO = 3.0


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
    """Wall and CPU time of the replayed flight; ``readout`` is ``"sample"``, ``"state"`` or ``"run"``."""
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
    if readout == "sample":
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


VARIANTS = ("closed_loop", "jsbsim_alone", "jsbsim_with_readout", "jsbsim_with_state", "fdm_run_only",
            "estimate_loop", "estimate_jsbsim_alone")
_READOUT = {"jsbsim_with_readout": "sample", "jsbsim_with_state": "state", "fdm_run_only": "run"}
"""The variants timed on their own (the first two are timed paired, :func:`time_paired`)."""


@dataclass(frozen=True)
class Paired:
    """One paired run: the closed loop and JSBSim alone, interleaved second by second."""

    closed_loop: tuple[float, float]
    """Wall and CPU seconds of the closed loop (its loop, without the replay's time spent inside it)."""
    jsbsim_alone: tuple[float, float]
    """Wall and CPU seconds of the replay."""
    record: FlightRecord
    replay_matches_flight: bool


Onboard = Callable[[float], OnboardEstimator]
"""Makes the flight's on-board estimator for the integration step (``feedback = "estimate"``)."""


def onboard_factory(wind: np.ndarray, backend: Backend) -> Onboard:
    """The on-board filter of ``uavtrack fly --feedback estimate`` (case N/NB, seed 0) on ``backend``."""
    windy = bool(np.any(wind))
    return lambda dt: OnboardEstimator(dt, noise=True, bias=False, wind=windy, seed=0, backend=backend)


def time_paired(wind: np.ndarray, plan: FlightPlan, controller: Any, replay: Replay,
                onboard: Onboard | None = None) -> Paired:
    """Fly ``plan`` with the replay of its commands interleaved (module docstring).

    At each of the flight's progress calls (about once per simulated second, the first when its loop
    starts) the replay aircraft steps up to the closed loop's time; what the replay takes is timed and
    taken out of the closed loop's time. The replay's last steps (after the flight's last call) are
    timed after it.
    """
    replayed = JSBSimAircraft(wind_ned=wind)
    replayed.reset_on_runway(replay.heading_rad)
    command, step, commands, decimation = replayed.command, replayed.step, replay.commands, replay.decimation
    done = [0]
    alone = [0.0, 0.0]
    marks: list[tuple[float, float]] = []

    def advance(upto: int) -> None:
        start = _clocks()
        for k in range(done[0], upto):
            if k % decimation == 0:
                command(*commands[k // decimation])
            step()
        done[0] = max(done[0], upto)
        wall, cpu = _since(start)
        alone[0] += wall
        alone[1] += cpu

    def progress(t: float, total: float) -> None:
        if not marks:
            marks.append(_clocks())
        advance(min(int(round(t / replay.dt)), replay.steps))

    aircraft = JSBSimAircraft(wind_ned=wind)
    flown = fly(aircraft, plan, controller, progress=progress,
                onboard=None if onboard is None else onboard(aircraft.dt))
    wall, cpu = _since(marks[0])
    inside = (alone[0], alone[1])
    advance(replay.steps)
    matches = bool(np.array_equal(replayed.state().pos_ned, flown.pos_ned[-1]) and flown.t.size - 1 == replay.steps)
    return Paired((wall - inside[0], cpu - inside[1]), (alone[0], alone[1]), flown, matches)


def _median(values: list[float]) -> float:
    ordered = sorted(values)
    middle = len(ordered) // 2
    return ordered[middle] if len(ordered) % 2 else 0.5 * (ordered[middle - 1] + ordered[middle])


def run_case(name: str, wind: np.ndarray, repeats: int, plan: FlightPlan | None = None,
             backend: Backend = "numba") -> dict[str, Any]:
    """Every variant of one wind case, ``repeats`` times interleaved (module docstring).

    ``plan`` defaults to the whole default plan (the benchmark); a test passes a short one. ``backend`` is the
    on-board filter's (numba, compiled by the untimed first flight on the estimate).
    """
    plan_name = "the whole default plan" if plan is None else "the given plan"
    plan = default_plan() if plan is None else plan
    controller = CONFIGS["lq-tracker"]().controller()
    log(f"{name}: first flight of {plan_name} (untimed: the commands to replay)")
    first_aircraft = JSBSimAircraft(wind_ned=wind)
    record = fly(first_aircraft, plan, controller)
    replay = replay_of(record, plan, first_aircraft.dt)
    estimate_plan = replace(plan, feedback="estimate")
    onboard = onboard_factory(wind, backend)
    log(f"{name}: first flight on the estimate (untimed: its commands to replay; the filter compiles)")
    estimate_aircraft = JSBSimAircraft(wind_ned=wind)
    estimate_record = fly(estimate_aircraft, estimate_plan, controller, onboard=onboard(estimate_aircraft.dt))
    estimate_replay = replay_of(estimate_record, estimate_plan, estimate_aircraft.dt)
    estimate_ratios: list[float] = []
    wall: dict[str, list[float]] = {key: [] for key in VARIANTS}
    cpu: dict[str, list[float]] = {key: [] for key in VARIANTS}
    paired_ratios: list[float] = []
    paired_ratios_cpu: list[float] = []
    matches = True
    for repeat in range(repeats):
        log(f"{name}: closed loop and JSBSim alone, paired (repeat {repeat + 1}/{repeats})")
        paired = time_paired(wind, plan, controller, replay)
        for variant, (seconds, cpu_seconds) in (("closed_loop", paired.closed_loop),
                                                ("jsbsim_alone", paired.jsbsim_alone)):
            wall[variant].append(seconds)
            cpu[variant].append(cpu_seconds)
        paired_ratios.append(paired.closed_loop[0] / paired.jsbsim_alone[0])
        paired_ratios_cpu.append(paired.closed_loop[1] / paired.jsbsim_alone[1])
        matches = (matches and paired.replay_matches_flight
                   and bool(np.array_equal(paired.record.pos_ned, record.pos_ned)))
        log(f"{name}: on the estimate and JSBSim alone, paired (repeat {repeat + 1}/{repeats})")
        paired = time_paired(wind, estimate_plan, controller, estimate_replay, onboard)
        for variant, (seconds, cpu_seconds) in (("estimate_loop", paired.closed_loop),
                                                ("estimate_jsbsim_alone", paired.jsbsim_alone)):
            wall[variant].append(seconds)
            cpu[variant].append(cpu_seconds)
        estimate_ratios.append(paired.closed_loop[0] / paired.jsbsim_alone[0])
        matches = (matches and paired.replay_matches_flight
                   and bool(np.array_equal(paired.record.pos_ned, estimate_record.pos_ned)))
        log(f"{name}: JSBSim with the read-out, with the state, and FDM run() alone over the same {replay.steps} steps")
        for variant, readout in _READOUT.items():
            elapsed, replayed = time_replay(wind, replay, readout)
            wall[variant].append(elapsed[0])
            cpu[variant].append(elapsed[1])
            if readout != "run":
                matches = matches and bool(np.array_equal(replayed.state().pos_ned, record.pos_ned[-1]))
    simulated = float(replay.steps) * float(replay.dt)
    simulated_on_estimate = float(estimate_replay.steps) * float(estimate_replay.dt)
    best_wall = {key: min(values) for key, values in wall.items()}
    best_cpu = {key: min(values) for key, values in cpu.items()}

    def flown(key: str) -> float:
        return simulated_on_estimate if key.startswith("estimate_") else simulated

    summary = record.summary
    out: dict[str, Any] = {
        "simulated_s": round(simulated, 2),
        "steps": replay.steps,
        "status": summary.status,
        "completed": summary.completed,
    }
    out.update({f"realtime_factor_{key}": round(flown(key) / best_wall[key], 1) for key in VARIANTS})
    out["realtime_factor_reported_by_fly"] = round(summary.realtime_factor, 1)
    out["closed_loop_over_jsbsim_alone"] = round(_median(paired_ratios), 2)
    out["closed_loop_over_jsbsim_alone_cpu"] = round(_median(paired_ratios_cpu), 2)
    out["closed_loop_over_jsbsim_alone_each_repeat"] = [round(ratio, 3) for ratio in paired_ratios]
    out["closed_loop_over_fdm_run_only"] = round(best_wall["closed_loop"] / best_wall["fdm_run_only"], 2)
    out["cpu_realtime_factor"] = {key: round(flown(key) / best_cpu[key], 1) for key in VARIANTS}
    out["estimate_simulated_s"] = round(simulated_on_estimate, 2)
    out["estimate_completed"] = estimate_record.summary.completed
    out["estimate_loop_over_jsbsim_alone"] = round(_median(estimate_ratios), 2)
    out["estimate_loop_over_jsbsim_alone_each_repeat"] = [round(ratio, 3) for ratio in estimate_ratios]
    out["estimate_loop_over_closed_loop"] = round(best_wall["estimate_loop"] / best_wall["closed_loop"]
                                                  * simulated / simulated_on_estimate, 2)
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
        "estimate_loop_over_jsbsim_alone_worst": max(case["estimate_loop_over_jsbsim_alone"]
                                                     for case in cases.values()),
        "target_realtime_factor": TARGET_REALTIME_FACTOR,
        "target_cost_ratio": TARGET_COST_RATIO,
        "target_estimate_cost_ratio": TARGET_ESTIMATE_COST_RATIO,
        "environment": environment(load),
    }))


if __name__ == "__main__":
    main()
