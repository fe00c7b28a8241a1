"""The paper's Section V experiment on the simulated crane, and any scenario like it.

A :class:`Scenario` says what differs from the paper (swing gain, plant mismatch, initial
swing, noise, trips); :func:`run_scenario` builds the simulated crane and the controller
for it and runs them through :func:`crane_servo.experiments.closed_loop.run_loop`.
:func:`paper_experiment` runs the paper's two runs, with and without swing control.

Other scenarios are a few lines, e.g. a 20 % heavier load and an initial swing::

    heavy = Scenario("heavy", plant_crane=dataclasses.replace(paper_crane(), mass=0.96),
                     initial_swing=(math.radians(3.0), 0.0))
    run = run_scenario(design(), heavy)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..types.config import ControllerConfig, CorrectionMode
from .registry import build_controller, controller_config
from ..design.gains import Gains
from ..errors import ConfigError
from ..model.params import CraneParams
from ..model.trips import Trip, paper_trips
from ..sim.options import PlantOptions
from ..sim.plant import CranePlant
from .closed_loop import Backend, ProgressFn, run_loop
from .metrics import TripMetrics
from .trace import Trace
from ..validation import finite, positive

__all__ = ["Scenario", "Run", "run_scenario", "paper_scenarios", "paper_experiment"]


@dataclass(frozen=True)
class Scenario:
    """What a run changes from the paper's setting.

    Attributes
    ----------
    name : str
        Name of the run (``"swing_control"``...).
    k_theta : float or None
        Swing-damping gain; ``None`` keeps the design's. ``0`` turns swing control off (and
        with it the passivity check).
    plant_crane : CraneParams or None
        The simulated crane's own parameters; ``None`` uses the controller's model.
    plant_options : PlantOptions
        Friction, noise, integrator... of the plant.
    initial_swing : tuple of float
        ``(theta0 [rad], omega0 [rad/s])`` at the start.
    trips : tuple of Trip or None
        The moves; ``None`` gives the paper's four.
    correction : CorrectionMode or None
        The t_p correction; ``None`` keeps the design's (``SMOOTH`` by default). The paper's
        runs select ``PAPER``.
    """

    name: str
    k_theta: float | None = None
    plant_crane: CraneParams | None = None
    plant_options: PlantOptions = field(default_factory=PlantOptions)
    initial_swing: tuple[float, float] = (0.0, 0.0)
    trips: tuple[Trip, ...] | None = None
    correction: CorrectionMode | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ConfigError(f"Scenario.name must be a string, got {self.name!r:.60}")
        if self.k_theta is not None:
            positive("Scenario.k_theta", self.k_theta, allow_zero=True)
        if self.plant_crane is not None and not isinstance(self.plant_crane, CraneParams):
            raise ConfigError(f"Scenario.plant_crane must be CraneParams, got "
                              f"{type(self.plant_crane).__name__}")
        if not isinstance(self.plant_options, PlantOptions):
            raise ConfigError(f"Scenario.plant_options must be PlantOptions, got "
                              f"{type(self.plant_options).__name__}")
        if not isinstance(self.initial_swing, (tuple, list)) or len(self.initial_swing) != 2:
            raise ConfigError(f"Scenario.initial_swing must be (theta0, omega0), got "
                              f"{self.initial_swing!r:.60}")
        for name, value in zip(("theta0", "omega0"), self.initial_swing):
            finite(f"Scenario.initial_swing {name}", value)
        if self.correction is not None and (
                isinstance(self.correction, bool) or not isinstance(self.correction, int)
                or self.correction not in (CorrectionMode.PAPER, CorrectionMode.SMOOTH)):
            raise ConfigError(f"Scenario.correction must be None or a CorrectionMode, got "
                              f"{self.correction!r:.60}")

    def controller_config(self, gains: Gains) -> ControllerConfig:
        """Return the design's configuration with this scenario's swing gain and correction."""
        config = gains.config
        if self.correction is not None:
            config = config.replace(correction=self.correction)
        if self.k_theta is None:
            return config
        return config.replace(k_theta=self.k_theta,
                              enforce_passivity=config.enforce_passivity and self.k_theta > 0)


@dataclass
class Run:
    """Result of one scenario.

    ``controller`` names the law that ran (:data:`~crane_servo.experiments.registry.CONTROLLERS`)
    and ``config`` is its configuration (None for a baseline, whose law no gains header holds;
    left None by a runner of the paper's law, it is the scenario's: :meth:`ran_config`).
    """

    scenario: Scenario
    trace: Trace
    trips: list[TripMetrics]
    final_state: np.ndarray
    backend: str
    scalar: str
    faults: int = 0
    controller: str = "paper"
    config: ControllerConfig | None = None

    def ran_config(self, gains: Gains) -> ControllerConfig | None:
        """The configuration that ran: ``config``, else the paper law's of the scenario;
        None for a baseline controller."""
        if self.config is not None:
            return self.config
        return self.scenario.controller_config(gains) if self.controller == "paper" else None

    def metrics_dict(self) -> dict[str, Any]:
        """Return the run's metrics as JSON-ready data."""
        return {"trips": [dataclasses.asdict(t) for t in self.trips]}


