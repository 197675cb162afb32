"""The simulation step's one compiled call (`tireroad.vehicle.kernels.tire_step`) and the
contact methods' staged kernels against the paths they replace.

Three runs of the same short maneuver per contact method and road: the step as it is
(compiled, staged), the step by the separate compiled functions and kernels (the code of
the step before the fusion, kept as the reference), and the numpy path (numba off). The
first two must agree exactly (the fused kernels call the same kernels in the same order);
the numpy path to round-off grown over the run.
"""

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import tireroad as tr
from tireroad import jit
from tireroad.contact import geometry
from tireroad.roads.mesh import MeshRoad
from tireroad.vehicle.driver import make_maneuver
from tireroad.vehicle.model import load_vehicle
from tireroad.contact import fused
from tireroad.vehicle import simulation
from tireroad.vehicle.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("one_point", "equivalent_volume", "enveloping")
DURATION, SETTLE = 0.3, 0.1          # s: the car crosses the cleat's front edge (10 mm x 50 mm)
# numba and numpy sum in other orders (1e-16); over 400 steps of a stiff tire on a cleat that
# round-off grows (to about 1e-12 of a channel's range, measured), but not to 1e-9
NUMPY_RTOL = 1e-9

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="compares the compiled step (TIREROAD_JIT=0 runs numpy only)")


@pytest.fixture(scope="module")
def car():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_vehicle(ROOT / "vehicles/passenger_car.toml")


def mesh_road():
    """A 1 cm-scale rough mesh: 12 x 3 m of sine waves with a 15 mm block, 5 cm triangles."""
    x, y = np.meshgrid(np.arange(-2.0, 10.0, 0.05), np.arange(-1.5, 1.5, 0.05), indexing="ij")
    z = 0.01 * np.sin(2 * np.pi * x / 0.7) * np.cos(2 * np.pi * y / 1.1) + np.where((x > 3.0) & (x < 3.3), 0.015, 0.0)
    nx, ny = x.shape
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return MeshRoad(np.column_stack([x.ravel(), y.ravel(), z.ravel()]), faces)


def cobblestone_crg(tmp=[]):
    """A 1 cm cobblestone OpenCRG road on a curved reference line, NaN holes (made once)."""
    import tempfile
    from tireroad.roads import rough

    if not tmp:
        tmp.append(tempfile.mkdtemp())
    path = Path(tmp[0]) / "setts.crg"
    if not path.exists():
        rough.write_crg(path, rough.cobblestone(length=8.0, width=3.0, seed=4, hole_fraction=0.01), curvature=0.02)
    return tr.load_road(path)


ROADS = {"cleat": (lambda: tr.load_road(ROOT / "roads/cleat_10x50.rdf"), (27.6, 0.0, 0.0)),
         "mesh": (mesh_road, (1.5, 0.0, 0.0)),
         "cobblestone CRG": (cobblestone_crg, (2.0, 0.0, 0.0))}


def run(car, road, start, method, mode, monkeypatch, maneuver=None):
    """Channels and events of a 0.3 s run (default at a constant 36 km/h); ``mode`` 'fused',
    'separate' or 'numpy'."""
    with monkeypatch.context() as m:
        if mode == "numpy":
            m.setattr(jit, "ENABLED", False)
        if mode == "separate":
            m.setattr(geometry, "staged_stencil", lambda *a, **k: None)
            m.setattr(simulation, "record_of", lambda road: None)      # no fused contact either
            m.setattr(fused, "record_of", lambda road: None)
        sim = Simulation(car, road, maneuver or make_maneuver("constant", 36.0), contact=method,
                         settle_time=SETTLE, start=start)
        try:
            if mode == "separate":
                sim._fused = None
            assert (sim._fused is not None) == (mode == "fused")
            if mode == "fused" and len(sim.groups) == 1:
                assert sim._one_call()                  # powertrain, contact and tire in one call
            result = sim.run(DURATION)
        finally:
            sim.close()
    return result


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("road_name", sorted(ROADS))
def test_fused_step_gives_the_same_channels(car, method, road_name, monkeypatch):
    make, start = ROADS[road_name]
    road = make()
    fused = run(car, road, start, method, "fused", monkeypatch)
    separate = run(car, road, start, method, "separate", monkeypatch)
    ch = fused.channels
    assert ch["time"].size == round(DURATION / 1e-3)
    # the run is not trivial: the tires carry the car and the cleat/block shows in the loads
    fz = np.concatenate([ch[f"{c}_Fz"] for c in ("FL", "FR", "RL", "RR")])
    assert 2000.0 < np.median(fz) < 6000.0
    assert np.ptp(ch["FL_Fz"]) > 200.0
    for name in ch:
        np.testing.assert_array_equal(ch[name], separate.channels[name], err_msg=name)
    assert fused.events == separate.events and fused.suspects == separate.suspects


