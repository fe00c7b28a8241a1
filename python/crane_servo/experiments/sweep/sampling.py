"""Samples of a sweep and the scenario each one is.

:func:`sample_table` draws the whole plan at once from the spec alone (``scipy.stats.qmc``
Sobol or Latin hypercube, or plain random, seeded by the spec's seed), so scenario ``i`` is
the same whatever chunk or worker runs it. :func:`scenario_for` turns one row into a
:class:`~crane_servo.experiments.paper.Scenario`; its noise seed is derived from
``(spec seed, i)`` (:func:`scenario_seed`), never from the chunk.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, Mapping

import numpy as np

from ...types.config import CorrectionMode, HoistZone
from ...design.gains import Gains
from ...model.trips import Trip
from ...sim.options import PlantOptions
from ..paper import Scenario
from .spec import SweepSpec

__all__ = ["sample_table", "scenario_for", "scenario_seed"]


def _unit_samples(spec: SweepSpec) -> np.ndarray:
    d, n = len(spec.parameters), spec.samples
    from scipy.stats import qmc

    if spec.plan == "random":
        return np.random.default_rng(spec.seed).random((n, d))
    engine_cls = qmc.Sobol if spec.plan == "sobol" else qmc.LatinHypercube
    try:
        engine = engine_cls(d, rng=np.random.default_rng(spec.seed))
    except TypeError:  # scipy < 1.15 names it seed
        engine = engine_cls(d, seed=np.random.default_rng(spec.seed))
    with warnings.catch_warnings():  # Sobol prefers powers of two; any n is still balanced
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(n)


def sample_table(spec: SweepSpec) -> dict[str, np.ndarray]:
    """Every scenario's parameter values: ``{name: array of spec.samples}`` in spec order."""
    u = _unit_samples(spec)
    return {name: dist.ppf(u[:, j]) for j, (name, dist) in enumerate(spec.parameters.items())}


def scenario_seed(seed: int, index: int) -> int:
    """The noise seed of scenario ``index`` of a sweep seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, np.uint64)[0])


def scenario_for(spec: SweepSpec, gains: Gains, index: int,
                 values: Mapping[str, Any]) -> Scenario:
    """The scenario of row ``index`` with parameter ``values`` (the others at the base's)."""
    crane = gains.crane
    travel, hoist = crane.travel, crane.hoist

    def get(name: str, default: Any) -> Any:
        v = values.get(name, default)
        return v.item() if isinstance(v, np.generic) else v

    travel = travel.scaled(J=get("travel_inertia_scale", 1.0),
                           B=get("travel_damping_scale", 1.0),
                           alpha1=get("travel_friction_scale", 1.0),
                           alpha2=get("travel_friction_scale", 1.0))
    hoist = hoist.scaled(J=get("hoist_inertia_scale", 1.0), B=get("hoist_damping_scale", 1.0),
                         alpha1=get("hoist_friction_scale", 1.0),
                         alpha2=get("hoist_friction_scale", 1.0))
    plant_crane = dataclasses.replace(crane, travel=travel, hoist=hoist,
                                      mass=float(get("mass_kg", crane.mass)))
    base_options = PlantOptions(**spec.base["plant_options"])
    noise = float(get("noise_counts", base_options.noise_std[0]))
    options = dataclasses.replace(
        base_options, noise_std=(noise, noise, noise) if "noise_counts" in values
        else base_options.noise_std,
        static_factor=float(get("static_factor", base_options.static_factor)),
        seed=scenario_seed(spec.seed, index))
    swing = bool(get("swing_control", spec.base["swing_control"]))
    trj = gains.trajectories
    l_far = float(get("rope_final_m", trj.hoist.final))
    l_near = float(get("rope_start_m", trj.hoist.start))
    trips = None
    if "rope_final_m" in values or "rope_start_m" in values:
        out_and_back = [(trj.travel.final, l_far, HoistZone.ACCELERATING),
                        (trj.travel.start, l_near, HoistZone.DECELERATING)]
        trips = tuple(Trip(i + 1, *out_and_back[i % 2]) for i in range(4))
    correction = CorrectionMode.PAPER if spec.base["correction"] == "paper" \
        else CorrectionMode.SMOOTH
    return Scenario(
        name=f"{spec.name}-{index}", k_theta=None if swing else 0.0, plant_crane=plant_crane,
        plant_options=options,
        initial_swing=(math.radians(float(get("theta0_deg", 0.0))),
                       math.radians(float(get("omega0_deg_s", 0.0)))),
        trips=trips, correction=correction)
