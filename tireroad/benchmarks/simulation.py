"""Simulation speed: real-time factor of the passenger car at 1 ms steps.

Cases: the bare PyBullet loop of the same car with no tire model (state reads, suspension
forces, a constant vertical load on each wheel in place of the tire, the step: the floor
no tire model can beat), then the full loop (contact -> Fiala -> forces -> step, channels not
recorded) for each contact method on the flat 2D road (``roads/flat.rdf``), on the
200 000-triangle terrain of `tireroad.benchmarks.roads` built in memory and on an OpenCRG
road (``roads/iso8608_class_d.crg``, 100 m), each as real-time factor and as its ratio to
the floor; one run that also streams every step to a CSV file; the plausibility monitor's
checks of one step (`tireroad.vehicle.monitor`, part of every full loop); the cost of 1, 4
and 16 vehicles stepped in turn in one process (each `Simulation` has its own PyBullet
client); and the memory a run takes (RSS growth). The real-time factor is simulated time
over the CPU time of this process (``time.process_time``; wall time on a shared machine is
noisier), of the best of bursts of `BURST_STEPS` steps (`best_burst_us`), the floor's too.
Goals, of the floor: one-point >= 0.70, equivalent volume and enveloping >= 0.35.

The floor's PyBullet calls per step are the loop's, each once and in the loop's forms
(`bare_loop`): getBasePositionAndOrientation,
getBaseVelocity, getMatrixFromQuaternion, getJointStates (all joints at once), one
getLinkState (forward kinematics, so that the world-frame forces get the current arms),
4 applyExternalForce and 4 applyExternalTorque (one per wheel link: the API has no batched
form), one setJointMotorControlArray (suspension forces and spin torques) and stepSimulation;
a row gives the time inside each of them (`pybullet_calls_us`), the rest of the floor is ours
(state conversion, the wheel kinematics kernel, the suspension forces). The full loop adds
one compiled call (`tireroad.vehicle.kernels.contact_tire_step`: powertrain, contact with the
road's queries, Fiala, suspension, monitor) where the road and method have records, and the
driver.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from tireroad.data import DATA_ROOT as ROOT   # the shipped vehicles/ and roads/, checkout or install

VEHICLE = ROOT / "vehicles" / "passenger_car.toml"
GOALS = {"one_point": 0.70, "equivalent_volume": 0.35, "enveloping": 0.35}    # of the floor
CRG_ROAD = "iso8608_class_d.crg"
FLEET = (1, 4, 16)
DT = 1e-3
WARMUP_STEPS = 20
BURST_STEPS = 250               # steps timed together (`best_burst_us`)
MIN_BURSTS = 5


def best_burst_us(burst, seconds: float) -> tuple[float, float]:
    """(best, median) CPU us per step of ``burst()`` (one call: `BURST_STEPS` steps) over
    about ``seconds`` simulated s, at least `MIN_BURSTS` bursts. The best burst is the cost
    with nothing else in the way (as the contact rows measure it): on a shared 2-core
    machine a neighbour's load lands in some bursts of a case and not in others, and a mean
    of one short run then compares luck, not code. The median says how far typical bursts are."""
    n = max(MIN_BURSTS, int(round(seconds / (BURST_STEPS * DT))))
    times = []
    for _ in range(n):
        t0 = time.process_time()
        burst()
        times.append((time.process_time() - t0) / BURST_STEPS * 1e6)
    return min(times), float(np.median(times))


def bare_loop(vehicle):
    """(multibody, step function) of the PyBullet loop alone: each step the calls the full
    loop makes in the forms it makes them (one chassis read handed on, the wheel kinematics,
    the forces as lists, the suspension forces, one effort call), a constant vertical load on
    each wheel in place of the tire. The steering servo holds the wheels straight, as in
    every run (its constraint costs PyBullet's step about 5 us)."""
    from tireroad.vehicle.multibody import MultibodyVehicle
    from tireroad.vehicle.simulation import Simulation

    mb = MultibodyVehicle(vehicle, dt=DT)
    mb.reset([0.0, 0.0, 1.0])
    mb.set_steer_targets([0.0] * len(mb.steer_joints))
    loads = np.zeros((4, 3))
    loads[:, 2] = vehicle.static_wheel_loads()
    loads, none = loads.tolist(), np.zeros((4, 3)).tolist()
    spin = [0.0] * 4
    susp_model = Simulation.__new__(Simulation)          # only for suspension_forces
    susp_model.vehicle = vehicle
    Simulation._setup_suspension(susp_model)

    def step():
        ws = mb.wheel_states(mb.chassis_raw())
        mb.apply_wheel_load_rows(loads, ws.centers.tolist(), none)
        susp = susp_model.suspension_forces(ws.travel, ws.travel_rate)
        mb.apply_joint_effort_list((-susp).tolist() + spin)
        mb.step()
    return mb, step


def bare_loop_rtf(vehicle, seconds: float) -> float:
    """Real-time factor of the PyBullet loop alone (`bare_loop`: no contact, no tire model),
    from its best burst (`best_burst_us`)."""
    mb, step = bare_loop(vehicle)

    def steps(count=BURST_STEPS):
        for _ in range(count):
            step()

    steps(WARMUP_STEPS)             # untimed: loads the compiled kernels, as settling does for the full loop
    best, _ = best_burst_us(steps, seconds)
    mb.close()
    return 1e3 / best


class _TimedPyBullet:
    """The pybullet module with the time spent inside each of its calls summed in ``seconds``
    (by name); constants pass through."""

    def __init__(self, module):
        self._module, self.seconds = module, {}

    def __getattr__(self, name):
        value = getattr(self._module, name)
        if not callable(value):
            return value
        seconds = self.seconds

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return value(*args, **kwargs)
            finally:
                seconds[name] = seconds.get(name, 0.0) + time.perf_counter() - t0
        return timed


def pybullet_calls_us(vehicle, seconds: float) -> dict[str, float]:
    """Wall us per step inside each PyBullet function the bare loop calls (`bare_loop`, its
    PyBullet calls timed one by one): what is PyBullet's own in the floor."""
    mb, step = bare_loop(vehicle)
    timed = _TimedPyBullet(mb.p)
    mb.p = timed
    n = int(seconds / DT)
    try:
        for k in range(WARMUP_STEPS + n):
            if k == WARMUP_STEPS:
                timed.seconds.clear()
            step()
    finally:
        mb.p = timed._module
        mb.close()
    return {name: s / n * 1e6 for name, s in sorted(timed.seconds.items(), key=lambda kv: -kv[1])}


def full_loop_rtf(vehicle, road, contact: str, seconds: float, start=(0.0, 0.0, 0.0),
                  channels=False) -> tuple[float, float, float]:
    """(real-time factor, us per step, median burst's us per step) of the full loop at 36 km/h
    from its best burst (`best_burst_us`), ``start`` None: the road's default start. With
    ``channels`` (a CSV path) the cost of a whole run instead, after one untimed flush (the
    rows are written a chunk at a time: a best burst would leave the writes out)."""
    from tireroad.vehicle.driver import make_maneuver
    from tireroad.vehicle.simulation import Simulation

    with Simulation(vehicle, road, make_maneuver("constant", 36.0), contact=contact, dt=DT,
                    settle_time=0.1, channels=channels, start=start) as sim:
        sim.settle()
        if channels:
            sim.run(sim.writer.chunk_rows * DT)           # untimed: the first flush compiles its kernel
            n = int(seconds / DT)
            t0 = time.process_time()
            sim.run(n * DT)
            us = (time.process_time() - t0) / n * 1e6
            return 1e3 / us, us, us
        best, median = best_burst_us(lambda: sim.run(BURST_STEPS * DT), seconds)
    return 1e3 / best, best, median


def run(quick: bool = False) -> list[dict]:
    from tireroad.roads import load_road
    from tireroad.contact import METHODS
    from tireroad.roads.mesh import MeshRoad
    from tireroad.vehicle.model import load_vehicle
    from tireroad.benchmarks.roads import terrain_mesh

    seconds = 0.5 if quick else 4.0
    vehicle = load_vehicle(VEHICLE)
    floor = bare_loop_rtf(vehicle, seconds)
    rows = [{"case": "bare PyBullet loop, passenger car, no tire model", "value": floor, "unit": "x real time",
             "note": f"{1e3 / floor:.1f} us per 1 ms step (the floor)"}]
    calls = pybullet_calls_us(vehicle, seconds)
    inside = sum(calls.values())
    rows.append({"case": "PyBullet's own calls in the floor", "value": inside, "unit": "us/step",
                 "note": f"{inside * floor / 1e3:.0%} of the floor (wall time inside the calls); "
                         + ", ".join(f"{name} {us:.1f}" for name, us in calls.items())})
    roads = [("flat 2D road", load_road(ROOT / "roads" / "flat.rdf"), (0.0, 0.0, 0.0))]
    roads.append(("mesh 200k triangles", MeshRoad(*terrain_mesh()), (10.0, 0.0, 0.0)))
    try:
        roads.append((f"OpenCRG {CRG_ROAD}", load_road(ROOT / "roads" / CRG_ROAD), None))
    except ModuleNotFoundError as exc:
        rows.append({"case": f"OpenCRG {CRG_ROAD}", "value": float("nan"), "unit": "x real time",
                     "note": f"not available: {exc.name}"})
    for label, road, start in roads:
        for method in METHODS:
            try:
                rtf, us, median = full_loop_rtf(vehicle, road, method, seconds, start)
            except ModuleNotFoundError as exc:
                rows.append({"case": f"{method} on {label}", "value": float("nan"), "unit": "x real time",
                             "note": f"not available: {exc.name}"})
                continue
            rows.append({"case": f"{method} on {label}", "value": rtf, "unit": "x real time",
                         "note": f"{us:.0f} us/step, {us - 1e3 / floor:.0f} us beyond the floor "
                                 f"(best burst; median {median:.0f})"})
            ratio = rtf / floor
            rows.append({"case": f"{method} on {label}, ratio to the floor", "value": ratio, "unit": "of floor",
                         "note": f"goal >= {GOALS[method]:.2f}: {'met' if ratio >= GOALS[method] else 'NOT met'}"})
    with tempfile.TemporaryDirectory() as tmp:
        rtf, us, _ = full_loop_rtf(vehicle, roads[0][1], "one_point", seconds,
                                   channels=Path(tmp) / "channels.csv")
    rows.append({"case": "one_point on flat 2D road, every step to channels.csv", "value": rtf,
                 "unit": "x real time", "note": f"{us:.0f} us/step with {len(_names())} channels "
                                                "(a whole run's mean, its writes included)"})
    from tireroad import jit
    rows.append({"case": "plausibility monitor, 4 wheels, one step", "value": monitor_us(vehicle),
                 "unit": "us/step", "note": "compiled" if jit.ENABLED else "numpy (numba off)"})
    flat = roads[0][1]
    single = None
    for count in FLEET:
        us = fleet_us(vehicle, flat, count, 0.1 if quick else 0.5)
        single = us if single is None else single
        rows.append({"case": f"{count} vehicle(s) stepped in turn, one_point, flat 2D road", "value": us / count,
                     "unit": "us/vehicle-step", "note": f"{us:.0f} us per step of all, {us / count / single:.2f} "
                                                        "of one vehicle's (each its own PyBullet client)"})
    during, kept = run_memory(vehicle, flat, runs=2 if quick else 4)
    rows.append({"case": "memory per 1 s run, channels in memory", "value": during / 2 ** 20, "unit": "MiB",
                 "note": "RSS growth per run of several run and kept side by side"})
    rows.append({"case": "memory left per run after it is dropped", "value": kept / 2 ** 20, "unit": "MiB",
                 "note": "RSS growth per run over repeated runs (a leak shows here)"})
    return rows


def fleet_us(vehicle, road, count: int, seconds: float) -> float:
    """CPU us per step of ``count`` one-point vehicles side by side on ``road``, stepped in turn
    (each `Simulation` in its own PyBullet client)."""
    from tireroad.vehicle.driver import make_maneuver
    from tireroad.vehicle.simulation import Simulation

    sims = [Simulation(vehicle, road, make_maneuver("constant", 36.0), dt=DT, settle_time=0.1, channels=False,
                       start=(0.0, 0.0, 0.0)) for _ in range(count)]
    try:
        for sim in sims:
            sim.settle()
        n = int(seconds / DT)
        t0 = time.process_time()
        for _ in range(n):
            for sim in sims:
                sim.step()
        return (time.process_time() - t0) / n * 1e6
    finally:
        for sim in sims:
            sim.close()


def _rss() -> int:
    """Resident set size of this process, bytes (Linux; 0 elsewhere)."""
    import os
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def run_memory(vehicle, road, runs: int = 4, seconds: float = 1.0) -> tuple[float, float]:
    """(RSS per run held, RSS left per run dropped), bytes, of one-point runs of ``seconds`` on
    ``road`` with channels in memory, after one warm-up run: ``runs`` Simulations run and kept
    open with their results (what each of that many runs side by side costs: PyBullet world,
    contact and tire state, channels), then ``runs`` more run, closed and dropped in turn (a
    leak shows as growth)."""
    import gc

    from tireroad.vehicle.driver import make_maneuver
    from tireroad.vehicle.simulation import Simulation

    def new():
        return Simulation(vehicle, road, make_maneuver("constant", 36.0), dt=DT, settle_time=0.1,
                          start=(0.0, 0.0, 0.0))

    with new() as sim:
        sim.run(seconds)
    gc.collect()
    start = _rss()
    held = [new() for _ in range(runs)]
    results = [sim.run(seconds) for sim in held]
    per_run = (_rss() - start) / runs
    for sim in held:
        sim.close()
    del held, results
    gc.collect()
    base = _rss()
    for _ in range(runs):
        with new() as sim:
            sim.run(seconds)
    gc.collect()
    return float(per_run), float(_rss() - base) / runs


def monitor_us(vehicle, n: int = 5000) -> float:
    """CPU us per call of the plausibility monitor's checks of the four wheels (one step)."""
    from tireroad.vehicle.monitor import Monitor

    mon = Monitor.for_vehicle(vehicle)
    c = vehicle.wheel_positions() + [0.0, 0.0, 0.8]
    r0 = np.array([t.unloaded_radius for t in vehicle.tires])
    args = (np.full(4, 0.02), c - np.column_stack([np.zeros((4, 2)), r0 - 0.02]), c,
            np.tile([0.0, 1.0, 0.0], (4, 1)), np.ones(4, bool), np.zeros(4), vehicle.static_wheel_loads(),
            10.0 / (r0 - 0.02), np.tile([10.0, 0.0, 0.0], (4, 1)), np.zeros(4), None)
    for _ in range(WARMUP_STEPS):
        mon.check(0.0, *args)
    t0 = time.process_time()
    for _ in range(n):
        mon.check(0.0, *args)
    return (time.process_time() - t0) / n * 1e6


def _names():
    from tireroad.vehicle.simulation import channel_layout
    return channel_layout()[0]
