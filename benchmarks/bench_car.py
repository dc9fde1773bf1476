"""What the full car costs against the quarter car (issue 24, acceptance 5): the plant's
step, the closed-loop 1.5 s axle bump and the monolithic reference, side by side.

    FUZZYRIDE_FMU_DIR=/tmp/fmus python benchmarks/bench_car.py [--repeat 3]

Prints a table and writes benchmarks/results/bench_car.json:

1. µs per plant step of the pure functions (vehicle.step against quarter_car.step, best
   of N): each replays the inputs u of a closed-loop paper-C2fs run at the fixed 5e-5 s
   step over the 5 cm bump (0.5-1.0 s), open loop, so that the states and the valve
   inputs are those the FMU sees;
2. the closed-loop 1.5 s axle bump of paper-C2fs (``BumpRunner.run`` on ``Vehicle.car``
   against ``BumpRunner.run`` on the quarter car, cosim_seconds, best of N) at the default
   step (step control) and at the fixed 5e-5 s step, and their ratio;
3. the monolithic full-car reference (simulate_vehicle_monolithic, LSODA) and the car
   co-simulation's ratio to it;
4. FMI calls per communication step and the communication steps taken, and where the
   time goes: the fixed-step run's µs per step split into the plant's Python work (the
   pure step and the slave's outputs, timed directly) and the rest (controllers, FMI
   calls, master); one controller instance's fmi2SetReal + fmi2GetReal + fmi2DoStep per
   step, timed alone on the inputs of the quarter car's run, and what that makes the
   least the car can cost: its step count times four such controllers, a plant free.

A benchmark: figures are measured, never asserted.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fuzzyride.cosim.master import DEFAULT_STEP
from fuzzyride.cosim.monolithic_vehicle import simulate_vehicle_monolithic
from fuzzyride.cosim.scenarios import BumpRunner
from fuzzyride.cosim.vehicles import Vehicle
from fuzzyride.fmus import quarter_car as qc
from fuzzyride.fmus import vehicle as vh
from fuzzyride.fmus.parameters import PlantParameters, RoadBump
from fuzzyride.synthesis.design import resolve_design

DESIGN = "paper-C2fs"
AMPLITUDE = 0.05
FIXED_STEP = 5e-5
SPEED = 20.0
OUT = Path(__file__).parent / "results" / "bench_car.json"


def best(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def _replay_inputs(design):
    """u per step (fixed 5e-5 s) of the closed-loop car and quarter car over 0.5-1.0 s."""
    with BumpRunner(design, vehicle=Vehicle.car(speed=SPEED), step=FIXED_STEP) as car:
        tr = car.trace(AMPLITUDE, start_time=0.5, record_controller=("u",))
    car_u = np.column_stack([tr[f"u_{k}"] for k in vh.CORNERS])
    with BumpRunner(design, step=FIXED_STEP) as quarter:
        tq = quarter.trace(AMPLITUDE, start_time=0.5)
    n = int(round(0.5 / FIXED_STEP))
    return [tuple(map(float, r)) for r in car_u[:n]], [float(v) for v in tq["u"][:n]]


def plant_step_us(design, repeat: int) -> dict:
    car_u, quarter_u = _replay_inputs(design)
    vp = vh.VehicleParameters()
    vc = vh.VehicleConstants(vp)
    bumps = vh.corner_bumps(AMPLITUDE, "axle", SPEED, vp)
    c = qc.PlantConstants(PlantParameters(), False)
    bump = (AMPLITUDE, RoadBump().start, RoadBump().duration)
    roads = (0.0,) * 4
    h = FIXED_STEP

    def car():
        x, step = vh.rest_state(), vh.step
        for k, us in enumerate(car_u):
            x = step(x, 0.5 + k * h, h, us, roads, bumps, vc)

    def quarter():
        x, step = (0.0,) * 5, qc.step
        for k, u in enumerate(quarter_u):
            x = step(x, 0.5 + k * h, h, u, 0.0, bump, c)

    def outputs():  # the slave's per-step outputs and its stop test, at one state
        x, t = vh.rest_state(), 0.6
        for _ in range(len(car_u)):
            vh.measure_vector(x, vh.corner_roads(t, roads, bumps), vc)
            vh.stop_engaged(x, vc)

    tc, tq, to = best(car, repeat), best(quarter, repeat), best(outputs, repeat)
    n = len(car_u)
    return {"steps": n, "vehicle_step_us": 1e6 * tc / n, "vehicle_outputs_us": 1e6 * to / n,
            "quarter_car_step_us": 1e6 * tq / len(quarter_u),
            "ratio": (tc / n) / (tq / len(quarter_u))}


def closed_loop(design, step, repeat: int) -> dict:
    with BumpRunner(design, vehicle=Vehicle.car(speed=SPEED), step=step) as car, \
            BumpRunner(design, step=step) as q:
        car_steps = len(car.trace(AMPLITUDE, start_time=0.5,
                                  record_controller=("F_cmd",))["time"]) - 1
        q_steps = len(q.trace(AMPLITUDE, start_time=0.5)["time"]) - 1
        tc = min(car.run(AMPLITUDE).cosim_seconds for _ in range(repeat))
        tq = min(q.run(AMPLITUDE).cosim_seconds for _ in range(repeat))
    return {"step": "control" if step == DEFAULT_STEP else step,
            "car_seconds": tc, "quarter_seconds": tq, "ratio": tc / tq,
            "car_steps": car_steps, "quarter_steps": q_steps,
            "car_us_per_step": 1e6 * tc / car_steps,
            "quarter_us_per_step": 1e6 * tq / q_steps,
            # plant get + set + doStep, each controller set + get + doStep
            "fmi_calls_per_step_car": 3 + 3 * 4, "fmi_calls_per_step_quarter": 3 + 3}


def controller_us(design, repeat: int) -> float:
    """µs per communication step of one controller instance alone (set its five inputs,
    get its outputs, doStep) replaying the quarter car's fixed-step inputs over the bump."""
    from ctypes import c_double

    from fuzzyride.cosim.fmu import FMUInstance
    from fuzzyride.cosim.wiring import CONTROLLER_INPUTS
    from fuzzyride.fmus.build import ensure_fmus

    with BumpRunner(design, step=FIXED_STEP) as quarter:
        tq = quarter.trace(AMPLITUDE, start_time=0.5)
    rows = np.column_stack([tq[s] for s in CONTROLLER_INPUTS])
    buffers = [(c_double * 5)(*map(float, r)) for r in rows]
    outs = ["u", "F_cmd", "dF_cmd", "h", "zc", "step_limit"]
    with FMUInstance(ensure_fmus(None).controller) as ctrl:
        def run():
            ctrl.initialize(design.controller_start_values(), 0.5, 1.5)
            clock = c_double(0.5)
            get, set_, step, _, _ = ctrl.fast_calls(outs, CONTROLLER_INPUTS, FIXED_STEP,
                                                    clock)
            for k, b in enumerate(buffers):
                set_(b)
                get()
                clock.value = 0.5 + k * FIXED_STEP
                step()
            ctrl.reset()
        return 1e6 * best(run, repeat) / len(buffers)