@pytest.mark.parametrize("method, modes", [(m, (12, 12)) for m in METHODS] + [("one_point", (1, 2))],
                         ids=[*METHODS, "one_point-steady"])
def test_fused_step_matches_the_numpy_path(car, method, modes, monkeypatch):
    """The shipped (transient) tires with each method, and steady-state tires (the implicit
    slip) with one-point, braking over the cleat."""
    make, start = ROADS["cleat"]
    road = make()
    if modes == (12, 12):
        maneuver = None
    else:
        car = with_use_modes(car, *modes)
        maneuver = make_maneuver("braking", 36.0, t_brake=0.1)
    fused = run(car, road, start, method, "fused", monkeypatch, maneuver)
    ref = run(car, road, start, method, "numpy", monkeypatch, maneuver)
    worst = 0.0
    for name, x in fused.channels.items():
        y = ref.channels[name]
        scale = np.max(np.abs(y))           # of the channel over the run; + 1e-10 (SI): zero channels
        np.testing.assert_allclose(x, y, rtol=0, atol=NUMPY_RTOL * scale + 1e-10, err_msg=name)
        worst = max(worst, np.max(np.abs(x - y)) / max(scale, 1e-300) if scale > 1e-6 else 0.0)
    print(f"{method}: largest difference to the numpy path {worst:.2e} of the channel's range")
    assert fused.events == ref.events


def with_use_modes(car, front: int, rear: int):
    """``car`` with its front and rear tires set to USE_MODE ``front`` and ``rear`` (own paths:
    two tire groups when they differ)."""
    import dataclasses

    axles = []
    for axle, mode in zip(car.axles, (front, rear)):
        tire = dataclasses.replace(axle.tire, use_mode=mode, path=f"{axle.tire.path}#mode{mode}")
        axles.append(dataclasses.replace(axle, tire=tire))
    return dataclasses.replace(car, axles=tuple(axles))


@pytest.mark.parametrize("modes", [(1, 1), (2, 12)], ids=["steady", "steady front, transient rear"])
@pytest.mark.parametrize("maneuver", ["braking", "parked"])
def test_implicit_slip_and_brakes_take_the_fused_path(car, modes, maneuver, monkeypatch):
    """Steady-state tires (the implicit slip with the brake held or slipping) alone and beside
    a transient axle (two tire groups, one kernel call): fused equals separate exactly."""
    mixed = with_use_modes(car, *modes)
    make, start = ROADS["cleat"]
    road = make()
    m = (make_maneuver("braking", 36.0, t_brake=0.05) if maneuver == "braking"
         else make_maneuver("parked"))
    fused = run(mixed, road, start, "one_point", "fused", monkeypatch, m)
    separate = run(mixed, road, start, "one_point", "separate", monkeypatch, m)
    ch = fused.channels
    assert np.max(ch["brake_torque"]) > 0.0
    if maneuver == "braking":
        assert ch["chassis_speed"][-1] < ch["chassis_speed"][0] - 0.5      # it brakes
    for name in ch:
        np.testing.assert_array_equal(ch[name], separate.channels[name], err_msg=name)
    assert fused.events == separate.events


