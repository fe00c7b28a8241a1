"""The file-driven run: a crane file and a scenario file on the simulated crane.

:func:`run_files` designs the gains from the crane file, builds the plant the scenario
describes (the model with its differences, initial swing, noise, PWM, delays) and plays the
scenario's moves for every run: a servo move is a trip of the controller (t_f + t_p samples,
then the dwell with the controller holding), an excitation move plays its voltages open loop
(the controller is not stepped) and stops the run at the first sample whose measurement breaks
a safety limit. The loop is :func:`~crane_servo.experiments.closed_loop.run_loop`'s, sample for
sample, so the paper's scenario file gives the paper's traces bit for bit.
:func:`write_results` writes what ``paper`` writes (summary, traces, gains, header, figures).
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..design.gains import Gains
from ..files.crane import CraneFile
from ..files.scenario import ExcitationLimits, ExcitationMove, RunSpec, ScenarioFile, ServoMove
from ..model.params import CraneParams
from ..model.trips import Trip
from ..sim.plant import CranePlant
from .acceptance import check_run
from .registry import build_controller, controller_config
from .closed_loop import Backend, Controller, ProgressFn
from .metrics import TripMetrics, trip_metrics
from .paper import Run, Scenario
from .trace import PLANT_COLUMNS, SIGNAL_COLUMNS, Trace

__all__ = ["FileRun", "DelayedPlant", "run_files", "write_results", "hold_voltage", "acceptance",
           "describe", "plot_open_loop"]

#: Signals of an excitation sample that the loop fills (the rest are NaN: no controller).
_INT_ZERO = ("phase", "faults", "flags")


@dataclass
class FileRun:
    """What :func:`run_files` produced.

    Attributes
    ----------
    gains : Gains
        The design from the crane file (with its provenance).
    runs : dict of str to Run
        One per run of the scenario, in order.
    stopped : dict of str to str
        Runs an excitation's safety limit stopped, with the reason.
    crane : CraneFile
        The crane file.
    scenario : ScenarioFile
        The scenario file.
    """

    gains: Gains
    runs: dict[str, Run]
    crane: CraneFile
    scenario: ScenarioFile
    stopped: dict[str, str] = field(default_factory=dict)


class DelayedPlant:
    """A plant whose voltages arrive and whose measurements leave some samples late.

    Parameters
    ----------
    plant : CranePlant
        The plant.
    input_delay, measurement_delay : int
        Samples of delay; the voltage queue starts at ``idle`` (what the drive held before
        t = 0), the measurement queue at the first measurement.
    idle : array_like
        ``[u_x, u_l]`` [V] held before the first command arrives.

    Notes
    -----
    :meth:`measure` must be called once per sample (the loop does).
    """

    def __init__(self, plant: CranePlant, input_delay: int, measurement_delay: int,
                 idle: np.ndarray) -> None:
        self.plant = plant
        self._u: deque[np.ndarray] = deque([np.asarray(idle, float)] * input_delay)
        self._y: deque[np.ndarray] = deque()
        self._ny = measurement_delay

    @property
    def state(self) -> np.ndarray:
        """The plant's true state."""
        return self.plant.state

    def measure(self) -> np.ndarray:
        """The measurement of ``measurement_delay`` samples ago."""
        self._y.append(np.asarray(self.plant.measure(), float))
        # Until the queue is full the first measurement stands for the earlier ones.
        return self._y.popleft() if len(self._y) > self._ny else self._y[0]

    def step(self, u: np.ndarray, ts: float) -> Any:
        """Hold the voltages commanded ``input_delay`` samples ago for ``ts``."""
        self._u.append(np.asarray(u, float))
        return self.plant.step(self._u.popleft(), ts)


def hold_voltage(params: CraneParams) -> float:
    """The hoist voltage that holds a still, hanging load in the model: ``-c_l m g / K_l``."""
    return -params.hoist.c * params.mass * params.gravity / params.hoist.K