def run_scenario(gains: Gains, scenario: Scenario, backend: Backend = "library",
                 scalar: str = "double", progress: ProgressFn | None = None, *,
                 controller: str = "paper", trips: Sequence[Trip] | None = None) -> Run:
    """Close the loop between a controller and the simulated crane for a scenario.

    Parameters
    ----------
    gains : Gains
        The design (controller model, trajectories).
    scenario : Scenario
        What to run.
    backend, scalar : str
        Controller backend and scalar type (see
        :func:`~crane_servo.experiments.closed_loop.make_controller`).
    progress : callable, optional
        Called as ``progress(name, samples_done, samples_total)`` now and then.
    controller : str
        A name of :data:`~crane_servo.experiments.registry.CONTROLLERS` (default: the paper's
        controller with the scenario's swing gain and correction).
    trips : sequence of Trip, optional
        The moves instead of the scenario's (e.g. the first of its trips).

    Returns
    -------
    Run
        The trace (one row per sample) and the metrics of every trip.
    """
    config = scenario.controller_config(gains)
    trips = list(trips if trips is not None else scenario.trips or paper_trips(
        gains.trajectories))
    ctl = build_controller(controller, gains, scenario, backend, scalar)
    ran = controller_config(controller, gains, scenario)
    start = gains.trajectories
    theta0, omega0 = scenario.initial_swing
    initial = np.array([start.travel.start, 0.0, start.hoist.start, 0.0, theta0, omega0])
    plant = CranePlant(scenario.plant_crane or gains.crane, scenario.plant_options, initial)
    result = run_loop(plant, ctl, trips, ts=config.ts, n_final=config.n_final,
                      n_correction=config.n_correction,
                      reset=(float(initial[0]), float(initial[2])), progress=progress,
                      name=scenario.name)
    assert result.trace is not None  # a recording loop
    faults = int(np.bitwise_or.reduce(result.trace["faults"].astype(np.int64)))
    return Run(scenario=scenario, trace=result.trace, trips=result.trips,
               final_state=result.final_state, backend=backend, scalar=scalar, faults=faults,
               controller=controller, config=ran)


def paper_scenarios(plant_options: PlantOptions | None = None) -> list[Scenario]:
    """Return the paper's two runs: with swing control (k_theta = 0.2) and without (0)."""
    options = plant_options or PlantOptions()
    paper = CorrectionMode.PAPER  # the paper's t_p correction, bit for bit
    return [Scenario("swing_control", k_theta=0.2, plant_options=options, correction=paper),
            Scenario("no_swing_control", k_theta=0.0, plant_options=options, correction=paper)]


def paper_experiment(gains: Gains, backend: Backend = "library", scalar: str = "double",
                     progress: ProgressFn | None = None,
                     plant_options: PlantOptions | None = None) -> dict[str, Run]:
    """Run the paper's experiment: four trips with and without swing control."""
    return {s.name: run_scenario(gains, s, backend, scalar, progress)
            for s in paper_scenarios(plant_options)}
