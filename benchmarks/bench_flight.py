"""Speed of the nonlinear 6-DOF flight (flight-simulation spec "Checks": at least 50x real time on one core).

Side by side, in one process on one core: JSBSim stepping our aircraft alone (the wrapper's ``step()`` with
fixed commands, what a user scripting JSBSim directly would run), the same with the state read every step,
and the full closed loop of ``uavtrack fly`` (autopilot at 25 Hz, the state recorded at 200 Hz). The
headline is the closed loop's real-time factor and its cost relative to bare JSBSim.

    python benchmarks/bench_flight.py [--quick]

``--quick`` times 60 s of trimmed level flight per variant; the full mode flies the whole default plan.
One JSON line on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from support import environment, log
from uavtrack.experiments.config import CONFIGS
from uavtrack.models.flight import JSBSimAircraft
from uavtrack.sim.fixed_wing.flight import fly
from uavtrack.sim.fixed_wing.level import fly_level
from uavtrack.sim.fixed_wing.plan import default_plan


def _bare(seconds: float, read_state: bool) -> float:
    """Wall time of JSBSim alone over ``seconds`` of trimmed flight (constant trim commands)."""
    aircraft = JSBSimAircraft()
    trim = aircraft.reset_trimmed(airspeed_mps=17.0, altitude_m=100.0)
    aircraft.command(trim.aileron_rad, trim.elevator_rad, trim.rudder_rad, trim.throttle)
    steps = int(round(seconds / aircraft.dt))
    start = time.perf_counter()
    for _ in range(steps):
        aircraft.step()
        if read_state:
            aircraft.state()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="60 s of level flight instead of the whole plan")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    controller = CONFIGS["lq-tracker"]().controller()
    if args.quick:
        seconds = 60.0
        log("closed loop: 60 s of trimmed level flight")
        start = time.perf_counter()
        fly_level(JSBSimAircraft(), controller, duration_s=seconds)
        loop_wall = time.perf_counter() - start
        case = "level flight 60 s"
    else:
        log("closed loop: the default plan")
        record = fly(JSBSimAircraft(), default_plan(), controller)
        seconds = float(record.summary.duration_s)
        loop_wall = seconds / record.summary.realtime_factor
        case = "default plan"
    log("bare JSBSim, with and without reading the state")
    bare_wall = _bare(seconds, read_state=False)
    read_wall = _bare(seconds, read_state=True)
    print(json.dumps({
        "benchmark": "flight",
        "case": case,
        "simulated_s": round(seconds, 2),
        "realtime_factor_closed_loop": round(seconds / loop_wall, 1),
        "realtime_factor_jsbsim_alone": round(seconds / bare_wall, 1),
        "realtime_factor_jsbsim_with_state": round(seconds / read_wall, 1),
        "closed_loop_over_jsbsim_alone": round(loop_wall / bare_wall, 2),
        "target_realtime_factor": 50,
        "environment": environment(load),
    }))


if __name__ == "__main__":
    main()