def monolithic(design, repeat: int) -> float:
    bumps = vh.corner_bumps(AMPLITUDE, "axle", SPEED, vh.VehicleParameters())
    return best(lambda: simulate_vehicle_monolithic(design, bumps), repeat)


def where_time_goes(p: dict, fixed: dict) -> dict:
    """The fixed-step run's µs per communication step split into the plants' Python
    work (pure step plus outputs, measured above) and the rest: the controllers' doSteps
    (1 or 4), the FMI calls and the master (cProfile does not see into the slaves)."""
    car_plant = p["vehicle_step_us"] + p["vehicle_outputs_us"]
    q_plant = p["quarter_car_step_us"]
    return {"car_us_per_step": fixed["car_us_per_step"], "car_plant_python_us": car_plant,
            "car_rest_us": fixed["car_us_per_step"] - car_plant,
            "quarter_us_per_step": fixed["quarter_us_per_step"],
            "quarter_plant_step_us": q_plant,
            "quarter_rest_us": fixed["quarter_us_per_step"] - q_plant}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    design = resolve_design(DESIGN)
    out = {"design": DESIGN, "amplitude": AMPLITUDE, "pattern": "axle", "speed": SPEED,
           "repeat": args.repeat}
    out["plant_step"] = p = plant_step_us(design, args.repeat)
    print(f"plant step (pure, best of {args.repeat}, {p['steps']} steps): vehicle.step "
          f"{p['vehicle_step_us']:.1f} us, quarter_car.step {p['quarter_car_step_us']:.1f} "
          f"us, ratio {p['ratio']:.2f}")
    out["closed_loop"] = []
    for step in (DEFAULT_STEP, FIXED_STEP):
        r = closed_loop(design, step, args.repeat)
        out["closed_loop"].append(r)
        print(f"closed loop, step {r['step']}: car {r['car_seconds']:.3f} s "
              f"({r['car_steps']} steps, {r['car_us_per_step']:.0f} us/step), quarter "
              f"{r['quarter_seconds']:.3f} s ({r['quarter_steps']} steps, "
              f"{r['quarter_us_per_step']:.0f} us/step), ratio {r['ratio']:.2f}; FMI calls "
              f"per step {r['fmi_calls_per_step_car']} vs {r['fmi_calls_per_step_quarter']}")
    mono = monolithic(design, args.repeat)
    car_default = out["closed_loop"][0]["car_seconds"]
    out["monolithic"] = {"seconds": mono, "car_cosim_over_monolithic": car_default / mono}
    print(f"monolithic full car (LSODA): {mono:.3f} s; car co-sim / monolithic "
          f"{car_default / mono:.2f}")
    out["where_time_goes"] = w = where_time_goes(p, out["closed_loop"][1])
    w["controller_us"] = c = controller_us(design, args.repeat)
    default = out["closed_loop"][0]
    steps = default["car_steps"] / default["quarter_steps"]
    # the least the car can cost at the default step: its steps, four controllers each,
    # the plant and the master free, against the whole quarter car
    w["floor_ratio_default_step"] = steps * 4 * c / default["quarter_us_per_step"]
    w["floor_ratio_fixed_step"] = 4 * c / out["closed_loop"][1]["quarter_us_per_step"]
    print(f"where the time goes (fixed 5e-5 s step, us per communication step): car "
          f"{w['car_us_per_step']:.0f} = plant Python {w['car_plant_python_us']:.0f} "
          f"(step {p['vehicle_step_us']:.0f} + outputs {p['vehicle_outputs_us']:.0f}) + "
          f"4 controllers, 15 FMI calls and the master {w['car_rest_us']:.0f}; quarter "
          f"{w['quarter_us_per_step']:.0f} = plant step {w['quarter_plant_step_us']:.0f} + "
          f"rest {w['quarter_rest_us']:.0f}")
    print(f"one controller instance alone (set + get + doStep): {c:.1f} us per step; "
          f"the car at the default step takes {steps:.2f} x the quarter car's steps, so "
          f"with a free plant and master it would still cost "
          f"{w['floor_ratio_default_step']:.2f} x the quarter car (fixed step: "
          f"{w['floor_ratio_fixed_step']:.2f} x)")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"-> {OUT}")


if __name__ == "__main__":
    main()