def test_rig_shares_the_chain_and_reduces_to_the_2d_formulas(monkeypatch):
    """The rig's wheel runs the simulation's chain (contact_kinematics -> Fiala ->
    tire_loads_to_world); on a 2D road at a fixed axle height that is the plane rig's
    formulas: heading x = normalize(y x n), vx = speed x_x, vy = 0, force = Fx x + Fz n."""
    from tireroad.contact import make_contact
    from tireroad.tire.fiala import Fiala
    from tireroad.vehicle import kernels, rig

    import dataclasses

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tire = dataclasses.replace(tr.load_tire(ROOT / "vehicles/tires/passenger_235_45r17.tir"), use_mode=1)
    road = tr.load_road(ROOT / "roads/cleat_10x50.rdf")
    calls = []
    real = kernels.contact_kinematics
    monkeypatch.setattr(rig, "contact_kinematics", lambda *a: calls.append(1) or real(*a))
    kw = dict(mode="fixed_height", speed=5.0, start=29.8, stop=30.3, step=0.002, spin="constant")
    result = rig.roll(tire, road, "one_point", **kw)
    assert calls
    # the plane rig by hand at the same axle height
    method = make_contact("one_point", tire)
    xs = result.distance
    centers = np.column_stack([xs, np.zeros_like(xs), result.axle_height])
    patch = method.evaluate(road, centers, np.tile([0.0, 1.0, 0.0], (len(xs), 1)))
    n = patch.normal
    x = np.cross(np.tile([0.0, 1.0, 0.0], (len(xs), 1)), n)
    x /= np.linalg.norm(x, axis=1)[:, None]
    pen = patch.penetration
    re = tire.unloaded_radius - pen
    omega = np.full(len(xs), 5.0 / (tire.unloaded_radius - result.info["static_penetration_m"]))
    out = Fiala(tire).evaluate(pen, -(n[:, 0] * 5.0), 5.0 * x[:, 0], np.zeros(len(xs)), omega, mu=patch.mu,
                               t=rig.SMOOTHING_DONE, re=re)
    force = out.fx[:, None] * x + out.fz[:, None] * n
    force[~patch.in_contact] = 0.0
    assert np.ptp(result.fz) > 1000.0                       # the cleat is in the run
    np.testing.assert_allclose(result.fz, force[:, 2], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(result.fx, force[:, 0], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("maneuver", ["constant", "braking"])
def test_the_pinned_step_call_always_gets_its_first_calls_types(car, maneuver, monkeypatch):
    """`jit.PinnedCall` unboxes by its first call's types unchecked: every call of a run
    (settling, recorded and unrecorded steps, monitor on, steady-state tires with the implicit
    memory after a reset) must pass exactly those types."""
    make, start = ROADS["cleat"]
    seen = set()
    real = jit.PinnedCall.__call__

    def typed(self, *args):
        seen.add(tuple(self.dispatcher.typeof_pyval(a) for a in args))
        return real(self, *args)

    monkeypatch.setattr(jit.PinnedCall, "__call__", typed)
    steady = with_use_modes(car, 1, 1) if maneuver == "braking" else car
    m = make_maneuver("braking", 36.0, t_brake=0.05) if maneuver == "braking" else make_maneuver("constant", 36.0)
    with Simulation(steady, make(), m, contact="one_point", settle_time=SETTLE, start=start, record_every=3) as sim:
        assert sim._step_call is not None
        sim.run(0.1)
        assert sim._step_call.entry is not None
    assert len(seen) == 1


def test_a_steps_loads_are_its_own_though_the_loop_refills_one_answer(car):
    """The loop's compiled step fills the same answer arrays every step (`Simulation._out`,
    and the wheel states it computes, `Simulation._ws`): ``sim.loads`` and ``sim.wheels`` of
    a step must stay that step's values after later steps, equal the arrays they were taken
    from, and a look at the state (`tire_loads`) must not change them."""
    make, start = ROADS["cleat"]
    with Simulation(car, make(), make_maneuver("constant", 36.0), contact="one_point", settle_time=SETTLE,
                    start=start) as sim:
        assert sim._out is not None
        sim.run(0.05)
        loads = sim.loads
        held = {f.name: np.array(getattr(loads, f.name), copy=True) for f in dataclasses.fields(loads)}
        assert loads.force.base is not sim._out[0] and not np.shares_memory(loads.force, sim._out[0])
        np.testing.assert_array_equal(loads.force, sim._out[0][simulation.VEC_FORCE])
        np.testing.assert_array_equal(loads.fz, sim._out[2][simulation.SCA_FZ])
        assert sim.loads is loads                              # made once a step
        wheels = sim.wheels
        assert sim.wheels is wheels and not np.shares_memory(wheels.centers, sim._ws.centers)
        held_wheels = {f.name: np.array(getattr(wheels, f.name), copy=True) for f in dataclasses.fields(wheels)}
        for name in ("centers", "spin_axes"):
            np.testing.assert_array_equal(getattr(loads, name), getattr(wheels, name), err_msg=name)
        look = sim.tire_loads(sim.wheels)
        assert not np.shares_memory(look.force, sim._out[0])
        sim.run(0.05)                                          # the car moves on the cleat's approach
        assert sim.loads is not loads and sim.wheels is not wheels
        assert not np.array_equal(sim.loads.point, held["point"])
        assert not np.array_equal(sim.wheels.centers, held_wheels["centers"])
        for name, value in held.items():
            np.testing.assert_array_equal(getattr(loads, name), value, err_msg=name)
        for name, value in held_wheels.items():
            np.testing.assert_array_equal(getattr(wheels, name), value, err_msg=name)
        assert np.all(np.isfinite(sim.suspension_force))
        assert not np.shares_memory(sim.suspension_force, sim._out[2])