def _legacy_scenario(scenario: ScenarioFile, spec: RunSpec, plant: CraneParams,
                     model: CraneParams) -> Scenario:
    """The :class:`~crane_servo.experiments.paper.Scenario` a run's summary and plots read."""
    return Scenario(spec.name, k_theta=spec.k_theta,
                    plant_crane=None if plant == model else plant,
                    plant_options=scenario.plant.options,
                    initial_swing=(scenario.initial.theta, scenario.initial.omega),
                    trips=scenario.trips(), correction=scenario.correction)


def _n(seconds: float, ts: float) -> int:
    return int(round(seconds / ts))


def _limit_broken(y: np.ndarray, prev: np.ndarray | None, lim: ExcitationLimits,
                  ts: float) -> str | None:
    """The first safety limit a measurement breaks, as text, or None."""
    checks = [("x", y[0], lim.x_min, lim.x_max, "m"), ("l", y[1], lim.l_min, lim.l_max, "m")]
    for name, value, lo, hi, unit in checks:
        if not lo <= value <= hi:  # type: ignore[operator]
            return f"measured {name} = {value:.4g} {unit} outside [{lo:g}, {hi:g}] {unit}"
    if not abs(y[2]) <= lim.swing_max:  # type: ignore[operator]
        return (f"measured swing {math.degrees(y[2]):.3g} deg beyond "
                f"{math.degrees(lim.swing_max):.3g} deg")  # type: ignore[arg-type]
    if prev is not None:
        for i, name, top in ((0, "x", lim.speed_x_max), (1, "l", lim.speed_l_max)):
            speed = (y[i] - prev[i]) / ts
            if not abs(speed) <= top:  # type: ignore[operator]
                return f"measured speed of {name} {speed:.4g} m/s beyond {top:g} m/s"
    return None


def _run_one(gains: Gains, crane: CraneFile, scenario: ScenarioFile, spec: RunSpec,
             backend: Backend, scalar: str, progress: ProgressFn | None,
             controller_name: str) -> tuple[Run, str | None]:
    model = gains.crane
    plant_params = scenario.plant.crane(model)
    legacy = _legacy_scenario(scenario, spec, plant_params, model)
    config = legacy.controller_config(gains)
    ts, n_final, n_corr = config.ts, config.n_final, config.n_correction
    n_trip = n_final + n_corr
    controller: Controller = build_controller(controller_name, gains, legacy, backend, scalar)
    init = scenario.initial
    plant_core = CranePlant(plant_params, scenario.plant.options, init.state())
    bias = hold_voltage(model)
    p = scenario.plant
    plant: Any = plant_core if not (p.input_delay or p.measurement_delay) else DelayedPlant(
        plant_core, p.input_delay, p.measurement_delay, np.array([0.0, bias]))

    lengths = [(n_trip if isinstance(m, ServoMove) else len(m.u)) + _n(m.dwell, ts)
               for m in scenario.moves]
    total = sum(lengths)
    trace = Trace(total)
    metrics: list[TripMetrics] = []
    controller.reset(init.x, init.l)  # as run_scenario: at the true initial position
    stopped: str | None = None
    k = 0
    need_reset = False
    nan_signals = {name: math.nan for name in SIGNAL_COLUMNS}
    for number, (move, length) in enumerate(zip(scenario.moves, lengths), start=1):
        first = k
        if isinstance(move, ServoMove):
            trip = Trip(number, move.x, move.l, move.zone)
            end_state = None
            for j in range(length):
                state = plant.state
                y = plant.measure()
                if j == 0:
                    if need_reset:  # after open-loop samples: start from where the crane is
                        controller.reset(float(y[0]), float(y[1]))
                        need_reset = False
                    controller.start_move(trip.x_target, trip.l_target, trip.zone)
                u, signals = controller.step(float(y[0]), float(y[1]), float(y[2]))
                row = dict(signals)
                row.update(zip(PLANT_COLUMNS, state))
                row.update(trip=number, k=k, j=j, t=k * ts)
                trace.append(row)
                plant.step(u, ts)
                if progress is not None and k % 200 == 0:
                    progress(spec.name, k, total)
                k += 1
                if j == n_trip - 1:
                    end_state = np.array(plant.state)
            index = np.arange(len(trace))
            rows = trace.rows((index >= first) & (index < first + n_trip))
            metrics.append(trip_metrics(trip, rows, end_state, n_final))  # type: ignore[arg-type]
            continue
        need_reset = True
        lim = move.limits.resolved(crane)
        offset = np.array([0.0, bias if move.hoist_bias == "hold" else 0.0])
        prev = None
        for j in range(length):
            state = plant.state
            y = np.asarray(plant.measure(), float)
            broken = _limit_broken(y, prev, lim, ts)
            if broken is not None:
                stopped = (f"move {number} ({move.name}) stopped at t = {k * ts:.2f} s: "
                           f"{broken}")
                break
            prev = y
            raw = (move.u[j] if j < len(move.u) else np.zeros(2)) + offset
            u = np.clip(raw, -model.u_max, model.u_max)  # what a drive limited as the model
            row = dict(nan_signals)
            row.update({name: 0 for name in _INT_ZERO})
            row.update(sample=k, y_x=y[0], y_l=y[1], y_theta=y[2], u_raw_x=raw[0],
                       u_raw_l=raw[1], u_x=u[0], u_l=u[1])
            row.update(zip(PLANT_COLUMNS, state))
            row.update(trip=number, k=k, j=j, t=k * ts)
            trace.append(row)
            plant.step(u, ts)
            if progress is not None and k % 200 == 0:
                progress(spec.name, k, total)
            k += 1
        if stopped is not None:
            break
    if progress is not None:
        progress(spec.name, total, total)
    faults = int(np.bitwise_or.reduce(trace["faults"].astype(np.int64))) if len(trace) else 0
    return Run(scenario=legacy, trace=trace, trips=metrics, final_state=np.array(plant.state),
               backend=backend, scalar=scalar, faults=faults, controller=controller_name,
               config=controller_config(controller_name, gains, legacy)), stopped


