"""The compiled batch plant and closed loop (crane_servo.experiments.batch) against the readable
reference path (CranePlant, run_scenario): bit for bit, row by row and scenario by scenario."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_servo.errors import ConfigError
from crane_servo.experiments.paper import Scenario, run_scenario
from crane_servo.model.params import paper_crane
from crane_servo.experiments.batch import (compiled_step, load_sim, numpy_standard_normal,
                                           pairwise_sum, run_batch)
from crane_servo.sim.options import PlantOptions
from crane_servo.sim.plant import CranePlant, PlantError

CRANE = paper_crane()
HEAVY = dataclasses.replace(CRANE, mass=1.4, travel=CRANE.travel.scaled(J=1.2, alpha1=1.3,
                                                                         alpha2=0.7))

PLANTS = {
    "stick_slip": (CRANE, PlantOptions()),
    "stick_slip_static": (HEAVY, PlantOptions(static_factor=1.5)),
    "tanh": (CRANE, PlantOptions(friction_model="tanh")),
    "frictionless_pwm": (CRANE, PlantOptions(friction=False, pwm_step=0.05)),
    "locked_hoist": (CRANE, PlantOptions(lock_hoist=True)),
    "no_damping": (HEAVY, PlantOptions(damping=False, saturate=False)),
}


@pytest.mark.parametrize("name", sorted(PLANTS))
def test_each_row_equals_the_python_plant(name: str) -> None:
    crane, options = PLANTS[name]
    rng = np.random.default_rng(11)
    plant = CranePlant(crane, options)
    hold = plant.hold_voltage()
    rows = 0
    for _ in range(150):
        # near rest (stick/slip events inside the sample), or moving; voltages to saturation
        vx, vl = rng.choice([0.0, 1e-7, 2e-3, -5e-3]), rng.choice([0.0, -1e-7, 3e-3])
        if options.lock_hoist:
            vl = 0.0
        state = [rng.uniform(0, 0.5), vx, rng.uniform(0.05, 0.5), vl,
                 rng.uniform(-0.05, 0.05), rng.uniform(-0.2, 0.2)]
        u = [rng.choice([0.0, 0.3, -2.0, rng.uniform(-30, 30)]),
             hold + rng.choice([0.0, 0.01, rng.uniform(-5, 5)])]
        plant.reset(state)
        got, ok = compiled_step(plant, state, u, 0.01)
        assert ok
        want = plant.step(u, 0.01)
        assert got.tobytes() == want.tobytes(), (state, u)
        rows += 1
    assert rows == 150


def test_plant_error_where_the_python_plant_raises() -> None:
    plant = CranePlant(CRANE, PlantOptions(friction=False))
    state = [0.1, 0.0, 0.002, -0.5, 0.0, 0.0]  # the rope runs out within the sample
    plant.reset(state)
    with pytest.raises(PlantError):
        plant.step([0.0, -24.0], 0.01)
    assert not compiled_step(plant, state, [0.0, -24.0], 0.01)[1]


def test_pairwise_sum_is_numpys() -> None:
    rng = np.random.default_rng(3)
    for n in (0, 1, 7, 8, 15, 100, 128, 129, 136, 900, 1400, 5601, 65539):
        a = (rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 3, n)) ** 2
        assert pairwise_sum(a) == float(np.sum(a)) == float(np.add.reduce(a))


SCENARIOS = [
    Scenario("paper_swing", k_theta=0.2),
    Scenario("noise_no_swing", k_theta=0.0,
             plant_options=PlantOptions(noise_std=(0.5, 0.5, 0.5), seed=7)),
    Scenario("heavy_initial_swing", plant_crane=HEAVY, initial_swing=(math.radians(2), 0.1)),
    Scenario("tanh", plant_options=PlantOptions(friction_model="tanh")),
    Scenario("frictionless_pwm_floor",
             plant_options=PlantOptions(friction=False, pwm_step=0.05, quantization="floor")),
]


def test_closed_loop_equals_run_scenario_bit_for_bit(gains) -> None:
    batch = run_batch(gains, SCENARIOS, block=333)  # a block that does not divide a trip
    for scenario, got in zip(SCENARIOS, batch):
        ref = run_scenario(gains, scenario)
        assert got.status == "done" and got.samples == len(ref.trace)
        assert got.trips == ref.trips, scenario.name  # every figure, every trip, exact
        assert got.final_state.tobytes() == np.asarray(ref.final_state).tobytes()
        assert got.faults == ref.faults
    # not vacuous: the scenarios differ from each other
    assert len({b.trips[0].max_swing_deg for b in batch}) == len(SCENARIOS)


def test_a_scenario_does_not_depend_on_its_batch(gains) -> None:
    alone = run_batch(gains, [SCENARIOS[1]], block=5600)[0]
    together = run_batch(gains, SCENARIOS[:3], block=100)[1]
    assert alone.trips == together.trips
    assert alone.final_state.tobytes() == together.final_state.tobytes()


def test_refuses_what_it_does_not_implement(gains) -> None:
    with pytest.raises(ConfigError, match="RK4 only"):
        run_batch(gains, [Scenario("ivp", plant_options=PlantOptions(integrator="solve_ivp"))])
    with pytest.raises(ConfigError, match="block"):
        run_batch(gains, SCENARIOS[:1], block=0)


def test_kernel_refuses_a_noisy_plant_without_its_generator() -> None:
    # the encoder noise is drawn in the kernel (numpy's random_standard_normal on each
    # scenario's generator); a noisy plant without one is refused before anything moves
    ffi, lib = load_sim()
    plants, states = ffi.new("cs_sim_plant[1]"), ffi.new("cs_sim_state[1]")
    plants[0].noisy = 1
    trips = ffi.new("cs_sim_trip[1]")
    ctl = ffi.new("void *[1]")
    leaves = ffi.new("double[]", lib.cs_sim_leaves_size(1400, 0))
    scratch = [ffi.new("cs_sim_sum[2]"), leaves, ffi.new("cs_sim_metrics[1]"),
               ffi.new("double[3]"), ffi.new("double[2]"), ffi.new("int32_t[1]")]
    bitgens = ffi.new("void *[1]")  # no generator for scenario 0
    for normal in (ffi.NULL, numpy_standard_normal()):
        got = lib.cs_sim_advance(1, plants, ctl, states, trips, 1, 0.01, 1400, 0, normal,
                                 bitgens, 10, *scratch)
        assert got == -1
        assert states[0].k == 0 and states[0].status == 0


def test_tanh_default_step_agrees_with_solve_ivp_in_the_closed_loop(gains) -> None:
    # issue 11: with h lambda = 1.5 the paper run was 0.64 mm / 1.5 mrad off its own
    # solve_ivp run; the automatic substep now keeps h lambda = 0.3
    def trace(**kw):
        options = PlantOptions(friction_model="tanh", **kw)
        return run_scenario(gains, Scenario("tanh", k_theta=0.2, plant_options=options)).trace

    ref, fast = trace(integrator="solve_ivp"), trace()
    dx = np.abs(fast["x"] - ref["x"]).max()
    dl = np.abs(fast["l"] - ref["l"]).max()
    dth = np.abs(fast["theta"] - ref["theta"]).max()
    print(f"\ntanh closed loop vs solve_ivp: |dx| {dx:.2e} m, |dl| {dl:.2e} m, "
          f"|dtheta| {dth:.2e} rad")
    # measured (h = 1.96e-4 s): 8.1e-10 m, 4.1e-7 m, 2.0e-8 rad; bounds ~5x those, and
    # three orders of magnitude below the 0.64 mm / 1.5 mrad of the old step
    assert dx < 4e-9 and dl < 2e-6 and dth < 1e-7