def run_files(crane: CraneFile, scenario: ScenarioFile, backend: Backend = "library",
              scalar: str = "double", progress: ProgressFn | None = None,
              gains: Gains | None = None, controller: str = "paper") -> FileRun:
    """Run a scenario file on the simulated crane with the gains of a crane file.

    Parameters
    ----------
    crane : CraneFile
        The controller's model and design choices.
    scenario : ScenarioFile
        Initial state, runs, moves, plant differences.
    backend, scalar : str
        Controller backend and scalar type (as ``crane-servo paper``).
    progress : callable, optional
        ``progress(name, samples_done, samples_total)``.
    gains : Gains, optional
        A design to use instead of designing from ``crane`` (it must be ``crane``'s).
    controller : str
        A name of :data:`~crane_servo.experiments.registry.CONTROLLERS`: the paper's controller
        (default; each run's swing gain and correction), its enhanced mode, or a baseline.

    Returns
    -------
    FileRun
        The runs, the design, and any run an excitation limit stopped.

    Raises
    ------
    FileError
        If the scenario does not fit the crane (targets outside the workspace, ...) or the
        design is refused.
    """
    scenario.check(crane)
    gains = crane.design() if gains is None else gains
    out = FileRun(gains=gains, runs={}, crane=crane, scenario=scenario)
    for spec in scenario.runs:
        run, stopped = _run_one(gains, crane, scenario, spec, backend, scalar, progress,
                                controller)
        out.runs[spec.name] = run
        if stopped is not None:
            out.stopped[spec.name] = stopped
    return out


def acceptance(run: Run, k_theta: float) -> list[dict[str, Any]]:
    """The paper's acceptance criteria on a run's trips (swing left out without swing control).

    Returns
    -------
    list of dict
        ``{"name", "worst", "limit", "worst_trip", "ok"}`` per criterion; empty without trips.
    """
    if not run.trips:
        return []
    return [{"name": r.criterion.name, "worst": r.worst, "limit": r.criterion.limit,
             "worst_trip": r.worst_trip, "ok": r.ok} for r in check_run(run, k_theta > 0)]


def write_results(result: FileRun, out: str | Path, plots: bool = True) -> Path:
    """Write a file run's outputs into ``out`` (use inside ``staged_folder``).

    Writes what :func:`~crane_servo.experiments.report.write_outputs` writes (summary.json,
    traces, gains.json, the header, the parameter sets, the figures) with the scenario's
    record choices (trace format, figures), plus in summary.json the files the run came from,
    the acceptance checks and any safety stop.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    from .report import write_outputs

    out = Path(out)
    record = result.scenario.record
    has_excitation = any(isinstance(m, ExcitationMove) for m in result.scenario.moves)
    plots = plots and record.plots
    write_outputs(result.runs, result.gains, out, plots=plots and not has_excitation)
    for name, run in result.runs.items():
        csv = out / f"trace_{name}.csv"
        if record.trace == "npz":
            run.trace.to_npz(out / f"trace_{name}.npz")
        if record.trace != "csv":
            csv.unlink()
    if plots and has_excitation:
        for name, run in result.runs.items():
            plot_open_loop(name, run, result.gains, out / f"excitation_{name}.png")
    data = json.loads((out / "summary.json").read_text())  # write_outputs' summary
    data["files"] = {"crane": result.crane.source.path if result.crane.source else None,
                     "crane_sha256": result.crane.source.sha256 if result.crane.source
                     else None, "scenario": result.scenario.source}
    for name, run in result.runs.items():
        config = run.scenario.controller_config(result.gains)
        data[name]["acceptance"] = acceptance(run, config.k_theta)
        data[name]["stopped"] = result.stopped.get(name)
    from ..files.writers import summary_text
    (out / "summary.json").write_text(summary_text(data))  # strict JSON: NaN, inf as null
    return out


def describe(result: FileRun) -> list[str]:
    """Lines for the terminal: acceptance per run and any safety stop."""
    lines = []
    for name, run in result.runs.items():
        checks = acceptance(run, run.scenario.controller_config(result.gains).k_theta)
        if checks:
            lines.append(f"{name}: the paper's acceptance numbers (worst trip):")
            lines += [f"  {c['name']:<15} {c['worst']:9.4g} <= {c['limit']:<5g} (trip "
                      f"{c['worst_trip']}) {'ok' if c['ok'] else 'NOT met'}" for c in checks]
            if any(c["name"] == "swing" for c in checks) and result.scenario.initial.theta:
                lines.append(f"  (trip 1 starts with a {math.degrees(result.scenario.initial.theta):g}"
                             f" deg swing: its swing may not grow beyond it)")
        if name in result.stopped:
            lines.append(f"{name}: {result.stopped[name]}")
    return lines


def plot_open_loop(name: str, run: Run, gains: Gains, path: Path) -> Path:
    """Write the figure of a run with excitation: measured x, l, theta and the voltages.

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    from .plots import save, style_axes

    import matplotlib.pyplot as plt

    tr = run.trace
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    t = tr["t"]
    for ax, (col, label, scale) in zip(axes, (("y_x", "x [m]", 1.0), ("y_l", "l [m]", 1.0),
                                              ("y_theta", "theta [deg]", 180 / math.pi))):
        ax.plot(t, tr[col] * scale, lw=0.8)
        style_axes(ax, label)
    axes[3].plot(t, tr["u_x"], lw=0.8, label="u_x")
    axes[3].plot(t, tr["u_l"], lw=0.8, label="u_l")
    axes[3].axhline(gains.crane.u_max, color="0.6", ls=":", lw=0.8)
    axes[3].axhline(-gains.crane.u_max, color="0.6", ls=":", lw=0.8)
    axes[3].legend(loc="upper right", fontsize=8)
    style_axes(axes[3], "voltage [V]", xlabel="t [s]")
    fig.suptitle(f"{name}: measurements and voltages")
    save(fig, path)
    return path
